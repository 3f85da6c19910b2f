//! The FMI 2.0 export layer, driven through the exported C functions of the Pendulum FMU.

use fmi2_export::testing::{last_message, recording_callbacks as callbacks};
use fmi2_export::types::{
    Fmi2Component, Fmi2FmuState, Fmi2Status, FMI2_CO_SIMULATION, FMI2_MODEL_EXCHANGE,
};
use fmi2_export::Model;
use pendulum::fmi2_exports::*;
use pendulum::{vr, Pendulum};
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

fn guid() -> CString {
    CString::new(Pendulum::description().guid()).unwrap()
}

fn instantiate_with(guid: &CString, fmu_type: i32) -> Fmi2Component {
    let name = CString::new("test").unwrap();
    let functions = callbacks();
    unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            fmu_type,
            guid.as_ptr(),
            null(),
            &functions,
            0,
            0,
        )
    }
}

/// An instance initialised with `seed`, ready to step.
fn ready(seed: i32) -> Fmi2Component {
    let c = instantiate_with(&guid(), FMI2_CO_SIMULATION);
    assert!(!c.is_null(), "{}", last_message());
    unsafe {
        assert_eq!(fmi2SetInteger(c, &vr::SEED, 1, &seed), Fmi2Status::Ok);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Fmi2Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Fmi2Status::Ok);
    }
    c
}

fn observation(c: Fmi2Component) -> [f64; 3] {
    let refs = [vr::COS_THETA, vr::SIN_THETA, vr::ANGULAR_VELOCITY];
    let mut out = [0.0; 3];
    assert_eq!(
        unsafe { fmi2GetReal(c, refs.as_ptr(), 3, out.as_mut_ptr()) },
        Fmi2Status::Ok
    );
    out
}

/// Steps `n` control steps with a fixed torque sequence, returning every observation and reward as bits.
fn rollout(c: Fmi2Component, start_time: f64, n: usize) -> Vec<u64> {
    let mut bits = Vec::new();
    for k in 0..n {
        let torque = ((k as f64) * 0.7).sin() * 2.0;
        unsafe {
            assert_eq!(fmi2SetReal(c, &vr::TORQUE, 1, &torque), Fmi2Status::Ok);
            assert_eq!(
                fmi2DoStep(c, start_time + k as f64 * 0.05, 0.05, 1),
                Fmi2Status::Ok,
                "{}",
                last_message()
            );
            let mut reward = 0.0;
            fmi2GetReal(c, &vr::REWARD, 1, &mut reward);
            bits.push(reward.to_bits());
        }
        bits.extend(observation(c).map(f64::to_bits));
    }
    bits
}

#[test]
fn instantiate_refuses_a_wrong_guid_a_wrong_type_and_no_name() {
    let wrong = CString::new("{not-the-guid}").unwrap();
    assert!(instantiate_with(&wrong, FMI2_CO_SIMULATION).is_null());
    assert!(
        last_message().contains("GUID mismatch"),
        "{}",
        last_message()
    );
    assert!(instantiate_with(&guid(), FMI2_MODEL_EXCHANGE).is_null());
    assert!(
        last_message().contains("co-simulation only"),
        "{}",
        last_message()
    );
    let functions = callbacks();
    let c = unsafe {
        fmi2Instantiate(
            null(),
            FMI2_CO_SIMULATION,
            guid().as_ptr(),
            null(),
            &functions,
            0,
            0,
        )
    };
    assert!(c.is_null());
    // NULL callbacks are tolerated (messages are dropped).
    let name = CString::new("quiet").unwrap();
    let c = unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            FMI2_CO_SIMULATION,
            guid().as_ptr(),
            null(),
            null(),
            0,
            0,
        )
    };
    assert!(!c.is_null());
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn calls_in_the_wrong_state_are_errors_not_crashes() {
    let c = instantiate_with(&guid(), FMI2_CO_SIMULATION);
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.05, 1), Fmi2Status::Error);
        assert!(last_message().contains("not allowed in state Instantiated"));
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(c, &vr::COS_THETA, 1, &mut x), Fmi2Status::Error);
        assert_eq!(fmi2ExitInitializationMode(c), Fmi2Status::Error);
        assert_eq!(fmi2Terminate(c), Fmi2Status::Error);
        assert_eq!(fmi2DoStep(null_mut(), 0.0, 0.05, 1), Fmi2Status::Error);
        assert_eq!(fmi2GetReal(c, null(), 1, null_mut()), Fmi2Status::Error);
        fmi2FreeInstance(c);
        fmi2FreeInstance(null_mut());
    }
    let c = ready(1);
    unsafe {
        let seed = 5;
        assert_eq!(fmi2SetInteger(c, &vr::SEED, 1, &seed), Fmi2Status::Error);
        assert!(
            last_message().contains("parameter 'seed' is fixed"),
            "{}",
            last_message()
        );
        let x = 1.0;
        assert_eq!(fmi2SetReal(c, &vr::COS_THETA, 1, &x), Fmi2Status::Error);
        assert_eq!(fmi2SetReal(c, &99, 1, &x), Fmi2Status::Error);
        assert!(last_message().contains("no variable has value reference 99"));
        assert_eq!(fmi2SetInteger(c, &vr::TORQUE, 1, &seed), Fmi2Status::Error);
        assert!(last_message().contains("is not a Integer"));
        assert_eq!(fmi2Terminate(c), Fmi2Status::Ok);
        assert_eq!(fmi2DoStep(c, 0.0, 0.05, 1), Fmi2Status::Error);
        assert_eq!(fmi2Reset(c), Fmi2Status::Ok);
        fmi2FreeInstance(c);
    }
}

