//! SAC learns Pendulum through the FMU: the deterministic policy's mean return over 10
//! evaluation episodes is at least -200 after 10k steps with a fixed seed (SB3 2.9.2, same
//! settings, on gymnasium's Pendulum-v1: -137 +- 75 after 10k steps). The exported policy
//! file, run by policy-runtime on the FMU, scores the same.

mod common;
use common::{fit, pendulum_fmu, scratch, trainer};
use fmu_env::FmuEnv;
use policy_runtime::Policy;

/// Mean return of the exported policy on the FMU, evaluation seeds 1e9 + i as in `trainer fit`.
fn runtime_mean_return(policy_file: &std::path::Path, episodes: u64) -> f64 {
    let bytes = std::fs::read(policy_file).unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let mut env = FmuEnv::load(&pendulum_fmu(), None).unwrap();
    let (low, high) = (
        env.spec().action_low[0] as f32,
        env.spec().action_high[0] as f32,
    );
    let mut total = 0.0;
    for i in 0..episodes {
        let mut obs = env.reset(1_000_000_000 + i).unwrap();
        loop {
            let mut torque = [0.0f32];
            policy.act(&obs, &mut torque).unwrap();
            // back to the environment's [-1, 1] action scale
            let step = env
                .step(&[(torque[0] - low) / (high - low) * 2.0 - 1.0])
                .unwrap();
            total += step.reward;
            obs = step.observation;
            if step.terminated || step.truncated {
                break;
            }
        }
    }
    total / episodes as f64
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
    let evals = std::fs::read_to_string(run.join("evals.csv")).unwrap();
    let last = evals.lines().last().unwrap();
    let fields: Vec<&str> = last.split(',').collect();
    assert_eq!(fields[0], "10000", "no evaluation at step 10000: {evals}");
    let mean: f64 = fields[1].parse().unwrap();
    assert!(
        mean >= -200.0,
        "mean evaluation return {mean} < -200 after 10k steps ({last})"
    );
    assert!(run.join("learning_curve.png").is_file());

    let fmu = pendulum_fmu();
    let export = [
        "export",
        run.to_str().unwrap(),
        "--eval-fmu",
        fmu.to_str().unwrap(),
    ];
    trainer(&export);
    let shipped = runtime_mean_return(&run.join("policy.bin"), 10);
    assert!(
        (shipped - mean).abs() < 1.0,
        "policy file scores {shipped}, the trainer's evaluation {mean}"
    );

    // the sidecar says where the policy came from and what `trainer eval` measures for it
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
    let last = sidecar["training_evaluations"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    assert_eq!(
        (last["step"].as_u64(), last["mean"].as_f64()),
        (Some(10000), Some(mean))
    );
    let policy = run.join("policy.bin");
    let eval = [
        "eval",
        policy.to_str().unwrap(),
        fmu.to_str().unwrap(),
        "--json",
    ];
    let evaluation: serde_json::Value = serde_json::from_slice(&trainer(&eval).stdout).unwrap();
    assert_eq!(sidecar["evaluation"], evaluation);
}
