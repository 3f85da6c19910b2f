//! Model Exchange FMUs (tests/c/*.c over me_fmi2.h) as environments: the integration against
//! closed-form solutions, state, time and step events by the FMI rules, a stiff model under BDF,
//! and the broken variants each refused with one clear error.

mod common;

use common::{model_exchange, model_exchange2};
use fmu_env::model::FmiVersion;
use fmu_env::{Binding, EnvError, FmuEnv};
use std::path::{Path, PathBuf};

fn fmu(dir: &Path, model: &str) -> PathBuf {
    model_exchange2(dir, model, model, &[])
}

fn with_binding(text: &str) -> Binding {
    Binding::from_toml_str(text).unwrap()
}

/// Steps `env` with zero actions until the episode ends; the observations after each step.
fn zero_action_run(env: &mut FmuEnv, seed: u64) -> Vec<Vec<f32>> {
    env.reset(seed).unwrap();
    let actions = vec![0.0; env.spec().action_names.len()];
    let mut observations = vec![];
    loop {
        let step = env.step(&actions).unwrap();
        observations.push(step.observation);
        if step.terminated || step.truncated {
            return observations;
        }
    }
}

#[test]
fn the_bouncing_ball_bounces_at_the_closed_form_times() {
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(&fmu(dir.path(), "bouncing_ball"), None).unwrap();
    assert_eq!(
        env.interface().kind,
        fmu_env::model::InterfaceKind::ModelExchange
    );
    assert_eq!(env.spec().observation_names, ["h", "v"]);
    let run = zero_action_run(&mut env, 0);
    assert_eq!(run.len(), 300);
    // h(0) = 1, g = 9.81, e = 0.7: impacts at t1 = sqrt(2/g), then every 2 e^k v1 / g later.
    let g: f64 = 9.81;
    let v1 = (2.0 * g).sqrt();
    let mut impacts = vec![v1 / g];
    let mut speed = v1;
    while speed * 0.7 >= 0.1 && impacts.len() < 12 {
        speed *= 0.7;
        impacts.push(impacts.last().unwrap() + 2.0 * speed / g);
    }
    let stats = env.solver_stats().unwrap();
    let in_run: Vec<f64> = impacts.into_iter().filter(|&t| t < 3.0).collect();
    // every impact and the rising edges after it (z = h leaves h <= 0) are state events
    assert!(
        stats.state_events as usize >= in_run.len(),
        "{stats:?} for impacts {in_run:?}"
    );
    // between impacts h follows the parabola: check h at t = 0.3 (free fall) and 0.6 (first rebound)
    let h = |k: usize| f64::from(run[k - 1][0]);
    assert!(
        (h(30) - (1.0 - 0.5 * g * 0.09)).abs() < 1e-5,
        "h(0.3) = {}",
        h(30)
    );
    let t1 = v1 / g;
    let rebound = 0.7 * v1 * (0.6 - t1) - 0.5 * g * (0.6 - t1).powi(2);
    assert!(
        (h(60) - rebound).abs() < 1e-4,
        "h(0.6) = {} vs {rebound}",
        h(60)
    );
    // it ends at rest on the floor
    assert_eq!(run.last().unwrap(), &vec![0.0, 0.0]);
}

#[test]
fn the_fmi3_bouncing_ball_gives_the_fmi2_one_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path3 = model_exchange(dir.path(), "bouncing_ball", "ball3", &[], FmiVersion::V3);
    let mut env3 = FmuEnv::load(&path3, None).unwrap();
    assert_eq!(env3.spec().fmi_version, "3.0");
    assert_eq!(env3.interface().model_identifier, "bouncing_ball3");
    let mut env2 = FmuEnv::load(&fmu(dir.path(), "bouncing_ball"), None).unwrap();
    assert_eq!(
        zero_action_run(&mut env3, 300),
        zero_action_run(&mut env2, 300)
    );
    assert_eq!(env3.solver_stats(), env2.solver_stats());
}

