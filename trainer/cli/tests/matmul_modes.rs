//! The product modes on the real Pendulum FMU: each mode gives the same bits for the same seed,
//! with 1 or 2 threads, across a resume, and whichever bf16 kernel runs it (a run started on
//! one kernel and resumed on another ends in the same checkpoint bytes); a kernel forced where
//! the machine lacks it is refused up front by name, and a resume that cannot run the run's mode
//! refuses (naming it) unless `matmul` is overridden explicitly. `SAC_BF16_KERNEL` forces a
//! kernel; `SAC_AMX=off` stands in for a machine without AMX.

mod common;
use common::{checkpoint, fails, fit, fit_command, pendulum_fmu, scratch, succeeds, SHORT_RUN};
use std::path::Path;
use std::process::Command;

/// Seed 5 and every update's losses logged, without --total-steps (each run gives its own).
const LOGGED: &[&str] = &["--seed", "5", "--log-interval", "1"];

/// A short run into `run` with `extra` flags.
fn short(run: &Path, extra: &[&str]) {
    fit(run, &[SHORT_RUN, LOGGED, extra].concat());
}

/// The bf16 kernels this machine runs (the ones it lacks are named on stderr).
fn bf16_kernels() -> Vec<&'static str> {
    let mut kernels = vec![];
    match sac::fma::available() {
        true => kernels.push("fma"),
        false => eprintln!("the FMA bf16 kernel not checked: this CPU has no AVX2 and FMA"),
    }
    match sac::amx::available() {
        true => kernels.push("amx"),
        false => eprintln!("the AMX bf16 kernel not checked: this machine has no AMX-BF16"),
    }
    match sac::avx512_bf16::available() {
        true => kernels.push("avx512bf16"),
        false => eprintln!("the AVX-512 BF16 kernel not checked: this CPU has no AVX-512 BF16"),
    }
    kernels
}

fn logs(dir: &Path) -> (String, String) {
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
    (read("episodes.csv"), read("losses.csv"))
}

/// `trainer fit` into `run` with `args` and the bf16 kernel `kernel` forced, not yet run.
fn on_kernel(run: &Path, kernel: &str, args: &[&str]) -> Command {
    let mut command = fit_command(&pendulum_fmu(), run, args);
    command.env("SAC_BF16_KERNEL", kernel);
    command
}

/// The flags of a new short bf16 run to `steps` steps.
fn new_bf16_run(steps: &str) -> Vec<&str> {
    [
        SHORT_RUN,
        LOGGED,
        &["--set", "matmul=bf16", "--total-steps", steps],
    ]
    .concat()
}

#[test]
fn each_mode_is_the_same_bits_across_runs_threads_and_resume() {
    let modes: &[&str] = match bf16_kernels().is_empty() {
        true => &["f32"],
        false => &["f32", "bf16", "bf16x3"],
    };
    let dir = scratch();
    let mut losses = vec![];
    for mode in modes {
        let set = ["--set", &format!("matmul={mode}")];
        let run = |name: &str, extra: &[&str]| {
            let path = dir.path().join(format!("{mode}-{name}"));
            let steps = if extra.contains(&"--total-steps") {
                &[][..]
            } else {
                &["--total-steps", "500"][..]
            };
            short(&path, &[&set, steps, extra].concat());
            path
        };
        let (a, b) = (run("a", &[]), run("b", &[]));
        assert!(checkpoint(&a) == checkpoint(&b), "{mode}: two runs differ");
        let config = std::fs::read_to_string(a.join("config.toml")).unwrap();
        assert!(config.contains(&format!("matmul = \"{mode}\"")), "{config}");
        let two = run("two-threads", &["--threads", "2"]);
        assert_eq!(logs(&a), logs(&two), "{mode}: 2 threads changed the bits");
        // 400 is inside an episode (200 steps each): the resume replays its actions
        let split = run("split", &["--total-steps", "400"]);
        fit(&split, &["--resume", "--total-steps", "500"]);
        assert!(
            checkpoint(&a) == checkpoint(&split),
            "{mode}: resuming changed the bits"
        );
        losses.push(logs(&a).1);
    }
    for (i, a) in losses.iter().enumerate() {
        assert!(
            losses[i + 1..].iter().all(|b| a != b),
            "two modes gave the same losses"
        );
    }
}