#[test]
fn step_sizes_must_be_positive_and_times_must_match() {
    let c = ready(2);
    unsafe {
        for bad in [f64::NAN, 0.0, -0.05, f64::INFINITY] {
            assert_eq!(fmi2DoStep(c, 0.0, bad, 1), Fmi2Status::Error);
            assert!(
                last_message().contains("is not a positive number of seconds"),
                "{bad}: {}",
                last_message()
            );
        }
        assert_eq!(fmi2DoStep(c, 0.3, 0.05, 1), Fmi2Status::Error);
        assert!(
            last_message().contains("does not match"),
            "{}",
            last_message()
        );
        // Three control steps in one communication step, then the clock reads the host's 0.15 s.
        assert_eq!(fmi2DoStep(c, 0.0, 0.15, 1), Fmi2Status::Ok);
        assert_eq!(time(c), 0.0 + 0.15);
        fmi2FreeInstance(c);
    }
}

/// The time the instance has reached (fmi2LastSuccessfulTime).
fn time(c: Fmi2Component) -> f64 {
    let mut t = f64::NAN;
    assert_eq!(unsafe { fmi2GetRealStatus(c, 2, &mut t) }, Fmi2Status::Ok);
    t
}

#[test]
fn off_grid_steps_take_the_control_steps_whose_instants_they_reach() {
    let (a, b) = (ready(5), ready(5));
    let bits = |c| observation(c).map(f64::to_bits);
    unsafe {
        let torque = -1.25;
        fmi2SetReal(a, &vr::TORQUE, 1, &torque);
        fmi2SetReal(b, &vr::TORQUE, 1, &torque);
        let start = bits(a);
        // 0.01 s steps: the first four reach no control instant (outputs held), the fifth
        // reaches t = 0.05 and takes the one control step.
        for k in 0..4 {
            assert_eq!(fmi2DoStep(a, k as f64 * 0.01, 0.01, 1), Fmi2Status::Ok);
            assert_eq!(bits(a), start);
        }
        assert!((time(a) - 0.04).abs() < 1e-15, "{}", time(a));
        // Then 0.07 s reaches 0.10 only (one step), 0.08 more reaches 0.15 and 0.20: each time
        // the same bits as b, stepped in whole control steps to the same instant.
        for (off_grid, whole) in [
            (0.01, (0.0, 0.05)),
            (0.07, (0.05, 0.05)),
            (0.08, (0.1, 0.1)),
        ] {
            assert_eq!(fmi2DoStep(a, time(a), off_grid, 1), Fmi2Status::Ok);
            assert_eq!(fmi2DoStep(b, whole.0, whole.1, 1), Fmi2Status::Ok);
            assert_eq!(bits(a), bits(b));
        }
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

#[test]
fn a_communication_step_of_k_control_steps_equals_k_single_steps() {
    let (a, b) = (ready(3), ready(3));
    unsafe {
        let torque = 1.5;
        fmi2SetReal(a, &vr::TORQUE, 1, &torque);
        fmi2SetReal(b, &vr::TORQUE, 1, &torque);
        assert_eq!(fmi2DoStep(a, 0.0, 0.2, 1), Fmi2Status::Ok);
        for k in 0..4 {
            assert_eq!(fmi2DoStep(b, k as f64 * 0.05, 0.05, 1), Fmi2Status::Ok);
        }
        assert_eq!(
            observation(a).map(f64::to_bits),
            observation(b).map(f64::to_bits)
        );
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

#[test]
fn non_finite_inputs_are_discarded_with_a_message() {
    let c = ready(4);
    unsafe {
        let good = 0.5;
        fmi2SetReal(c, &vr::TORQUE, 1, &good);
        let bad = f64::NAN;
        assert_eq!(fmi2SetReal(c, &vr::TORQUE, 1, &bad), Fmi2Status::Discard);
        assert!(
            last_message().contains("'torque' = NaN is not finite"),
            "{}",
            last_message()
        );
        let inf = f64::INFINITY;
        assert_eq!(fmi2SetReal(c, &vr::TORQUE, 1, &inf), Fmi2Status::Discard);
        let mut x = 0.0;
        fmi2GetReal(c, &vr::TORQUE, 1, &mut x);
        assert_eq!(x, 0.5, "the discarded value must not be taken");
        let big = 7.0;
        assert_eq!(fmi2SetReal(c, &vr::TORQUE, 1, &big), Fmi2Status::Warning);
        assert!(last_message().contains("outside its declared range"));
        assert_eq!(fmi2DoStep(c, 0.0, 0.05, 1), Fmi2Status::Ok);
        fmi2FreeInstance(c);
    }
}

#[test]
fn same_seed_same_bits_other_seed_other_start_and_reset_replays() {
    let (a, b, other) = (ready(7), ready(7), ready(8));
    assert_ne!(observation(a), observation(other));
    let first = rollout(a, 0.0, 200);
    assert_eq!(first, rollout(b, 0.0, 200));
    unsafe {
        // fmi2Reset advances the seed by itself...
        assert_eq!(fmi2Reset(a), Fmi2Status::Ok);
        let mut seed = 0;
        fmi2GetInteger(a, &vr::SEED, 1, &mut seed);
        // (reading needs initialisation mode: check through a fresh initialisation instead)
        fmi2EnterInitializationMode(a);
        fmi2GetInteger(a, &vr::SEED, 1, &mut seed);
        assert_eq!(seed, 8);
        fmi2ExitInitializationMode(a);
        assert_eq!(observation(a), observation(other));
        // ... and an explicit seed replays the first episode bit for bit.
        assert_eq!(fmi2Reset(a), Fmi2Status::Ok);
        let seven = 7;
        fmi2SetInteger(a, &vr::SEED, 1, &seven);
        fmi2EnterInitializationMode(a);
        fmi2ExitInitializationMode(a);
        assert_eq!(rollout(a, 0.0, 200), first);
        for c in [a, b, other] {
            fmi2FreeInstance(c);
        }
    }
}

#[test]
fn fmu_state_snapshots_restore_exactly() {
    let c = ready(9);
    rollout(c, 0.0, 10);
    unsafe {
        let mut state: Fmi2FmuState = null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut state), Fmi2Status::Ok);
        let after = rollout(c, 0.5, 20);
        assert_eq!(fmi2SetFMUstate(c, state), Fmi2Status::Ok);
        assert_eq!(rollout(c, 0.5, 20), after);
        assert_eq!(fmi2FreeFMUstate(c, &mut state), Fmi2Status::Ok);
        assert!(state.is_null());
        assert_eq!(fmi2SetFMUstate(c, null_mut()), Fmi2Status::Error);
        let mut size = 0usize;
        assert_eq!(
            fmi2SerializedFMUstateSize(c, null_mut(), &mut size),
            Fmi2Status::Error
        );
        assert!(last_message().contains("canSerializeFMUstate is false"));
        fmi2FreeInstance(c);
    }
}

#[test]
fn initial_state_is_within_pendulum_v1_bounds() {
    for seed in 0..200 {
        let c = ready(seed);
        let [cos, sin, speed] = observation(c);
        assert!((cos * cos + sin * sin - 1.0).abs() < 1e-12);
        assert!((-1.0..1.0).contains(&speed));
        unsafe { fmi2FreeInstance(c) };
    }
}

#[test]
fn unsupported_functions_say_why() {
    let c = ready(10);
    unsafe {
        assert_eq!(
            fmi2GetDirectionalDerivative(c, null(), 0, null(), 0, null(), null_mut()),
            Fmi2Status::Error
        );
        assert!(last_message().contains("providesDirectionalDerivative is false"));
        assert_eq!(fmi2CancelStep(c), Fmi2Status::Error);
        let mut status = Fmi2Status::Ok;
        assert_eq!(fmi2GetStatus(c, 0, &mut status), Fmi2Status::Discard);
        let mut terminated = 1;
        assert_eq!(fmi2GetBooleanStatus(c, 3, &mut terminated), Fmi2Status::Ok);
        assert_eq!(terminated, 0);
        let unknown = CString::new("logNothing").unwrap();
        let categories = [unknown.as_ptr()];
        assert_eq!(
            fmi2SetDebugLogging(c, 1, 1, categories.as_ptr()),
            Fmi2Status::Error
        );
        assert!(last_message().contains("unknown log category 'logNothing'"));
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(
            CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(),
            "default"
        );
        fmi2FreeInstance(c);
    }
}
