//! FMI 3.0 co-simulation support, on the FMI 3.0 first-order model (tests/c/first_order_fmi3.c).
//! It has no reward output: its resources/rl_binding.toml gives the reward as an expression, and
//! it ends episodes itself through fmi3DoStep's terminateSimulation.

mod common;

use common::{first_order3, lag, x0};
use fmu_env::{BindingSource, FmuEnv, Order, VecEnv};

const CARRIED_BINDING: &str = r#"
observations = ["x"]
reward = "-(x^2) - 0.01 * u^2"
max_episode_steps = 20
"#;

#[test]
fn fmi3_fmu_with_carried_binding_steps_resets_and_terminates() {
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(&first_order3(dir.path(), Some(CARRIED_BINDING)), None).unwrap();
    assert_eq!(env.binding_source(), &BindingSource::Fmu);
    let spec = env.spec().clone();
    assert_eq!(spec.fmi_version, "3.0");
    assert_eq!(spec.action_names, ["u"]);
    assert_eq!((spec.action_low[0], spec.action_high[0]), (-3.0, 1.0));
    assert_eq!(spec.observation_names, ["x"]);
    assert_eq!(
        (spec.start_time, spec.step_size, spec.max_episode_steps),
        (0.5, 0.25, Some(20))
    );

    // The UInt64 seed parameter receives the seed.
    let seed = 250;
    let first = env.reset(seed).unwrap();
    assert_eq!(first, [x0(seed) as f32]);
    let mut x = x0(seed);
    let u = -3.0; // action -1
    for k in 1..=20 {
        let step = env.step(&[-1.0]).unwrap();
        x = lag(x, u, 0.25, 1.0);
        assert_eq!(step.observation, [x as f32]);
        assert_eq!(step.reward, -(x * x) - 0.01 * u * u);
        assert_eq!(env.time(), 0.5 + k as f64 * 0.25);
        // The FMU asks to terminate once x < -2.5, at step 7.
        assert_eq!(step.terminated, x < -2.5, "step {k}");
        if step.terminated {
            assert_eq!(k, 7);
            break;
        }
    }
    assert_eq!(env.reset(seed).unwrap(), first);
    assert_eq!(env.stats().fmi_resets, 1);
}

#[test]
fn fmi3_vec_env_matches_single_instances() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = first_order3(dir.path(), Some(CARRIED_BINDING));
    let seeds = [3, 400];
    let mut vec_env = VecEnv::new(&fmu, None, 2).unwrap();
    vec_env.reset(&seeds).unwrap();
    let actions = [vec![0.3], vec![-0.6]];
    let batched: Vec<_> = (0..5).map(|_| vec_env.step(&actions).unwrap()).collect();
    for (i, &seed) in seeds.iter().enumerate() {
        let mut env = FmuEnv::load(&fmu, None).unwrap();
        env.reset(seed).unwrap();
        for row in &batched {
            assert_eq!(env.step(&actions[i]).unwrap(), row[i]);
        }
    }
}

#[test]
fn advance_steps_in_fmu_units_and_resets_where_asked() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = first_order3(dir.path(), Some(CARRIED_BINDING));
    let mut vec_env = VecEnv::new(&fmu, None, 2).unwrap();
    vec_env.reset(&[3, 400]).unwrap();
    let mut single = FmuEnv::load(&fmu, None).unwrap();
    single.reset(3).unwrap();
    // instance 0 steps with u = -2.2 (FMU units, as step_inputs sets them); instance 1 resets
    let orders = vec![Order::Step(vec![-2.2]), Order::Reset(9)];
    let steps = vec_env.advance(orders).unwrap();
    assert_eq!(steps[0], single.step_inputs(&[-2.2]).unwrap());
    let first = FmuEnv::load(&fmu, None).unwrap().reset(9).unwrap();
    assert_eq!(
        (
            steps[1].observation.clone(),
            steps[1].reward,
            steps[1].terminated,
            steps[1].truncated
        ),
        (first, 0.0, false, false),
        "a reset shows as a first observation, reward 0, no flags"
    );
    let wrong = vec_env.advance(vec![Order::Reset(1)]).unwrap_err();
    assert!(
        wrong.to_string().contains("1 orders for a VecEnv of 2"),
        "{wrong}"
    );
}

#[test]
fn fmi3_fmu_without_reward_and_without_binding_asks_for_one() {
    let dir = tempfile::tempdir().unwrap();
    let error = FmuEnv::load(&first_order3(dir.path(), None), None)
        .err()
        .unwrap();
    assert!(
        error.to_string().contains("no output named `reward`"),
        "{error}"
    );
}

#[test]
fn fmi3_array_elements_out_of_range_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = first_order3(dir.path(), Some(CARRIED_BINDING));
    let binding =
        fmu_env::Binding::from_toml_str("observations = [\"history[3]\"]\nreward = \"x\"").unwrap();
    let error = FmuEnv::load(&fmu, Some(&binding)).err().unwrap();
    assert_eq!(
        error.to_string(),
        "binding: observation `history[3]`: `history` (Float64[3]) has 3 elements, numbered from 0"
    );
    let text = fmu_env::inspect(&fmu, None).unwrap().text;
    assert!(
        text.contains(
            "FMI version    3.0\nmodel          FirstOrder3\ninterface      CoSimulation"
        ),
        "{text}"
    );
    assert!(text.contains("Float64[3]"), "{text}");
}