#[test]
fn time_events_switch_at_their_announced_times_and_the_state_follows_the_exponential() {
    let dir = tempfile::tempdir().unwrap();
    let binding = with_binding(r#"observations = ["x", "a", "events"]"#);
    let mut env = FmuEnv::load(&fmu(dir.path(), "time_events"), Some(&binding)).unwrap();
    let seed = 900; // x(0) = 0.4
    let run = zero_action_run(&mut env, seed);
    assert_eq!(run.len(), 20);
    // x' = a - x: x(t) = a + (x(t_k) - a) exp(-(t - t_k)) between switches at k * 0.37
    let (mut x, mut a, mut t) = (0.4, 1.0, 0.0);
    let mut expected = vec![];
    for k in 1..=20 {
        let end = k as f64 * 0.1;
        while let Some(switch) = [0.37, 0.74, 1.11, 1.48, 1.85]
            .into_iter()
            .find(|&s| s > t && s <= end)
        {
            x = a + (x - a) * (-(switch - t)).exp();
            (a, t) = (-a, switch);
        }
        x = a + (x - a) * (-(end - t)).exp();
        t = end;
        expected.push((x, a));
    }
    for (k, (obs, (x, a))) in run.iter().zip(&expected).enumerate() {
        assert!(
            (f64::from(obs[0]) - x).abs() < 1e-5,
            "step {k}: {} vs {x}",
            obs[0]
        );
        assert_eq!(f64::from(obs[1]), *a, "step {k}");
    }
    assert_eq!(run.last().unwrap()[2], 5.0);
    assert_eq!(env.solver_stats().unwrap().time_events, 5);
}

#[test]
fn the_stiff_robertson_model_integrates_under_bdf_without_a_step_collapse() {
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(&fmu(dir.path(), "robertson"), None).unwrap();
    let run = zero_action_run(&mut env, 0);
    assert_eq!(run.len(), 80);
    // y(40) of the Robertson problem (Hairer & Wanner's reference values)
    let last = run.last().unwrap();
    let reference = [0.7158270687, 9.185534764e-6, 0.2841637457];
    for (i, (&y, r)) in last.iter().zip(reference).enumerate() {
        assert!(
            ((f64::from(y) - r) / r).abs() < 1e-3,
            "y{} = {y} vs {r}",
            i + 1
        );
    }
    let stats = env.solver_stats().unwrap();
    assert!(stats.steps < 2_000, "{stats:?}");
}

#[test]
fn an_explicit_method_on_the_stiff_model_stops_with_a_hint_instead_of_hanging() {
    let dir = tempfile::tempdir().unwrap();
    let binding = with_binding("[solver]\nmethod = \"dopri5\"\nmax_steps = 500\n");
    let mut env = FmuEnv::load(&fmu(dir.path(), "robertson"), Some(&binding)).unwrap();
    env.reset(0).unwrap();
    let error = (0..80)
        .find_map(|_| env.step(&[0.0]).err())
        .expect("dopri5 fails on Robertson");
    let message = error.to_string();
    assert!(matches!(error, EnvError::Solver { .. }), "{message}");
    assert!(
        message.contains("max_steps") || message.contains("stiff"),
        "{message}"
    );
}

#[test]
fn every_method_agrees_on_the_oscillator_within_its_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let path = fmu(dir.path(), "oscillator");
    let run = |method: &str| {
        let text = format!("[solver]\nmethod = \"{method}\"\nrtol = 1e-8\natol = 1e-10\n");
        let mut env = FmuEnv::load(&path, Some(&with_binding(&text))).unwrap();
        env.reset(7).unwrap();
        (0..100)
            .map(|k| env.step(&[((k as f32) * 0.3).sin()]).unwrap().observation)
            .collect::<Vec<_>>()
    };
    let reference = run("dop853");
    for method in ["bdf", "esdirk34", "dopri5"] {
        let other = run(method);
        let worst = reference
            .iter()
            .flatten()
            .zip(other.iter().flatten())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "{method}: max difference {worst}");
    }
}

#[test]
fn reset_reenters_initialisation_and_repeats_the_episode_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(&fmu(dir.path(), "bouncing_ball"), None).unwrap();
    let first = zero_action_run(&mut env, 250);
    let again = zero_action_run(&mut env, 250);
    assert_eq!(first, again);
    assert!(env.stats().fmi_resets >= 1);
    assert_ne!(zero_action_run(&mut env, 10)[0], first[0]);
}

/// The first error of a zero-action episode of the broken `model` built with `define`.
fn first_error(model: &str, define: &str, binding: Option<&str>) -> EnvError {
    let dir = tempfile::tempdir().unwrap();
    let path = model_exchange2(dir.path(), model, "broken", &[define]);
    let binding = binding.map(with_binding);
    let mut env = FmuEnv::load(&path, binding.as_ref()).unwrap();
    let reset = env.reset(0);
    let Ok(_) = reset else {
        return reset.unwrap_err();
    };
    loop {
        match env.step(&[0.0]) {
            Err(e) => return e,
            Ok(step) => assert!(!step.truncated, "{model} with {define} ran to the end"),
        }
    }
}

#[test]
fn nan_derivatives_are_refused_with_their_time() {
    let error = first_error("time_events", "NAN_DERIVATIVES", None);
    let EnvError::Solver {
        model,
        reason,
        time,
    } = &error
    else {
        panic!("{error}")
    };
    assert_eq!(model, "TimeEvents");
    let nan = "derivative of continuous state 0 is NaN, at states [";
    assert!(reason.contains(nan), "{error}");
    assert!((0.5..=0.6).contains(time), "{error}");
    let message = error.to_string();
    assert!(
        message.starts_with("TimeEvents (Model Exchange) at t = 0.5"),
        "{message}"
    );
    assert!(error.is_recoverable());
}

