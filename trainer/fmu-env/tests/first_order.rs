//! FmuEnv and VecEnv on the FMI 2.0 first-order test FMU (tests/c/first_order_fmi2.c).

mod common;

use common::{description2, first_order2, first_order2_with, lag, x0, GUID2};
use fmu_env::{Binding, EnvError, FmuEnv, ResetMode, VecEnv};

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn default_binding_roles_scaling_reward_and_truncation() {
    let dir = tmp();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), None).unwrap();
    let spec = env.spec().clone();
    assert_eq!(spec.action_names, ["u"]);
    assert_eq!((spec.action_low[0], spec.action_high[0]), (-3.0, 1.0));
    // reward and terminated are roles, last_comm_point is local, tau/seed are parameters.
    assert_eq!(spec.observation_names, ["x", "y"]);
    assert_eq!(spec.step_size, 0.1);
    assert_eq!(spec.max_episode_steps, Some(20)); // (2 - 0) / 0.1
    assert_eq!(spec.fmi_version, "2.0");

    let seed = 123;
    let obs = env.reset(seed).unwrap();
    let mut x = x0(seed);
    assert_eq!(obs, [x as f32, (2.0 * x) as f32]);
    // Action 0.5 in [-1, 1] is u = -3 + 0.75 * 4 = 0.
    for k in 1..=20 {
        let step = env.step(&[0.5]).unwrap();
        x = lag(x, 0.0, 0.1, 1.0);
        assert_eq!(step.observation, [x as f32, (2.0 * x) as f32]);
        assert_eq!(step.reward, -x * x);
        assert!(!step.terminated);
        assert_eq!(step.truncated, k == 20, "step {k}");
    }
    let over = env.step(&[0.0]).unwrap_err();
    assert!(over.to_string().contains("call reset"), "{over}");
}

#[test]
fn action_bounds_map_to_declared_min_and_max_and_terminated_output_ends_episode() {
    let dir = tmp();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), None).unwrap();
    env.reset(500).unwrap(); // x0 = 0
    let step = env.step(&[1.0]).unwrap();
    assert_eq!(
        f64::from(step.observation[0]),
        lag(0.0, 1.0, 0.1, 1.0) as f32 as f64
    );
    env.reset(500).unwrap();
    // Action -1 is u = -3: x falls below -2.5 (the model's `terminated`) after a few steps.
    let mut x = 0.0;
    let mut steps = 0;
    loop {
        let step = env.step(&[-1.0]).unwrap();
        x = lag(x, -3.0, 0.1, 1.0);
        steps += 1;
        assert_eq!(step.terminated, x < -2.5);
        if step.terminated {
            break;
        }
        assert!(steps < 20, "never terminated");
    }
    assert_eq!(steps, 18);
}

#[test]
fn time_is_t0_plus_k_h_not_an_accumulated_sum() {
    let dir = tmp();
    let binding = Binding::from_toml_str(
        r#"
        observations = ["x", "last_comm_point"]
        max_episode_steps = 1000
        "#,
    )
    .unwrap();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), Some(&binding)).unwrap();
    env.reset(0).unwrap();
    let mut accumulated = 0.0f64;
    let mut last_comm_point = 0.0;
    for _ in 0..1000 {
        let step = env.step(&[0.0]).unwrap();
        last_comm_point = step.observation[1];
        accumulated += 0.1;
    }
    // The FMU saw the step k = 999 start at 999 * 0.1 exactly.
    assert_eq!(last_comm_point, (999.0 * 0.1) as f32);
    assert_eq!(env.time(), 1000.0 * 0.1);
    assert_ne!(
        accumulated,
        1000.0 * 0.1,
        "the test needs a step size that accumulates error"
    );
}

#[test]
fn same_seed_same_bits_and_seed_reaches_the_fmu() {
    let dir = tmp();
    let fmu = first_order2(dir.path(), "plain", &[]);
    let run = |seed: u64| {
        let mut env = FmuEnv::load(&fmu, None).unwrap();
        let mut trace = env.reset(seed).unwrap();
        for k in 0..20 {
            let a = ((k as f32) * 0.37).sin();
            let step = env.step(&[a]).unwrap();
            trace.extend(step.observation);
            trace.push(step.reward as f32);
        }
        trace.iter().map(|v| v.to_bits()).collect::<Vec<u32>>()
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
}

/// Resets `env` with seed 42, steps, resets with 42 again: the same initial observation both
/// times. Returns the counters (fmi resets, reinstantiations, refused resets).
fn reset_twice(env: &mut FmuEnv) -> (u64, u64, u64) {
    let first = env.reset(42).unwrap();
    env.step(&[1.0]).unwrap();
    assert_eq!(first, env.reset(42).unwrap());
    let stats = env.stats();
    (
        stats.fmi_resets,
        stats.reinstantiations,
        stats.refused_resets,
    )
}

#[test]
fn reset_uses_fmi2_reset_and_restores_the_initial_state() {
    let dir = tmp();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), None).unwrap();
    assert_eq!(reset_twice(&mut env), (1, 0, 0));
}

