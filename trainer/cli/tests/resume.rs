//! Resuming after an interruption continues bit-identically: the checkpoint of a run stopped
//! mid-episode and resumed equals the checkpoint of the uninterrupted run, byte for byte; so does
//! that of a run stopped by Ctrl-C, SIGTERM or SIGHUP and resumed.

mod common;
use common::{
    checkpoint, command_ignoring, fit, fit_command, pendulum_fmu, scratch, send,
    wait_until_learning, SHORT_RUN,
};
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

/// The runs of these tests: short, seed 3, each with its own --total-steps.
fn run(total_steps: &str) -> Vec<&str> {
    [SHORT_RUN, &["--seed", "3", "--total-steps", total_steps]].concat()
}

#[test]
fn resume_mid_episode_is_bit_identical_to_an_uninterrupted_run() {
    let dir = scratch();
    let (whole, split) = (dir.path().join("whole"), dir.path().join("split"));
    fit(&whole, &run("900"));
    // 550 is inside an episode (pendulum episodes are 200 steps): resume replays its actions.
    fit(&split, &run("550"));
    fit(&split, &["--resume", "--total-steps", "900"]);
    assert!(
        checkpoint(&whole) == checkpoint(&split),
        "resumed run differs from the uninterrupted one"
    );
    for log in ["episodes.csv", "losses.csv"] {
        let read = |d: &std::path::Path| std::fs::read_to_string(d.join(log)).unwrap();
        assert_eq!(read(&whole), read(&split), "{log} differs");
    }
}

