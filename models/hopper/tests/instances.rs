//! The Hopper FMU's instances: determinism, resets, snapshots, memory, and refusals.

use fmi2_export::testing::{last_message, TestInstance};
use fmi2_export::types::{Fmi2FmuState, Fmi2Status};
use hopper::{vr, Hopper};
use std::path::Path;

mod common;

use common::{resources, started, DT};

fn all_outputs() -> Vec<u32> {
    (vr::OBSERVATIONS..vr::JOINT_ANGLES + 3)
        .filter(|&r| r != vr::TERMINATED)
        .collect()
}

/// `n` steps of a deterministic pseudo-random action sequence; every output as bits.
fn rollout(h: &TestInstance<Hopper>, n: usize) -> Vec<u64> {
    let outputs = all_outputs();
    let mut bits = Vec::new();
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for k in 0..n {
        for i in 0..3 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let a = (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            assert_eq!(h.set_real(vr::COMMANDS + i, a), Fmi2Status::Ok);
        }
        assert_eq!(
            h.do_step(k as f64 * DT, DT),
            Fmi2Status::Ok,
            "{}",
            last_message()
        );
        bits.extend(h.get_reals(&outputs).into_iter().map(f64::to_bits));
    }
    bits
}

fn observation(h: &TestInstance<Hopper>) -> Vec<f64> {
    h.get_reals(&(vr::OBSERVATIONS..vr::OBSERVATIONS + 15).collect::<Vec<_>>())
}

#[test]
fn two_instances_with_one_seed_give_the_same_bits_and_other_seeds_differ() {
    let (a, b, c) = (started(11), started(11), started(12));
    assert_eq!(observation(&a), observation(&b));
    assert_ne!(observation(&a), observation(&c));
    assert_eq!(rollout(&a, 300), rollout(&b, 300));
}

#[test]
fn reset_then_replay_gives_the_same_bits_as_a_fresh_instance() {
    let mut h = started(21);
    let first = rollout(&h, 400);
    assert_eq!(h.reset(), Fmi2Status::Ok);
    assert_eq!(h.initialize(&[(vr::SEED, 21)], &[]), Fmi2Status::Ok);
    assert_eq!(rollout(&h, 400), first);
    // Without an explicit seed, fmi2Reset advances it: the next episode is seed 22's.
    assert_eq!(h.reset(), Fmi2Status::Ok);
    assert_eq!(h.initialize(&[], &[]), Fmi2Status::Ok);
    assert_eq!(observation(&h), observation(&started(22)));
}

#[test]
fn noise_scale_and_initial_angles_set_the_start_pose() {
    let h = {
        let mut h = TestInstance::<Hopper>::new(Some(&resources())).unwrap();
        let reals = [
            (vr::NOISE_SCALE, 0.0),
            (vr::INITIAL_ANGLES, -0.5),
            (vr::INITIAL_ANGLES + 1, -1.0),
            (vr::INITIAL_ANGLES + 2, 0.25),
        ];
        assert_eq!(h.initialize(&[], &reals), Fmi2Status::Ok);
        h
    };
    let angles = h.get_reals(&[vr::JOINT_ANGLES, vr::JOINT_ANGLES + 1, vr::JOINT_ANGLES + 2]);
    assert_eq!(angles, vec![-0.5, -1.0, 0.25]);
    let bad = TestInstance::<Hopper>::new(Some(&resources())).unwrap();
    assert_eq!(bad.set_real(vr::NOISE_SCALE, 2.0), Fmi2Status::Warning);
    // SAFETY: a live component.
    unsafe {
        fmi2_export::api::enter_initialization_mode::<Hopper>(bad.raw());
        assert_eq!(
            fmi2_export::api::exit_initialization_mode::<Hopper>(bad.raw()),
            Fmi2Status::Error
        );
    }
    assert!(
        last_message().contains("noise_scale 2 is outside [0, 1]"),
        "{}",
        last_message()
    );
    drop(bad);
}

