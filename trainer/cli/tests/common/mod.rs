//! Helpers shared by the trainer's integration tests: the real Pendulum FMU and the real binary.

#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// target/fmu/pendulum.fmu, built by `cargo xtask fmu`; panics with how to get it if missing.
pub fn pendulum_fmu() -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu/pendulum.fmu");
    assert!(
        path.is_file(),
        "{} is missing: build it with `cargo xtask fmu` before running the trainer's tests",
        path.display()
    );
    path
}

/// A short run without evaluations: 300 steps of uniformly random actions, then one update per
/// step. Each test adds its `--total-steps` (and seed); a run of at most 300 steps never learns.
pub const SHORT_RUN: &[&str] = &["--warmup-steps", "300", "--eval-interval", "0"];

/// The `trainer` binary with `args`, not yet run.
pub fn command(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_trainer"));
    command.args(args);
    command
}

/// `trainer fit FMU --run-dir RUN_DIR EXTRA...`, not yet run.
pub fn fit_command(fmu: &Path, run_dir: &Path, extra: &[&str]) -> Command {
    let (fmu, run_dir) = (fmu.to_str().unwrap(), run_dir.to_str().unwrap());
    command(&[&["fit", fmu, "--run-dir", run_dir][..], extra].concat())
}

/// Runs `command`, asserting success.
pub fn succeeds(command: &mut Command) -> Output {
    let output = command.output().expect("run trainer");
    assert!(
        output.status.success(),
        "{command:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// Runs `command` expecting failure with nothing on stdout; returns stderr.
pub fn fails(command: &mut Command) -> String {
    let output = command.output().expect("run trainer");
    assert!(!output.status.success(), "{command:?} should fail");
    assert!(
        output.stdout.is_empty(),
        "nothing on stdout when failing: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    String::from_utf8(output.stderr).unwrap()
}

/// Runs the `trainer` binary with `args`, asserting success.
pub fn trainer(args: &[&str]) -> Output {
    succeeds(&mut command(args))
}

/// Runs `trainer` expecting failure; returns stderr.
pub fn failure(args: &[&str]) -> String {
    fails(&mut command(args))
}

/// A fresh temporary folder.
pub fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().expect("temporary folder")
}

/// `trainer fit` on the pendulum into `run_dir` plus `extra` flags (e.g. `--resume`), asserting success.
pub fn fit(run_dir: &Path, extra: &[&str]) -> Output {
    succeeds(&mut fit_command(&pendulum_fmu(), run_dir, extra))
}

/// `trainer fit` on the pendulum into `run_dir` plus `extra` flags, expecting failure; returns stderr.
pub fn fit_failure(run_dir: &Path, extra: &[&str]) -> String {
    fails(&mut fit_command(&pendulum_fmu(), run_dir, extra))
}

/// The bytes of a run's checkpoint.
pub fn checkpoint(run_dir: &Path) -> Vec<u8> {
    std::fs::read(run_dir.join("checkpoint.bin")).expect("checkpoint written")
}

/// The `trainer` binary with `args`, not yet run, started by `sh -c "trap '' SIGNAL; exec ..."`:
/// with `signal` (e.g. "INT", "HUP") ignored, a disposition it inherits as from `cmd &` or `nohup`.
pub fn command_ignoring(signal: &str, args: &[&str]) -> Command {
    let script = format!("trap '' {signal}; exec \"$0\" \"$@\"");
    let mut command = Command::new("sh");
    command.args(["-c", &script, env!("CARGO_BIN_EXE_trainer")]);
    command.args(args);
    command
}

/// Waits until each run folder of `runs` has a losses.csv row on disk (it is learning, and its
/// logs are flushed while it goes on), at most 120 s.
pub fn wait_until_learning(runs: &[&Path]) {
    let learning = |run: &&Path| {
        std::fs::read_to_string(run.join("losses.csv")).is_ok_and(|t| t.lines().count() > 1)
    };
    let started = Instant::now();
    while !runs.iter().all(learning) && started.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        runs.iter().all(learning),
        "no losses.csv row on disk 120 s into the runs"
    );
}

/// Sends `signal` (a `kill` name, e.g. "INT") to `child`.
pub fn send(signal: &str, child: &Child) {
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
}