#[test]
fn refused_reset_falls_back_to_a_fresh_instance() {
    let dir = tmp();
    let mut env =
        FmuEnv::load(&first_order2(dir.path(), "refuse", &["REFUSE_RESET"]), None).unwrap();
    assert_eq!(reset_twice(&mut env), (0, 1, 1));
}

#[test]
fn reset_mode_reinstantiate_always_makes_a_fresh_instance() {
    let dir = tmp();
    let binding = Binding {
        reset: Some(ResetMode::Reinstantiate),
        ..Binding::default()
    };
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), Some(&binding)).unwrap();
    for _ in 0..3 {
        env.reset(1).unwrap();
        env.step(&[0.0]).unwrap();
    }
    let stats = env.stats();
    assert_eq!(
        (stats.resets, stats.fmi_resets, stats.reinstantiations),
        (3, 0, 2)
    );
}

#[test]
fn toml_binding_overrides_order_ranges_parameters_expressions_and_time() {
    let dir = tmp();
    let binding = Binding::from_toml_str(
        r#"
        step_size = 0.2
        start_time = 1.0
        max_episode_steps = 3
        actions = [{ name = "u", min = -1.0, max = 1.0 }]
        observations = ["y", "x"]
        reward = "-(x^2) - 0.5 * u^2"
        terminated = "x > 0.15"
        seed_parameter = "seed"
        [parameters]
        tau = 2.0
        "#,
    )
    .unwrap();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), Some(&binding)).unwrap();
    let spec = env.spec().clone();
    assert_eq!(spec.observation_names, ["y", "x"]);
    assert_eq!((spec.action_low[0], spec.action_high[0]), (-1.0, 1.0));
    assert_eq!(
        (spec.step_size, spec.start_time, spec.max_episode_steps),
        (0.2, 1.0, Some(3))
    );

    env.reset(500).unwrap(); // x0 = 0
    let mut x = 0.0;
    let u = 1.0; // action 1 -> max of the overridden range
    for k in 1..=3 {
        let step = env.step(&[1.0]).unwrap();
        x = lag(x, u, 0.2, 2.0); // tau = 2 was set before initialisation
        assert_eq!(step.observation, [(2.0 * x) as f32, x as f32]);
        assert_eq!(step.reward, -(x * x) - 0.5 * u * u);
        assert_eq!(step.terminated, x > 0.15);
        assert_eq!(step.truncated, k == 3);
        if step.terminated {
            assert_eq!(k, 2);
            return;
        }
    }
    panic!("the terminated expression never fired");
}

#[test]
fn binding_errors_name_the_problem() {
    let dir = tmp();
    let fmu = first_order2(dir.path(), "plain", &[]);
    let cases = [
        (
            "observations = [\"nope\"]",
            "observation `nope` is not a variable",
        ),
        (
            "actions = [\"x\"]",
            "binding: action `x` is an output of type Real; actions must be float inputs (Real; \
             FMI 3.0: Float64 or Float32, scalars or array elements)",
        ),
        ("reward = \"x +* 2\"", "reward expression `x +* 2`"),
        ("reward = \"q * 2\"", "uses `q`, which is not a variable"),
        ("terminated = \"x + 1\"", "terminated expression `x + 1`"),
        (
            "seed_parameter = \"terminated\"",
            "seed parameter `terminated` is of type Boolean",
        ),
        (
            "[parameters]\ntau = true",
            "parameter `tau` is of type Real",
        ),
        (
            "[parameters]\nx = 1.0",
            "binding: `x` is an output of type Real, not a parameter",
        ),
        ("step_size = -1.0", "step size -1 is not a positive number"),
        (
            "actions = [{ name = \"u\", min = 1.0, max = 1.0 }]",
            "empty or infinite range",
        ),
    ];
    for (toml, expected) in cases {
        let binding = Binding::from_toml_str(toml).unwrap();
        let error = FmuEnv::load(&fmu, Some(&binding)).err().expect(toml);
        assert!(matches!(error, EnvError::Binding(_)), "{toml}: {error:?}");
        assert!(error.to_string().contains(expected), "{toml}: {error}");
    }
    let unknown = Binding::from_toml_str("stepsize = 0.1").unwrap_err();
    assert!(
        unknown.to_string().contains("unknown field `stepsize`"),
        "{unknown}"
    );
}

