//! The best checkpoint: `trainer fit` keeps the actor of the evaluation with the highest
//! validation mean as best.bin, a resumed run keeps it unless a later evaluation beats it, and
//! `trainer export --checkpoint best` writes the policy of that step, bit for bit.

mod common;
use common::{failure, fit, scratch, trainer, SHORT_RUN};
use std::path::Path;

const RUN: &[&str] = &[
    "--warmup-steps",
    "300",
    "--eval-interval",
    "300",
    "--set",
    "eval_episodes=2",
    "--seed",
    "4",
];

/// 300 warm-up steps and one evaluation at their end: the shortest run that writes best.bin.
const ONE_EVALUATION: &[&str] = &[
    "--total-steps",
    "300",
    "--warmup-steps",
    "300",
    "--eval-interval",
    "300",
];

/// (step, mean) of each evals.csv row.
fn evaluations(run: &Path) -> Vec<(u64, f64)> {
    let text = std::fs::read_to_string(run.join("evals.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            (fields[0].parse().unwrap(), fields[1].parse().unwrap())
        })
        .collect()
}

/// The step of the highest mean (the earliest of equal ones) and that mean.
fn argmax(evaluations: &[(u64, f64)]) -> (u64, f64) {
    evaluations
        .iter()
        .copied()
        .fold((0, f64::NEG_INFINITY), |best, e| match e.1 > best.1 {
            true => e,
            false => best,
        })
}

/// `trainer export RUN [--checkpoint best] -o OUT`; returns the policy bytes and the sidecar.
fn export(run: &Path, out: &Path, checkpoint: &str) -> (Vec<u8>, serde_json::Value) {
    let (run, out_str) = (run.to_str().unwrap(), out.to_str().unwrap());
    trainer(&["export", run, "--checkpoint", checkpoint, "-o", out_str]);
    let sidecar = std::fs::read(out.with_extension("json")).unwrap();
    (
        std::fs::read(out).unwrap(),
        serde_json::from_slice(&sidecar).unwrap(),
    )
}

#[test]
fn the_best_is_the_argmax_of_the_validation_means_across_resumes_and_exports_as_its_step() {
    let dir = scratch();
    let run = dir.path().join("run");
    let out = dir.path().join("best.fpol");
    fit(&run, &[RUN, &["--total-steps", "1200"]].concat());
    let mut best = argmax(&evaluations(&run));
    let mut bytes = std::fs::read(run.join("best.bin")).expect("best.bin written");
    // (with seed 4 here: the best stays at 300 through 1800 and is replaced at 2100)
    for total_steps in ["1800", "2100"] {
        fit(&run, &["--resume", "--total-steps", total_steps]);
        let now = argmax(&evaluations(&run));
        let after = std::fs::read(run.join("best.bin")).unwrap();
        match now == best {
            true => assert!(after == bytes, "best.bin replaced by a worse or equal one"),
            false => assert!(after != bytes, "best.bin not replaced by a better one"),
        }
        (best, bytes) = (now, after);
    }
    assert_eq!(evaluations(&run).len(), 7);
    let (best_step, best_mean) = best;
    let (best_policy, sidecar) = export(&run, &out, "best");
    assert_eq!(sidecar["checkpoint"], "best");
    assert_eq!(sidecar["steps"].as_u64(), Some(best_step));
    assert_eq!(sidecar["validation"]["step"].as_u64(), Some(best_step));
    assert_eq!(sidecar["validation"]["episodes"].as_u64(), Some(2));
    assert_eq!(sidecar["validation"]["mean"].as_f64(), Some(best_mean));
    assert_eq!(std::fs::read(run.join("best.bin")).unwrap(), bytes);

    // the same run stopped at the best's step: its latest checkpoint is the same actor
    let stopped = dir.path().join("stopped");
    let steps = best_step.to_string();
    fit(&stopped, &[RUN, &["--total-steps", &steps]].concat());
    let (stopped_policy, stopped_sidecar) = export(&stopped, &dir.path().join("at.fpol"), "latest");
    assert_eq!(stopped_sidecar["checkpoint"], "latest");
    assert!(stopped_sidecar["validation"].is_null());
    assert!(
        best_policy == stopped_policy,
        "best differs from the actor at step {best_step}"
    );
    let (latest_policy, _) = export(&run, &dir.path().join("latest.fpol"), "latest");
    assert_eq!(best_step == 2100, best_policy == latest_policy);
}

#[test]
fn a_run_without_evaluations_has_no_best_to_export() {
    let dir = scratch();
    let run = dir.path().join("run");
    fit(&run, &[SHORT_RUN, &["--total-steps", "200"]].concat());
    let error = failure(&["export", run.to_str().unwrap(), "--checkpoint", "best"]);
    assert!(
        error.contains("best.bin not found") && error.contains("eval_interval"),
        "{error}"
    );
}

#[test]
fn a_new_run_refuses_a_best_left_by_a_run_with_another_config() {
    let dir = scratch();
    let run = dir.path().join("run");
    fit(&run, ONE_EVALUATION);
    // a run stopped before its first checkpoint leaves best.bin without checkpoint.bin
    std::fs::remove_file(run.join("checkpoint.bin")).unwrap();
    let best = std::fs::read(run.join("best.bin")).unwrap();
    fit(&run, ONE_EVALUATION); // the same config: the same run started again
    std::fs::remove_file(run.join("checkpoint.bin")).unwrap();
    let error = common::fit_failure(&run, &[&["--seed", "9"][..], ONE_EVALUATION].concat());
    assert!(
        error.contains("best.bin is there without a checkpoint"),
        "{error}"
    );
    assert_eq!(std::fs::read(run.join("best.bin")).unwrap(), best);
}

#[test]
fn a_resume_refuses_a_damaged_best_before_training() {
    let dir = scratch();
    let run = dir.path().join("run");
    fit(&run, ONE_EVALUATION);
    std::fs::write(run.join("best.bin"), b"not a best").unwrap();
    let checkpoint = common::checkpoint(&run);
    let error = common::fit_failure(&run, &["--resume", "--total-steps", "600"]);
    assert!(error.contains("best.bin: not a best checkpoint"), "{error}");
    assert_eq!(common::checkpoint(&run), checkpoint, "checkpoint untouched");
}
