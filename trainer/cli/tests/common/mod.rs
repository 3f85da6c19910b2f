//! Helpers shared by the trainer's integration tests: the real Pendulum FMU and the real binary.

#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

/// Runs the `trainer` binary with `args`, asserting success.
pub fn trainer(args: &[&str]) -> Output {
    let output = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(args)
        .output()
        .expect("run trainer");
    assert!(
        output.status.success(),
        "trainer {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// Runs `trainer` expecting failure; returns stderr.
pub fn failure(args: &[&str]) -> String {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(args)
        .output()
        .expect("run trainer");
    assert!(!output.status.success(), "trainer {args:?} should fail");
    assert!(
        output.stdout.is_empty(),
        "nothing on stdout when failing: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    String::from_utf8(output.stderr).unwrap()
}

/// A fresh temporary folder.
pub fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().expect("temporary folder")
}

/// `trainer fit` on the pendulum into `run_dir` plus `extra` flags (e.g. `--resume`), asserting success.
pub fn fit(run_dir: &Path, extra: &[&str]) -> Output {
    with_fit_args(run_dir, extra, trainer)
}

/// `trainer fit` on the pendulum into `run_dir` plus `extra` flags, expecting failure; returns stderr.
pub fn fit_failure(run_dir: &Path, extra: &[&str]) -> String {
    with_fit_args(run_dir, extra, failure)
}

fn with_fit_args<T>(run_dir: &Path, extra: &[&str], run: impl FnOnce(&[&str]) -> T) -> T {
    let fmu = pendulum_fmu();
    let mut args = vec![
        "fit",
        fmu.to_str().unwrap(),
        "--run-dir",
        run_dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// The bytes of a run's checkpoint.
pub fn checkpoint(run_dir: &Path) -> Vec<u8> {
    std::fs::read(run_dir.join("checkpoint.bin")).expect("checkpoint written")
}