#[test]
fn auto_is_recorded_as_bf16() {
    let dir = scratch();
    let run = dir.path().join("auto");
    short(&run, &["--total-steps", "310", "--set", "matmul=auto"]);
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("matmul = \"bf16\""), "{config}");
}

#[test]
fn a_bf16_run_resumed_on_another_kernel_ends_in_the_same_checkpoint_bytes() {
    let kernels = bf16_kernels();
    if kernels.len() < 2 {
        eprintln!("skipped: one bf16 kernel on this machine ({kernels:?}); the kernel test in sac's matmul compares each with the reference");
        return;
    }
    let dir = scratch();
    let whole = dir.path().join("whole");
    succeeds(&mut on_kernel(&whole, kernels[0], &new_bf16_run("500")));
    for other in &kernels[1..] {
        let split = dir.path().join(format!("split-{other}"));
        succeeds(&mut on_kernel(&split, other, &new_bf16_run("400")));
        succeeds(&mut on_kernel(
            &split,
            kernels[0],
            &["--resume", "--total-steps", "500"],
        ));
        assert!(
            checkpoint(&whole) == checkpoint(&split),
            "started on {other}, resumed on {}: the kernel changed the bits",
            kernels[0]
        );
    }
}

#[test]
fn a_forced_kernel_the_machine_lacks_is_refused_and_named() {
    let dir = scratch();
    let run = dir.path().join("no-amx");
    let mut command = on_kernel(&run, "amx", &new_bf16_run("310"));
    let stderr = fails(command.env("SAC_AMX", "off"));
    assert!(
        stderr.contains("matmul = \"bf16\": SAC_BF16_KERNEL=amx needs AMX-BF16"),
        "{stderr}"
    );
    assert!(!run.join("checkpoint.bin").exists(), "nothing was trained");
    match sac::avx512_bf16::available() {
        true => eprintln!("a forced avx512bf16 not refused here: this CPU has AVX-512 BF16"),
        false => {
            let stderr = fails(&mut on_kernel(&run, "avx512bf16", &new_bf16_run("310")));
            let named = "SAC_BF16_KERNEL=avx512bf16 needs AVX-512F and AVX-512 BF16";
            assert!(stderr.contains(named), "{stderr}");
            assert!(!run.join("checkpoint.bin").exists(), "nothing was trained");
        }
    }
    let stderr = fails(&mut on_kernel(&run, "tiles", &new_bf16_run("310")));
    assert!(
        stderr.contains("the bf16 kernels are amx, avx512bf16 and fma"),
        "{stderr}"
    );
}

#[test]
fn a_resume_the_machine_cannot_run_is_refused_unless_told() {
    if !sac::fma::available() {
        eprintln!("skipped: this CPU has no AVX2 and FMA (no bf16 kernel)");
        return;
    }
    let dir = scratch();
    let run = dir.path().join("bf16");
    short(&run, &["--total-steps", "350", "--set", "matmul=bf16"]);
    let before = checkpoint(&run);
    let resume = |extra: &[&str]| {
        let mut command = on_kernel(
            &run,
            "amx",
            &[&["--resume", "--total-steps", "400"][..], extra].concat(),
        );
        command.env("SAC_AMX", "off");
        command
    };
    let stderr = fails(&mut resume(&[]));
    assert!(
        stderr.contains("trained with matmul = \"bf16\"") && stderr.contains("--set matmul=f32"),
        "{stderr}"
    );
    assert!(
        checkpoint(&run) == before,
        "the refused resume touched the checkpoint"
    );
    succeeds(&mut resume(&["--set", "matmul=f32"]));
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        config.contains("matmul = \"f32\""),
        "the override is recorded: {config}"
    );
}