#[test]
fn fmu_state_snapshots_replay_exactly() {
    let h = started(31);
    rollout(&h, 25);
    let mut state: Fmi2FmuState = std::ptr::null_mut();
    // SAFETY: a live component and a valid state slot.
    unsafe {
        assert_eq!(
            fmi2_export::api::get_fmu_state::<Hopper>(h.raw(), &mut state),
            Fmi2Status::Ok
        );
        let time_after = 25.0 * DT;
        let run = |h: &TestInstance<Hopper>| {
            let outputs = all_outputs();
            let mut bits = Vec::new();
            for k in 0..40 {
                h.set_real(vr::COMMANDS, (k as f64 * 0.3).sin());
                assert_eq!(h.do_step(time_after + k as f64 * DT, DT), Fmi2Status::Ok);
                bits.extend(h.get_reals(&outputs).into_iter().map(f64::to_bits));
            }
            bits
        };
        let after = run(&h);
        assert_eq!(
            fmi2_export::api::set_fmu_state::<Hopper>(h.raw(), state),
            Fmi2Status::Ok
        );
        assert_eq!(run(&h), after);
        assert_eq!(
            fmi2_export::api::free_fmu_state::<Hopper>(h.raw(), &mut state),
            Fmi2Status::Ok
        );
    }
}

#[test]
fn instantiation_without_resources_names_the_problem() {
    let err = TestInstance::<Hopper>::new(None).err().expect("refused");
    assert!(err.contains("needs its resources folder"), "{err}");
    let err = TestInstance::<Hopper>::new(Some(Path::new("/nonexistent")))
        .err()
        .expect("refused");
    assert!(err.contains("floor.sdf"), "{err}");
}

#[test]
fn nan_commands_are_discarded_and_off_grid_steps_taken() {
    let h = started(51);
    assert_eq!(h.set_real(vr::COMMANDS, f64::NAN), Fmi2Status::Discard);
    assert!(
        last_message().contains("'thigh_torque' = NaN"),
        "{}",
        last_message()
    );
    assert_eq!(h.do_step(0.0, -DT), Fmi2Status::Error);
    assert!(
        last_message().contains("-0.0165 is not a positive number of seconds"),
        "{}",
        last_message()
    );
    // 1.5 control steps take one, the next 1.5 reach the third control instant.
    assert_eq!(h.do_step(0.0, DT * 1.5), Fmi2Status::Ok);
    assert_eq!(h.do_step(DT * 1.5, DT * 1.5), Fmi2Status::Ok);
    assert_eq!(h.do_step(DT * 3.0, DT * 3.0), Fmi2Status::Ok);
    assert!(!h.get_boolean(vr::TERMINATED));
}

#[test]
fn the_rl_binding_lists_the_fifteen_observations_in_order() {
    let text = std::fs::read_to_string(resources().join("rl_binding.toml")).unwrap();
    let listed: Vec<&str> = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix('"')?.split('"').next())
        .collect();
    let d = <Hopper as fmi2_export::Model>::description();
    let declared: Vec<&str> = (vr::OBSERVATIONS..vr::OBSERVATIONS + 15)
        .map(|r| d.variables[r as usize].name)
        .collect();
    assert_eq!(listed, declared);
}

#[test]
fn a_broken_resource_file_gets_bullets_own_reason() {
    let dir = std::env::temp_dir().join(format!("hopper-broken-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(resources().join("hopper.xml"), dir.join("hopper.xml")).unwrap();
    let no_inertia = r#"<sdf version="1.6"><world name="w"><model name="floor"><static>1</static><link name="floor"><inertial><mass>0</mass></inertial></link></model></world></sdf>"#;
    std::fs::write(dir.join("floor.sdf"), no_inertia).unwrap();
    let err = TestInstance::<Hopper>::new(Some(&dir))
        .err()
        .expect("refused");
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        err.contains("floor.sdf failed") && err.contains("inertia"),
        "{err}"
    );
}
