//! The product modes on the real Pendulum FMU: each mode this machine runs gives the same bits
//! for the same seed, with 1 or 2 threads and across a resume; a mode the machine cannot run is
//! refused up front, and a run trained with it refuses to resume (naming it) unless `matmul` is
//! overridden explicitly. `SAC_AMX=off` stands in for a machine without AMX.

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

/// Whether this machine runs the AMX modes (else they are skipped, saying why).
fn amx() -> bool {
    let available = sac::amx::available();
    if !available {
        eprintln!("bf16 and bf16x3 not checked: this machine has no AMX-BF16");
    }
    available
}

fn logs(dir: &Path) -> (String, String) {
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap();
    (read("episodes.csv"), read("losses.csv"))
}

/// `trainer fit --resume` on a machine without AMX (`SAC_AMX=off`), not yet run.
fn resume(run: &Path, extra: &[&str]) -> Command {
    let mut command = fit_command(&pendulum_fmu(), run, &[&["--resume"][..], extra].concat());
    command.env("SAC_AMX", "off");
    command
}

#[test]
fn each_mode_is_the_same_bits_across_runs_threads_and_resume() {
    let modes: &[&str] = if amx() {
        &["f32", "bf16", "bf16x3"]
    } else {
        &["f32"]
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
fn auto_is_recorded_as_f32_for_now() {
    let dir = scratch();
    let run = dir.path().join("auto");
    short(&run, &["--total-steps", "310", "--set", "matmul=auto"]);
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("matmul = \"f32\""), "{config}");
}

#[test]
fn a_mode_the_machine_cannot_run_is_refused_and_named() {
    let dir = scratch();
    let run = dir.path().join("no-amx");
    let stderr =
        fails(fit_command(&pendulum_fmu(), &run, &["--set", "matmul=bf16"]).env("SAC_AMX", "off"));
    assert!(
        stderr.contains("matmul = \"bf16\" needs AMX-BF16"),
        "{stderr}"
    );
    assert!(!run.join("checkpoint.bin").exists(), "nothing was trained");
}

#[test]
fn a_run_trained_with_amx_resumes_without_it_only_when_told() {
    if !amx() {
        return;
    }
    let dir = scratch();
    let run = dir.path().join("bf16");
    short(&run, &["--total-steps", "350", "--set", "matmul=bf16"]);
    let before = checkpoint(&run);
    let stderr = fails(&mut resume(&run, &["--total-steps", "400"]));
    assert!(
        stderr.contains("trained with matmul = \"bf16\"") && stderr.contains("--set matmul=f32"),
        "{stderr}"
    );
    assert!(
        checkpoint(&run) == before,
        "the refused resume touched the checkpoint"
    );
    succeeds(&mut resume(
        &run,
        &["--total-steps", "400", "--set", "matmul=f32"],
    ));
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        config.contains("matmul = \"f32\""),
        "the override is recorded: {config}"
    );
}
