//! Every product mode this machine runs gives the same bits for the same seed, with 1 or 2
//! threads, and across a checkpoint; the modes give different runs (the mode is really used).
//! The environment is the toy task of `common` (`trainer/cli/tests` run the same checks on the
//! real Pendulum FMU).

mod common;

use sac::{Config, Matmul, Trainer};

/// The modes this machine runs (f32 always; bf16 and bf16x3 with AMX-BF16).
fn modes() -> Vec<Matmul> {
    let mut modes = vec![Matmul::F32];
    match Matmul::Bf16.kernel() {
        Ok(_) => modes.extend([Matmul::Bf16, Matmul::Bf16x3]),
        Err(e) => eprintln!("bf16 and bf16x3 not checked: {e}"),
    }
    modes
}

fn config(matmul: Matmul, threads: usize) -> Config {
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
fn run(matmul: Matmul, threads: usize, pause_at: Option<u64>) -> Vec<u32> {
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
        let once = run(matmul, 1, None);
        assert_eq!(
            once,
            run(matmul, 1, None),
            "{matmul}: same seed, other bits"
        );
        assert_eq!(
            once,
            run(matmul, 2, None),
            "{matmul}: 2 threads changed the bits"
        );
        assert_eq!(
            once,
            run(matmul, 1, Some(97)),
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

#[test]
fn auto_is_recorded_as_the_mode_it_stands_for() {
    let trainer = Trainer::new(config(Matmul::Auto, 1), common::OBS_DIM, common::ACTION_DIM);
    assert_eq!(trainer.config.matmul, Matmul::F32);
    assert!(trainer.config.to_toml().contains("matmul = \"f32\""));
}
