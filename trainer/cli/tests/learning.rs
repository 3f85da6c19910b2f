//! SAC learns Pendulum through the FMU: the deterministic policy's mean return over 10
//! evaluation episodes is at least -200 after 10k steps with a fixed seed (SB3 2.9.2, same
//! settings, on gymnasium's Pendulum-v1: -137 +- 75 after 10k steps). The exported policy
//! file, run by policy-runtime on the FMU (`trainer eval`), scores the same.

mod common;
mod fixtures;
use common::{fit, pendulum_fmu, scratch, trainer};
use policy_runtime::Policy;
use std::path::Path;

/// `trainer eval POLICY pendulum.fmu --json` plus `extra`, parsed.
fn pendulum_eval(policy: &Path, extra: &[&str]) -> serde_json::Value {
    serde_json::from_str(&fixtures::eval_json(policy, "pendulum.fmu", extra)).unwrap()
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
        pendulum_eval(&run.join("policy.bin"), &[])
    );
}

/// `export --no-names` writes the same policy without the names section.
fn check_no_names(run: &Path) {
    let unnamed = run.join("unnamed.bin");
    trainer(&[
        "export",
        run.to_str().unwrap(),
        "--no-names",
        "--out",
        unnamed.to_str().unwrap(),
    ]);
    let (named, unnamed) = (
        std::fs::read(run.join("policy.bin")).unwrap(),
        std::fs::read(unnamed).unwrap(),
    );
    let (named, unnamed) = (
        Policy::parse(&named).unwrap(),
        Policy::parse(&unnamed).unwrap(),
    );
    assert!(named.observation_names().is_some() && unnamed.observation_names().is_none());
    let (mut a, mut b) = ([0.0f32], [0.0f32]);
    named.act(&[0.6, -0.8, 1.5], &mut a).unwrap();
    unnamed.act(&[0.6, -0.8, 1.5], &mut b).unwrap();
    assert_eq!(a, b);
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
    let shipped = pendulum_eval(&run.join("policy.bin"), &["--seed", &seed]);
    let shipped = shipped["mean"].as_f64().unwrap();
    assert!(
        (shipped - mean).abs() < 1.0,
        "policy file scores {shipped}, the trainer's evaluation {mean}"
    );
    check_sidecar(&run, mean);
    check_no_names(&run);
}
