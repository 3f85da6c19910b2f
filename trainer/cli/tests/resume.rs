//! Resuming after an interruption continues bit-identically: the checkpoint of a run stopped
//! mid-episode and resumed equals the checkpoint of the uninterrupted run, byte for byte.

mod common;
use common::{checkpoint, fit, pendulum_fmu, scratch};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const RUN: &[&str] = &[
    "--warmup-steps",
    "300",
    "--eval-interval",
    "0",
    "--seed",
    "3",
];

#[test]
fn resume_mid_episode_is_bit_identical_to_an_uninterrupted_run() {
    let dir = scratch();
    let (whole, split) = (dir.path().join("whole"), dir.path().join("split"));
    fit(&whole, &[RUN, &["--total-steps", "900"]].concat());
    // 550 is inside an episode (pendulum episodes are 200 steps): resume replays its actions.
    fit(&split, &[RUN, &["--total-steps", "550"]].concat());
    let split_str = split.to_str().unwrap();
    let fmu = pendulum_fmu();
    common::trainer(&[
        "fit",
        fmu.to_str().unwrap(),
        "--run-dir",
        split_str,
        "--resume",
        "--total-steps",
        "900",
    ]);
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
fn resume_changes_the_schedule_only() {
    let dir = scratch();
    let run = dir.path().join("run");
    fit(&run, &[RUN, &["--total-steps", "350"]].concat());
    let fmu = pendulum_fmu();
    let run_str = run.to_str().unwrap();
    let resume = [
        "fit",
        fmu.to_str().unwrap(),
        "--run-dir",
        run_str,
        "--resume",
    ];
    for (extra, named) in [
        (&["--set", "gamma=0.5"][..], "`gamma` cannot change"),
        (&["--seed", "9"][..], "--seed cannot change"),
        (&["--set", "eval_episodes=two"][..], "eval_episodes=two"),
    ] {
        let stderr = common::failure(&[&resume[..], extra].concat());
        assert!(stderr.contains(named), "{extra:?}: {stderr}");
    }
    let schedule = ["--total-steps", "400", "--set", "checkpoint_interval=50"];
    common::trainer(&[&resume[..], &schedule[..]].concat());
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("checkpoint_interval = 50"), "{config}");
}

#[test]
fn ctrl_c_writes_a_checkpoint_that_resumes_bit_identically() {
    let dir = scratch();
    let (whole, interrupted) = (dir.path().join("whole"), dir.path().join("interrupted"));
    fit(&whole, &[RUN, &["--total-steps", "1500"]].concat());
    let fmu = pendulum_fmu();
    let child = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args([
            "fit",
            fmu.to_str().unwrap(),
            "--run-dir",
            interrupted.to_str().unwrap(),
            "--total-steps",
            "1500",
        ])
        .args(RUN)
        .stdout(Stdio::piped())
        .spawn()
        .expect("start trainer");
    // interrupt once learning has started (the config is written at start-up)
    let started = Instant::now();
    while !interrupted.join("config.toml").exists() && started.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(1500));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill -INT");
    assert!(status.success());
    let output = child.wait_with_output().expect("trainer exits");
    assert!(
        output.status.success(),
        "trainer did not exit cleanly on Ctrl-C"
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("interrupted at step"),
        "no interruption message: {stdout}"
    );
    let args = [
        "fit",
        fmu.to_str().unwrap(),
        "--run-dir",
        interrupted.to_str().unwrap(),
        "--resume",
    ];
    common::trainer(&args);
    assert!(
        checkpoint(&whole) == checkpoint(&interrupted),
        "interrupted and resumed run differs"
    );
}
