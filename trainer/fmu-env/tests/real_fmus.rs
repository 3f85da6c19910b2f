//! The project's own FMUs, target/fmu/pendulum.fmu and target/fmu/hopper.fmu, built by
//! `cargo xtask fmu`. A missing FMU fails these tests (CI builds them first).

mod common;

use common::workspace_fmu;
use fmu_env::{BindingSource, FmuEnv, VecEnv};

/// Pendulum-v1 constants (gymnasium): g, m, l, dt, max speed.
const G: f64 = 10.0;
const DT: f64 = 0.05;
const MAX_SPEED: f64 = 8.0;

fn angle_normalize(x: f64) -> f64 {
    (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

#[test]
fn pendulum_default_binding() {
    let env = FmuEnv::load(&workspace_fmu("pendulum.fmu"), None).unwrap();
    let spec = env.spec();
    assert_eq!(spec.fmi_version, "2.0");
    assert_eq!(
        spec.observation_names,
        ["cos_theta", "sin_theta", "angular_velocity"]
    );
    assert_eq!(spec.action_names, ["torque"]);
    assert_eq!((spec.action_low[0], spec.action_high[0]), (-2.0, 2.0));
    assert_eq!(spec.step_size, 0.05);
    assert_eq!(spec.max_episode_steps, Some(200));
}

#[test]
fn pendulum_inspect() {
    let text = fmu_env::inspect(&workspace_fmu("pendulum.fmu"), None)
        .unwrap()
        .text;
    for expected in [
        "FMI version    2.0\n",
        "interface      CoSimulation (modelIdentifier pendulum)",
        "  interface      CoSimulation\n",
        "model          Pendulum",
        "binding (default rules)",
        "action 0       torque in [-2, 2]",
        "observation 2   angular_velocity",
        "seed           parameter `seed`",
        "step size      0.05",
        "episode        200 steps",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in\n{text}");
    }
}

#[test]
fn pendulum_follows_gymnasium_dynamics_and_reward_for_a_whole_episode() {
    let mut env = FmuEnv::load(&workspace_fmu("pendulum.fmu"), None).unwrap();
    let mut obs = env.reset(3).unwrap();
    for k in 1..=200 {
        let action = ((k as f32) * 0.21).sin();
        let torque = 2.0 * f64::from(action);
        let (cos, sin, w) = (f64::from(obs[0]), f64::from(obs[1]), f64::from(obs[2]));
        let theta = sin.atan2(cos);
        // Pendulum-v1: new_w = clip(w + (3g/(2l) sin th + 3/(m l^2) u) dt), with m = l = 1.
        let new_w =
            (w + (3.0 * G / 2.0 * theta.sin() + 3.0 * torque) * DT).clamp(-MAX_SPEED, MAX_SPEED);
        let reward = -(angle_normalize(theta).powi(2) + 0.1 * w * w + 0.001 * torque * torque);

        let step = env.step(&[action]).unwrap();
        let tolerance = 1e-4 * (1.0 + w.abs());
        assert!(
            (f64::from(step.observation[2]) - new_w).abs() < tolerance,
            "step {k}: w {} vs {new_w}",
            step.observation[2]
        );
        assert!(
            (step.reward - reward).abs() < 1e-4,
            "step {k}: reward {} vs {reward}",
            step.reward
        );
        let norm = step.observation[0].powi(2) + step.observation[1].powi(2);
        assert!((norm - 1.0).abs() < 1e-5);
        assert!(!step.terminated);
        assert_eq!(step.truncated, k == 200);
        obs = step.observation;
    }
}

#[test]
fn pendulum_seeds_and_fmi2_reset() {
    let fmu = workspace_fmu("pendulum.fmu");
    let mut env = FmuEnv::load(&fmu, None).unwrap();
    let first = env.reset(17).unwrap();
    for _ in 0..50 {
        env.step(&[1.0]).unwrap();
    }
    assert_eq!(
        env.reset(17).unwrap(),
        first,
        "fmi2Reset + seed 17 restores the start"
    );
    assert_ne!(env.reset(18).unwrap(), first, "another seed, another start");
    let stats = env.stats();
    assert_eq!((stats.fmi_resets, stats.reinstantiations), (2, 0));
    let mut fresh = FmuEnv::load(&fmu, None).unwrap();
    assert_eq!(fresh.reset(17).unwrap(), first);
}

#[test]
fn pendulum_vec_env_matches_single_instances() {
    let fmu = workspace_fmu("pendulum.fmu");
    let seeds = [1, 2, 3];
    let mut vec_env = VecEnv::new(&fmu, None, seeds.len()).unwrap();
    let start = vec_env.reset(&seeds).unwrap();
    let action = |i: usize, k: usize| vec![((i + 3 * k) as f32 * 0.41).cos()];
    let mut batched = Vec::new();
    for k in 0..100 {
        let actions: Vec<_> = (0..seeds.len()).map(|i| action(i, k)).collect();
        batched.push(vec_env.step(&actions).unwrap());
    }
    for (i, &seed) in seeds.iter().enumerate() {
        let mut env = FmuEnv::load(&fmu, None).unwrap();
        assert_eq!(env.reset(seed).unwrap(), start[i]);
        for (k, row) in batched.iter().enumerate() {
            assert_eq!(
                env.step(&action(i, k)).unwrap(),
                row[i],
                "instance {i}, step {k}"
            );
        }
    }
}

#[test]
fn hopper_uses_its_carried_binding_and_falls_with_zero_torque() {
    let mut env = FmuEnv::load(&workspace_fmu("hopper.fmu"), None).unwrap();
    assert_eq!(env.binding_source(), &BindingSource::Fmu);
    let spec = env.spec().clone();
    assert_eq!(
        spec.action_names,
        ["thigh_torque", "leg_torque", "foot_torque"]
    );
    assert!(
        spec.action_low.iter().all(|&l| l == -1.0) && spec.action_high.iter().all(|&h| h == 1.0)
    );
    assert_eq!(spec.observation_names.len(), 15);
    assert_eq!(spec.max_episode_steps, Some(1000));
    assert_eq!(spec.step_size, 0.0165);

    let first = env.reset(5).unwrap();
    assert_eq!(first.len(), 15);
    let mut ended = None;
    for k in 1..=1000 {
        let step = env.step(&[0.0, 0.0, 0.0]).unwrap();
        assert!(step.reward.is_finite());
        if step.terminated || step.truncated {
            ended = Some((k, step.terminated));
            break;
        }
    }
    let (steps, terminated) = ended.expect("the episode ends within 1000 steps");
    assert!(
        terminated && steps < 1000,
        "an unpowered hopper falls (ended after {steps} steps)"
    );
    assert_eq!(env.reset(5).unwrap(), first);
}

#[test]
fn hopper_vec_env_matches_single_instances() {
    let fmu = workspace_fmu("hopper.fmu");
    let seeds = [8, 9];
    let mut vec_env = VecEnv::new(&fmu, None, 2).unwrap();
    vec_env.reset(&seeds).unwrap();
    let actions = [vec![0.5, -0.2, 0.1], vec![-0.3, 0.4, -0.9]];
    // Episodes that end are restarted with seed + 100, the same way in both runs.
    let mut batched = Vec::new();
    for _ in 0..60 {
        let steps = vec_env.step(&actions).unwrap();
        for (i, step) in steps.iter().enumerate() {
            if step.terminated || step.truncated {
                vec_env.reset_at(i, seeds[i] + 100).unwrap();
            }
        }
        batched.push(steps);
    }
    for (i, &seed) in seeds.iter().enumerate() {
        let mut env = FmuEnv::load(&fmu, None).unwrap();
        env.reset(seed).unwrap();
        for (k, row) in batched.iter().enumerate() {
            let step = env.step(&actions[i]).unwrap();
            assert_eq!(step, row[i], "instance {i}, step {k}");
            if step.terminated || step.truncated {
                env.reset(seed + 100).unwrap();
            }
        }
    }
}