#[test]
fn an_event_iteration_that_never_converges_is_an_error_not_a_hang() {
    let error = first_error("bouncing_ball", "EVENT_LOOP", None);
    let message = error.to_string();
    assert!(
        message.contains("event iteration did not converge"),
        "{message}"
    );
    assert!(message.contains("fmi2NewDiscreteStates"), "{message}");
}

#[test]
fn a_blow_up_stops_the_solver_before_the_step_end_with_its_time() {
    let error = first_error(
        "time_events",
        "BLOWUP",
        Some("[solver]\nmax_steps = 5000\n"),
    );
    let EnvError::Solver { time, reason, .. } = &error else {
        panic!("{error}")
    };
    // x = 1 / (0.5 - t): infinite at t = 0.5, where the solver stops
    assert!((0.4..=0.501).contains(time), "{error}");
    assert!(!reason.is_empty());
}

#[test]
fn binding_errors_name_the_interface_and_the_solver_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = fmu(dir.path(), "oscillator");
    let load = |text: &str| {
        FmuEnv::load(&path, Some(&with_binding(text)))
            .err()
            .unwrap()
            .to_string()
    };
    let message = load("interface = \"co-simulation\"");
    assert!(
        message.contains("has no CoSimulation interface"),
        "{message}"
    );
    let message = load("[solver]\nrtol = -1.0\n");
    assert!(
        message.contains("rtol = -1: must be a finite number > 0"),
        "{message}"
    );
    let message = Binding::from_toml_str("[solver]\nmethod = \"radau5\"\n")
        .unwrap_err()
        .to_string();
    assert!(message.contains("radau5"), "{message}");
    // a co-simulation FMU with a [solver] table
    let cs = common::first_order2(dir.path(), "first_order", &[]);
    let error = FmuEnv::load(&cs, Some(&with_binding("[solver]\nmethod = \"bdf\"\n")))
        .err()
        .unwrap();
    assert!(
        error
            .to_string()
            .contains("[solver] applies to model exchange"),
        "{error}"
    );
}

#[test]
fn inspect_shows_the_interface_the_structure_and_the_solver() {
    let dir = tempfile::tempdir().unwrap();
    let text = fmu_env::inspect(&fmu(dir.path(), "oscillator"), None)
        .unwrap()
        .text;
    for expected in [
        "interface      ModelExchange (modelIdentifier oscillator)",
        "ME structure   2 continuous states, 1 event indicators",
        "  interface      ModelExchange\n",
        "  solver         esdirk34, rtol 1e-6, atol 1e-8, max_steps 100000",
        "t = 0.05       obs [",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in\n{text}");
    }
}

#[test]
fn a_model_without_states_finds_its_state_events_on_time_alone() {
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(&fmu(dir.path(), "clock"), None).unwrap();
    assert_eq!(env.spec().observation_names, ["ticks"]);
    let run = zero_action_run(&mut env, 0);
    // z = t - (0.55 + 0.5 ticks): ticks at 0.55, 1.05, 1.55
    let ticks: Vec<f32> = run.iter().map(|o| o[0]).collect();
    let expected: Vec<f32> = (1..=20)
        .map(|k| {
            [0.55, 1.05, 1.55]
                .iter()
                .filter(|&&t| t <= k as f64 * 0.1)
                .count() as f32
        })
        .collect();
    assert_eq!(ticks, expected);
    let stats = env.solver_stats().unwrap();
    // one time-line step per RL step, and one more for the rest of each step with an event
    assert_eq!((stats.state_events, stats.steps), (3, 23));
    let last = stats.last_event_time.unwrap();
    assert!((last - 1.55).abs() <= 1e-10 * 1.55 * 2.0, "{last}");
}

#[test]
fn zeno_bounces_exhaust_the_step_budget_instead_of_hanging() {
    // v_min = 0: the ball never rests, its bounces pile up towards t = 2.56 s (a Zeno point)
    let binding = "[parameters]\nv_min = 0.0\n[solver]\nmax_steps = 2000\n";
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(
        &fmu(dir.path(), "bouncing_ball"),
        Some(&with_binding(binding)),
    )
    .unwrap();
    env.reset(0).unwrap();
    let error = (0..300)
        .find_map(|_| env.step(&[0.0]).err())
        .expect("the Zeno point stops it");
    let EnvError::Solver { reason, time, .. } = &error else {
        panic!("{error}")
    };
    assert!(
        reason.contains("solver steps and events in one RL step"),
        "{error}"
    );
    assert!((2.4..2.7).contains(time), "{error}");
}
