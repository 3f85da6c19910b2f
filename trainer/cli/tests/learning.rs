//! SAC learns Pendulum through the FMU: the deterministic policy's mean return over 10
//! evaluation episodes is at least -200 after 10k steps with a fixed seed (SB3 2.9.2, same
//! settings, on gymnasium's Pendulum-v1: -137 +- 75 after 10k steps). The exported policy
//! file, run by policy-runtime on the FMU (`trainer eval`), scores the same.

mod common;
use common::{fit, pendulum_fmu, scratch, trainer};
use std::path::Path;

/// `trainer eval POLICY pendulum.fmu --json` plus `extra`, parsed.
fn eval_json(policy: &Path, extra: &[&str]) -> serde_json::Value {
    let fmu = pendulum_fmu();
    let mut args = vec![
        "eval",
        policy.to_str().unwrap(),
        fmu.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    serde_json::from_slice(&trainer(&args).stdout).unwrap()
}

/// The mean of the run's last evaluation (evals.csv), which must be at step 10000.
fn last_evaluation_mean(run: &Path) -> f64 {
    let evals = std::fs::read_to_string(run.join("evals.csv")).unwrap();
    let last = evals.lines().last().unwrap();
    let fields: Vec<&str> = last.split(',').collect();
    assert_eq!(fields[0], "10000", "no evaluation at step 10000: {evals}");
    fields[1].parse().unwrap()
}

/// The sidecar says where the policy came from and what `trainer eval` measures for it.
fn check_sidecar(run: &Path, mean: f64) {
    let sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("policy.json")).unwrap()).unwrap();
    assert_eq!(sidecar["policy"], "policy.bin");
    assert_eq!(
        (sidecar["steps"].as_u64(), sidecar["seed"].as_u64()),
        (Some(10000), Some(0))
    );
    assert_eq!(sidecar["config"]["warmup_steps"], 1000);
    assert!(
        sidecar["wall_clock_s"].as_f64().is_some_and(|s| s > 0.0),
        "{sidecar}"
    );
    let last = sidecar["training_evaluations"].as_array().unwrap().last();
    let last = last.unwrap();
    assert_eq!(
        (last["step"].as_u64(), last["mean"].as_f64()),
        (Some(10000), Some(mean))
    );
    assert_eq!(
        sidecar["evaluation"],
        eval_json(&run.join("policy.bin"), &[])
    );
}

#[test]
fn pendulum_reaches_minus_200_within_10k_steps() {
    let dir = scratch();
    let run = dir.path().join("pendulum");
    let flags = [
        "--total-steps",
        "10000",
        "--warmup-steps",
        "1000",
        "--eval-interval",
        "10000",
        "--seed",
        "0",
    ];
    fit(&run, &flags);
    let mean = last_evaluation_mean(&run);
    assert!(
        mean >= -200.0,
        "mean evaluation return {mean} < -200 after 10k steps"
    );
    assert!(run.join("learning_curve.png").is_file());

    let fmu = pendulum_fmu();
    trainer(&[
        "export",
        run.to_str().unwrap(),
        "--eval-fmu",
        fmu.to_str().unwrap(),
    ]);
    // the policy file on fit's evaluation seeds, through policy-runtime
    let seed = sac::training::EVAL_SEED_BASE.to_string();
    let shipped = eval_json(&run.join("policy.bin"), &["--seed", &seed]);
    let shipped = shipped["mean"].as_f64().unwrap();
    assert!(
        (shipped - mean).abs() < 1.0,
        "policy file scores {shipped}, the trainer's evaluation {mean}"
    );
    check_sidecar(&run, mean);
}
