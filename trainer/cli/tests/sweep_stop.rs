//! Stopping `trainer sweep` with a signal, through the real binary on the real Pendulum FMU: the
//! runs going on stop at their checkpoints, no further run starts, the sweep exits with 128 + the
//! signal's number, and the same command then continues every run to its end.

mod common;

use common::{pendulum_fmu, scratch};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Three runs (gamma 0.9, 0.95, 0.99; one seed), two at a time, long enough to be stopped while
/// they learn.
fn sweep_args(fmu: &Path, out: &Path) -> Vec<String> {
    let mut args: Vec<String> = ["sweep", "--fmu", fmu.to_str().unwrap()]
        .into_iter()
        .chain([
            "--out",
            out.to_str().unwrap(),
            "--grid",
            "gamma=0.9,0.95,0.99",
        ])
        .chain(["--seeds", "1", "--steps", "10000", "--parallel", "2"])
        .map(String::from)
        .collect();
    for setting in [
        "warmup_steps=200",
        "hidden=[32,32]",
        "batch_size=32",
        "eval_interval=0",
    ] {
        args.extend(["--set".to_string(), setting.to_string()]);
    }
    args
}

/// `trainer sweep` started the way `cmd &` in a script starts it: with SIGINT ignored, a
/// disposition it inherits (the shell's `trap "" INT`, kept across `exec`).
fn sweep_with_sigint_ignored(args: &[String]) -> std::process::Child {
    Command::new("sh")
        .args([
            "-c",
            "trap '' INT; exec \"$0\" \"$@\"",
            env!("CARGO_BIN_EXE_trainer"),
        ])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start sh")
}

/// Waits until each of `runs` has a losses.csv row on disk (it is learning), at most 120 s.
fn wait_until_learning(runs: &[&Path]) {
    let learning = |run: &&Path| {
        std::fs::read_to_string(run.join("losses.csv")).is_ok_and(|t| t.lines().count() > 1)
    };
    let started = Instant::now();
    while !runs.iter().all(learning) && started.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        runs.iter().all(learning),
        "the runs did not start learning in 120 s"
    );
}

/// The sweep's stderr, after asserting it exited with `code`.
fn stderr_of(output: &Output, code: i32) -> String {
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(output.status.code(), Some(code), "{stderr}");
    stderr
}

#[test]
fn a_stopped_sweep_stops_its_runs_at_checkpoints_and_the_same_command_continues_them() {
    let dir = scratch();
    let out = dir.path().join("sweep");
    let args = sweep_args(&pendulum_fmu(), &out);
    let (first, second, third) = (
        out.join("gamma-0.9/seed0"),
        out.join("gamma-0.95/seed0"),
        out.join("gamma-0.99/seed0"),
    );
    let sweep = sweep_with_sigint_ignored(&args);
    wait_until_learning(&[&first, &second]);
    let kill = Command::new("kill")
        .args(["-INT", &sweep.id().to_string()])
        .status()
        .expect("kill");
    assert!(kill.success());
    let stderr = stderr_of(&sweep.wait_with_output().expect("sweep exits"), 130);
    assert!(
        stderr.contains("sweep stopped by SIGINT: 1 of 3 runs not started"),
        "{stderr}"
    );
    for run in [&first, &second] {
        let exit = std::fs::read_to_string(run.join("fit.exit")).unwrap();
        assert_eq!(exit.trim(), "130", "{}", run.display());
        assert!(run.join("checkpoint.bin").is_file(), "{}", run.display());
        let log = std::fs::read_to_string(run.join("fit.log")).unwrap();
        assert!(log.contains("interrupted by SIGINT at step"), "{log}");
    }
    assert_eq!(
        stderr.matches("seed 0: stopped by SIGINT after").count(),
        2,
        "each run going on is reported stopped, not failed: {stderr}"
    );
    assert!(!third.exists(), "a run started after the stop signal");
    let again = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(&args)
        .output()
        .expect("run trainer");
    let stderr = stderr_of(&again, 0);
    assert!(
        stderr.contains("3 runs of 10000 steps (0 finished before)"),
        "{stderr}"
    );
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    for point in ["gamma=0.9", "gamma=0.95", "gamma=0.99"] {
        assert!(table.contains(&format!("| {point} | 1/1 |")), "{table}");
    }
    let log = std::fs::read_to_string(first.join("fit.log")).unwrap();
    assert!(
        log.contains("--resume"),
        "the stopped run was resumed: {log}"
    );
}
