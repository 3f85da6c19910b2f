//! `FmuEnv::step_inputs`: a step in FMU units, on the FMI 2.0 first-order test FMU
//! (tests/c/first_order_fmi2.c, input `u` declared in [-3, 1]).

mod common;

use common::{first_order2, lag, x0};
use fmu_env::FmuEnv;

#[test]
fn inputs_are_set_as_given_neither_scaled_nor_clipped() {
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), None).unwrap();
    let seed = 7;
    env.reset(seed).unwrap();
    let mut x = x0(seed);
    // 0.3 is no action's image under an exact f32 round trip; 1.5 lies outside [-3, 1].
    for u in [0.3, -2.9, 1.5] {
        let step = env.step_inputs(&[u]).unwrap();
        x = lag(x, u, 0.1, 1.0);
        assert_eq!(step.observation, [x as f32, (2.0 * x) as f32], "u = {u}");
        assert_eq!(step.reward, -x * x);
    }
}

#[test]
fn step_inputs_and_step_drive_the_same_episode() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = first_order2(dir.path(), "plain", &[]);
    let (mut scaled, mut direct) = (
        FmuEnv::load(&fmu, None).unwrap(),
        FmuEnv::load(&fmu, None).unwrap(),
    );
    assert_eq!(scaled.reset(3).unwrap(), direct.reset(3).unwrap());
    // action a in [-1, 1] is u = -3 + (a + 1) / 2 * 4
    for (a, u) in [(0.5f32, 0.0), (-1.0, -3.0), (1.0, 1.0), (-0.25, -1.5)] {
        assert_eq!(
            scaled.step(&[a]).unwrap(),
            direct.step_inputs(&[u]).unwrap(),
            "a = {a}"
        );
    }
}

#[test]
fn bad_inputs_are_refused_by_name_and_the_episode_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(&first_order2(dir.path(), "plain", &[]), None).unwrap();
    let early = env.step_inputs(&[0.0]).unwrap_err().to_string();
    assert!(early.contains("call reset first"), "{early}");
    env.reset(0).unwrap();
    let nan = env.step_inputs(&[f64::NAN]).unwrap_err().to_string();
    assert!(nan.contains("action 0 (`u`) is NaN"), "{nan}");
    let length = env.step_inputs(&[0.0, 1.0]).unwrap_err().to_string();
    assert!(
        length.contains("action has 2 values, the environment has 1 actions"),
        "{length}"
    );
    env.step_inputs(&[0.0]).unwrap();
}