#[test]
fn command_txt_records_the_command_of_every_session() {
    let dir = scratch();
    let split = dir.path().join("split");
    fit(&split, &run("310"));
    let refused = common::fit_failure(&split, &["--resume", "--seed", "4"]);
    assert!(refused.contains("--seed cannot change"), "{refused}");
    fit(&split, &["--resume", "--total-steps", "320"]);
    let text = std::fs::read_to_string(split.join("command.txt")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let (fmu, folder) = (pendulum_fmu(), split.to_str().unwrap().to_string());
    let fit = format!("fit {} --run-dir {folder}", fmu.to_str().unwrap());
    assert_eq!(lines.len(), 2, "one line per session that ran: {text}");
    assert!(
        lines[0].ends_with(&format!("{fit} {}", run("310").join(" "))),
        "{text}"
    );
    assert!(
        lines[1].ends_with(&format!("{fit} --resume --total-steps 320")),
        "{text}"
    );
    assert!(lines[0].contains("trainer"), "the program first: {text}");
}

#[test]
fn resume_changes_the_schedule_only() {
    let dir = scratch();
    let folder = dir.path().join("run");
    fit(&folder, &run("350"));
    for (extra, named) in [
        (&["--set", "gamma=0.5"][..], "`gamma` cannot change"),
        (&["--seed", "9"][..], "--seed cannot change"),
        (&["--set", "eval_episodes=two"][..], "eval_episodes=two"),
    ] {
        let stderr = common::fit_failure(&folder, &[&["--resume"][..], extra].concat());
        assert!(stderr.contains(named), "{extra:?}: {stderr}");
    }
    let schedule = ["--total-steps", "400", "--set", "checkpoint_interval=50"];
    common::fit(&folder, &[&["--resume"][..], &schedule[..]].concat());
    let config = std::fs::read_to_string(folder.join("config.toml")).unwrap();
    assert!(config.contains("checkpoint_interval = 50"), "{config}");
}

/// Starts `trainer fit` on the pendulum into `run_dir` for 1500 steps, sends `signal` (a `kill`
/// name) once learning has started, and returns its stdout after asserting the exit status.
fn fit_stopped_by(signal: &str, run_dir: &Path, exit_code: i32) -> String {
    let mut command = fit_command(&pendulum_fmu(), run_dir, &run("1500"));
    // SAFETY: between fork and exec the closure only calls signal(2), which is async-signal-safe.
    // SIGHUP back to its default action, should this test run under `nohup` (the run would
    // otherwise keep it ignored, as it must).
    unsafe {
        command.pre_exec(|| {
            libc::signal(libc::SIGHUP, libc::SIG_DFL);
            Ok(())
        })
    };
    let child = command
        .stdout(Stdio::piped())
        .spawn()
        .expect("start trainer");
    wait_until_learning(&[run_dir]);
    send(signal, &child);
    let output = child.wait_with_output().expect("trainer exits");
    assert_eq!(
        output.status.code(),
        Some(exit_code),
        "trainer did not exit with 128 + the number of SIG{signal}"
    );
    String::from_utf8(output.stdout).unwrap()
}

/// A run stopped by `signal` leaves a checkpoint from which `--resume` ends with the same bytes
/// as the uninterrupted run, and says so naming the signal and the checkpoint.
fn stop_and_resume_is_bit_identical(signal: &str, exit_code: i32) {
    let dir = scratch();
    let (whole, interrupted) = (dir.path().join("whole"), dir.path().join("interrupted"));
    fit(&whole, &run("1500"));
    let stdout = fit_stopped_by(signal, &interrupted, exit_code);
    let checkpoint_file = interrupted.join("checkpoint.bin");
    let expected = format!(
        "interrupted by SIG{signal} at step {{}}: checkpoint written to {}; continue with --resume --run-dir {}",
        checkpoint_file.display(),
        interrupted.display()
    );
    let step: u64 = stdout
        .trim()
        .strip_prefix(&format!("interrupted by SIG{signal} at step "))
        .and_then(|rest| rest.split(':').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no interruption message: {stdout:?}"));
    assert_eq!(stdout.trim(), expected.replace("{}", &step.to_string()));
    assert!(step > 300 && step < 1500, "stopped at step {step}");
    fit(&interrupted, &["--resume"]);
    assert!(
        checkpoint(&whole) == checkpoint(&interrupted),
        "interrupted and resumed run differs"
    );
    for log in ["episodes.csv", "losses.csv"] {
        let read = |d: &Path| std::fs::read_to_string(d.join(log)).unwrap();
        assert_eq!(read(&whole), read(&interrupted), "{log} differs");
    }
}

#[test]
fn ctrl_c_writes_a_checkpoint_that_resumes_bit_identically() {
    stop_and_resume_is_bit_identical("INT", 130);
}

#[test]
fn sigterm_writes_a_checkpoint_that_resumes_bit_identically() {
    stop_and_resume_is_bit_identical("TERM", 143);
}

#[test]
fn sighup_writes_a_checkpoint_that_resumes_bit_identically() {
    stop_and_resume_is_bit_identical("HUP", 129);
}

/// Under `nohup` (SIGHUP ignored when the process starts, here by the shell's `trap '' HUP`, kept
/// across `exec`) a hangup stays ignored: the run goes on, and SIGINT still stops it at a checkpoint.
#[test]
fn a_hangup_ignored_at_start_stays_ignored() {
    let dir = scratch();
    let run_dir = dir.path().join("nohup");
    let fmu = pendulum_fmu();
    let fit = [
        "fit",
        fmu.to_str().unwrap(),
        "--run-dir",
        run_dir.to_str().unwrap(),
    ];
    let child = command_ignoring("HUP", &[&fit[..], &run("100000")].concat())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start sh");
    wait_until_learning(&[&run_dir]);
    send("HUP", &child);
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        !run_dir.join("checkpoint.bin").exists(),
        "the run stopped at a checkpoint on an ignored SIGHUP"
    );
    send("INT", &child);
    let output = child.wait_with_output().expect("trainer exits");
    assert_eq!(
        output.status.code(),
        Some(130),
        "SIGINT still stops the run"
    );
    assert!(run_dir.join("checkpoint.bin").is_file());
}
