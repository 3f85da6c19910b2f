//! Every product mode this machine runs gives the same bits for the same seed, with 1 or 2
//! threads, and across a checkpoint; the modes give different runs (the mode is really used);
//! and each gives the bits recorded here, whichever CPU and kernel runs it.
//! The environment is the toy task of `common` (`trainer/cli/tests` run the same checks on the
//! real Pendulum FMU).

mod common;

use sac::{Config, Matmul, Threads, Trainer};

/// The modes this machine runs (f32 always; bf16 and bf16x3 where a bf16 kernel runs: AVX2 + FMA or AMX).
fn modes() -> Vec<Matmul> {
    let mut modes = vec![Matmul::F32];
    match Matmul::Bf16.kernel() {
        Ok(_) => modes.extend([Matmul::Bf16, Matmul::Bf16x3]),
        Err(e) => eprintln!("bf16 and bf16x3 not checked: {e}"),
    }
    modes
}

fn config(matmul: Matmul, threads: Threads) -> Config {
    Config {
        seed: 3,
        total_steps: 160,
        warmup_steps: 60,
        buffer_size: 1000,
        hidden: vec![40, 40],
        batch_size: 48,
        eval_interval: 0,
        threads,
        matmul,
        ..Config::default()
    }
}

/// The bits of each step's losses and of every parameter of the policy, after a run that is
/// checkpointed and resumed (through a file) at `pause_at` if given.
fn run(matmul: Matmul, threads: Threads, pause_at: Option<u64>) -> Vec<u32> {
    let run = common::train(config(matmul, threads), pause_at);
    assert_eq!(
        run.trainer.config.matmul,
        matmul.resolved(),
        "the run records its mode"
    );
    common::bits(run)
}

#[test]
fn each_mode_gives_the_same_bits_across_threads_and_resume() {
    let mut runs = vec![];
    for matmul in modes() {
        let one = Threads::Count(1);
        let once = run(matmul, one, None);
        assert_eq!(
            once,
            run(matmul, one, None),
            "{matmul}: same seed, other bits"
        );
        assert_eq!(
            once,
            run(matmul, Threads::Count(2), None),
            "{matmul}: 2 threads changed the bits"
        );
        assert_eq!(
            once,
            run(matmul, Threads::AUTO, None),
            "{matmul}: threads = auto (its measurement) changed the bits"
        );
        assert_eq!(
            once,
            run(matmul, one, Some(97)),
            "{matmul}: resuming changed the bits"
        );
        runs.push((matmul, once));
    }
    for (i, (a, bits_a)) in runs.iter().enumerate() {
        for (b, bits_b) in &runs[i + 1..] {
            assert_ne!(bits_a, bits_b, "{a} and {b} gave the same run");
        }
    }
}

/// FNV-1a over the bits: a fingerprint to record in the source.
fn fingerprint(bits: &[u32]) -> u64 {
    let bytes = bits.iter().flat_map(|b| b.to_le_bytes());
    bytes.fold(0xcbf2_9ce4_8422_2325, |h, byte| {
        (h ^ byte as u64).wrapping_mul(0x100_0000_01b3)
    })
}

/// Each mode's run, as recorded on an AMD EPYC (Zen 3: AVX2 + FMA, no AVX-512), whose f32 runs on
/// the FMA kernel and bf16 on the FMA kernel: every CPU must give these bits (the AVX-512 f32
/// kernel, and AMX where its tiles sum in the defined order). A deliberate change of the
/// learner's arithmetic records new values (the failure prints them).
const RECORDED: [(Matmul, u64); 3] = [
    (Matmul::F32, 10793350954959805757),
    (Matmul::Bf16, 1138747599490260558),
    (Matmul::Bf16x3, 10813864076275714660),
];

#[test]
fn each_mode_gives_the_recorded_bits_on_every_cpu() {
    eprintln!("{}", sac::matmul::cpu_description());
    let ran: Vec<(Matmul, u64)> = modes()
        .into_iter()
        .map(|m| (m, fingerprint(&run(m, Threads::Count(1), None))))
        .collect();
    let recorded: Vec<(Matmul, u64)> = RECORDED
        .into_iter()
        .filter(|(m, _)| ran.iter().any(|r| r.0 == *m))
        .collect();
    assert_eq!(
        ran,
        recorded,
        "the kernels {:?} gave other bits than recorded",
        modes()
            .iter()
            .map(|m| m.kernel().map(|k| k.to_string()))
            .collect::<Vec<_>>()
    );
}

#[test]
fn auto_is_recorded_as_the_mode_it_stands_for() {
    let trainer = Trainer::new(
        config(Matmul::Auto, Threads::Count(1)),
        common::OBS_DIM,
        common::ACTION_DIM,
    );
    assert_eq!(trainer.config.matmul, Matmul::Bf16);
    assert!(trainer.config.to_toml().contains("matmul = \"bf16\""));
}