#[test]
fn fmu_carried_binding_is_the_default_and_caller_binding_wins() {
    let dir = tmp();
    let carried = b"observations = [\"y\"]\nreward = \"y\"\n";
    let fmu = first_order2_with(
        dir.path(),
        "carried",
        &[],
        &common::description2("2.0", common::GUID2),
        &[("resources/rl_binding.toml", carried)],
    );
    let env = FmuEnv::load(&fmu, None).unwrap();
    assert_eq!(env.spec().observation_names, ["y"]);
    assert_eq!(env.binding_source(), &fmu_env::BindingSource::Fmu);
    let env = FmuEnv::load(&fmu, Some(&Binding::default())).unwrap();
    assert_eq!(env.spec().observation_names, ["x", "y"]);
}

#[test]
fn step_error_is_recoverable_and_recover_makes_a_working_instance() {
    let dir = tmp();
    let mut env =
        FmuEnv::load(&first_order2(dir.path(), "err", &["STEP_ERROR_AT=3"]), None).unwrap();
    let first = env.reset(9).unwrap();
    env.step(&[0.0]).unwrap();
    env.step(&[0.0]).unwrap();
    let error = env.step(&[0.0]).unwrap_err();
    assert!(error.is_recoverable(), "{error}");
    assert_eq!(error.to_string(), "fmi2DoStep returned Error at t = 0.2");
    let refused = env.step(&[0.0]).unwrap_err();
    assert!(
        refused.to_string().contains("call reset or recover"),
        "{refused}"
    );
    env.recover().unwrap();
    assert_eq!(env.reset(9).unwrap(), first);
    env.step(&[0.0]).unwrap();
    assert_eq!(env.stats().reinstantiations, 1);
}

#[test]
fn nan_output_is_a_recoverable_error_naming_the_variable() {
    let dir = tmp();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "nan", &["NAN_AT=2"]), None).unwrap();
    env.reset(1).unwrap();
    env.step(&[0.0]).unwrap();
    let error = env.step(&[0.0]).unwrap_err();
    assert!(
        matches!(error, EnvError::NonFinite { ref variable, .. } if variable == "x"),
        "{error:?}"
    );
    assert!(error.is_recoverable());
    assert!(
        error
            .to_string()
            .contains("non-finite value for `x` (NaN) at t = 0.2"),
        "{error}"
    );
}

#[test]
fn misuse_is_an_error_not_a_panic() {
    let dir = tmp();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), None).unwrap();
    assert!(env
        .step(&[0.0])
        .unwrap_err()
        .to_string()
        .contains("call reset first"));
    env.reset(0).unwrap();
    assert!(env
        .step(&[0.0, 1.0])
        .unwrap_err()
        .to_string()
        .contains("2 values"));
    assert!(env
        .step(&[f32::NAN])
        .unwrap_err()
        .to_string()
        .contains("`u`) is NaN"));
}

/// A fixed, varied action sequence for instance `i` at step `k`.
fn action(i: usize, k: usize) -> Vec<f32> {
    vec![((i * 31 + k * 7) as f32 * 0.173).sin()]
}

#[test]
fn vec_env_is_send() {
    fn assert_send<T: Send>() {}
    assert_send::<VecEnv>();
}

#[test]
fn vec_env_matches_stepping_instances_one_by_one() {
    let dir = tmp();
    let fmu = first_order2(dir.path(), "plain", &[]);
    let seeds = [11, 222, 333, 444];
    let mut vec_env = VecEnv::new(&fmu, None, seeds.len()).unwrap();
    assert_eq!(vec_env.spec().observation_names, ["x", "y"]);
    let mut batched = vec![vec_env.reset(&seeds).unwrap()];
    for k in 0..25 {
        let actions: Vec<Vec<f32>> = (0..seeds.len()).map(|i| action(i, k)).collect();
        let steps = if k % 2 == 0 {
            vec_env.step(&actions).unwrap()
        } else {
            vec_env.step_async(&actions).unwrap();
            vec_env.step_wait().unwrap()
        };
        let mut observations = Vec::new();
        for (i, step) in steps.iter().enumerate() {
            observations.push(step.observation.clone());
            if step.truncated || step.terminated {
                observations[i] = vec_env.reset_at(i, seeds[i] + 1).unwrap();
            }
        }
        batched.push(observations);
    }

    for (i, &seed) in seeds.iter().enumerate() {
        let mut env = FmuEnv::load(&fmu, None).unwrap();
        let mut alone = vec![env.reset(seed).unwrap()];
        for k in 0..25 {
            let step = env.step(&action(i, k)).unwrap();
            alone.push(if step.truncated || step.terminated {
                env.reset(seed + 1).unwrap()
            } else {
                step.observation
            });
        }
        let column: Vec<Vec<f32>> = batched.iter().map(|row| row[i].clone()).collect();
        assert_eq!(column, alone, "instance {i}");
    }
}

