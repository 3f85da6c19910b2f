//! Stopping `trainer sweep` with a signal, through the real binary on the real Pendulum FMU: the
//! runs going on stop at their checkpoints, no further run starts, the sweep exits with 128 + the
//! signal's number, and the same command then continues every run to its end.

mod common;

use common::{command, command_ignoring, pendulum_fmu, scratch, send, wait_until_learning};
use std::path::Path;
use std::process::{Output, Stdio};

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
    // started the way `cmd &` in a script starts it: with SIGINT ignored
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let sweep = command_ignoring("INT", &args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start sh");
    wait_until_learning(&[&first, &second]);
    send("INT", &sweep);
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
    let again = command(&args).output().expect("run trainer");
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