#[test]
fn vec_env_turns_a_failed_step_into_a_flagged_truncation_and_recovers() {
    let dir = tmp();
    let fmu = first_order2(dir.path(), "err", &["STEP_ERROR_AT=2"]);
    let mut vec_env = VecEnv::new(&fmu, None, 2).unwrap();
    let start = vec_env.reset(&[5, 6]).unwrap();
    let first = vec_env.step(&[vec![0.0], vec![0.0]]).unwrap();
    assert!(first.iter().all(|s| s.failure.is_none()));
    let failed = vec_env.step(&[vec![0.0], vec![0.0]]).unwrap();
    for (step, before) in failed.iter().zip(&first) {
        assert!(step.truncated && !step.terminated);
        assert_eq!(
            step.failure.as_deref(),
            Some("fmi2DoStep returned Error at t = 0.1")
        );
        assert_eq!(step.observation, before.observation);
    }
    assert_eq!(vec_env.reset_at(0, 5).unwrap(), start[0]);
    assert_eq!(vec_env.reset_at(1, 6).unwrap(), start[1]);
    let stats = vec_env.stats().unwrap();
    assert!(
        stats
            .iter()
            .all(|s| s.reinstantiations == 1 && s.steps == 1 && s.failed_steps == 1),
        "{stats:?}"
    );
}

#[test]
fn vec_env_reports_load_errors_and_misuse() {
    let dir = tmp();
    let error = VecEnv::new(&dir.path().join("missing.fmu"), None, 2)
        .err()
        .unwrap();
    assert!(
        error.to_string().starts_with("instance 0: cannot read"),
        "{error}"
    );
    let fmu = first_order2(dir.path(), "plain", &[]);
    let mut vec_env = VecEnv::new(&fmu, None, 2).unwrap();
    assert!(vec_env
        .reset(&[1])
        .unwrap_err()
        .to_string()
        .contains("1 seeds for a VecEnv of 2"));
    let early = vec_env.step(&[vec![0.0], vec![0.0]]).unwrap_err();
    assert!(
        early.to_string().contains("instance 0: step before reset"),
        "{early}"
    );
    assert!(vec_env.step_wait().is_err());
}

#[test]
fn inspect_prints_model_binding_and_a_zero_action_run() {
    let dir = tmp();
    let fmu = first_order2(dir.path(), "plain", &[]);
    let text = fmu_env::inspect(&fmu, None).unwrap().text;
    for expected in [
        "FMI version    2.0\n",
        "interface      CoSimulation (modelIdentifier first_order)",
        "  interface      CoSimulation\n",
        "model          FirstOrder",
        "variables (8)",
        "binding (default rules)",
        "action 0       u in [-3, 1]",
        "observation 1   y",
        "reward         variable `reward`",
        "terminated     variable `terminated`",
        "seed           parameter `seed`",
        "step size      0.1",
        "episode        20 steps",
        "run: reset(seed 0), then 5 steps with zero action",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in\n{text}");
    }
    // Zero action is u = -1 (mid-range of [-3, 1]).
    let x1 = lag(x0(0), -1.0, 0.1, 1.0) as f32;
    assert!(text.contains(&format!("obs [{x1:?}, ")), "{text}");

    let binding = dir.path().join("b.toml");
    std::fs::write(&binding, "observations = [\"bogus\"]").unwrap();
    // A binding that fails: the variables first, then the reason.
    let inspection = fmu_env::inspect(&fmu, Some(&binding)).unwrap();
    assert!(
        inspection.text.contains("variables (8)"),
        "{}",
        inspection.text
    );
    assert!(
        !inspection.text.contains("binding ("),
        "{}",
        inspection.text
    );
    let problem = inspection.problem.expect("the binding fails");
    assert!(
        problem.to_string().contains("observation `bogus`"),
        "{problem}"
    );
}

#[test]
fn inspect_keeps_its_columns_with_long_numbers() {
    let dir = tmp();
    let description = description2("2.0", GUID2).replace(
        r#"<Real start="1"/>"#,
        r#"<Real start="3.141592653589793" min="-3.141592653589793" max="31415926.53589793"/>"#,
    );
    let fmu = first_order2_with(dir.path(), "long_numbers", &[], &description, &[]);
    let text = fmu_env::inspect(&fmu, None).unwrap().text;
    let table: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("variables ("))
        .skip(1)
        .take_while(|l| !l.is_empty())
        .collect();
    assert_eq!(table.len(), 9, "{text}");
    // The last column is right-aligned: every row ends where the header's `start` does.
    assert!(table.iter().all(|l| l.len() == table[0].len()), "{text}");
    let tau: Vec<&str> = table[7].split_whitespace().collect();
    assert_eq!(
        tau,
        [
            "tau",
            "parameter",
            "Real",
            "-3.141592653589793",
            "31415926.53589793",
            "3.141592653589793"
        ]
    );
    for row in &table {
        assert_eq!(row.split_whitespace().count(), 6, "{row}");
    }
}
