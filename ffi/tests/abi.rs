//! The C ABI called from Rust: every status has its own value and message, the bits are the
//! runtime's, and a handle is shared by threads.

use std::collections::BTreeSet;
use std::ptr::null_mut;

use policy_ffi::*;
use policy_runtime::{Activation, LayerDef, Policy, PolicyDef};

fn small_def() -> PolicyDef {
    PolicyDef {
        layers: vec![
            LayerDef {
                inputs: 2,
                outputs: 3,
                weights: vec![0.5, -1.0, 0.25, 2.0, -0.75, 1.5],
                bias: vec![0.1, -0.2, 0.3],
                activation: Activation::Relu,
            },
            LayerDef {
                inputs: 3,
                outputs: 1,
                weights: vec![1.0, -0.5, 0.25],
                bias: vec![0.05],
                activation: Activation::Tanh,
            },
        ],
        action_low: vec![-2.0],
        action_high: vec![2.0],
        normalisation: None,
        names: None,
    }
}

fn load(bytes: &[u8]) -> *mut PolicyHandle {
    let mut handle = null_mut();
    assert_eq!(
        unsafe { policy_load_bytes(bytes.as_ptr(), bytes.len(), &mut handle) },
        POLICY_OK
    );
    handle
}

/// What `policy_status_message` says for `status`, without the NUL.
fn message_of(status: policy_status) -> &'static str {
    let message = unsafe { std::ffi::CStr::from_ptr(policy_status_message(status)) };
    message.to_str().unwrap()
}

/// The one table (the runtime's errors and the ABI's own): every status has a value and a name
/// of its own, and `policy_status_message` returns its message; others are "unknown".
#[test]
fn every_status_has_its_own_value_name_and_message() {
    let mut values = BTreeSet::new();
    let mut names = BTreeSet::new();
    for status in STATUSES {
        assert!(
            values.insert(status.code),
            "{} repeats {}",
            status.name,
            status.code
        );
        assert!(names.insert(status.name), "{} is listed twice", status.name);
        assert_eq!(message_of(status.code), status.message, "{}", status.name);
    }
    assert_eq!(message_of(39), "unknown status code");
    assert_eq!(message_of(policy_status::MAX), "unknown status code");
}

#[test]
fn the_versions_are_the_compiled_ones() {
    assert_eq!(policy_abi_version(), POLICY_ABI_VERSION);
    let version = unsafe { std::ffi::CStr::from_ptr(policy_version()) };
    assert_eq!(version.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
}

#[test]
fn a_file_without_names_says_so() {
    let handle = load(&small_def().encode().unwrap());
    let mut len = 0;
    let mut buffer = [0 as std::ffi::c_char; 16];
    let status =
        unsafe { policy_observation_name(handle, 0, buffer.as_mut_ptr(), buffer.len(), &mut len) };
    assert_eq!(status, POLICY_ERR_NO_NAMES);
    assert_eq!(unsafe { policy_free(handle) }, POLICY_OK);
}

#[test]
fn threads_sharing_a_handle_get_the_runtime_bits() {
    let bytes = small_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let handle = load(&bytes) as usize;
    let observations: Vec<[f32; 2]> = (0..200)
        .map(|i| [i as f32 * 0.37 - 30.0, 5.0 - i as f32 * 0.11])
        .collect();
    let expected: Vec<u32> = observations
        .iter()
        .map(|o| {
            let mut a = [0.0f32];
            policy.act(o, &mut a).unwrap();
            a[0].to_bits()
        })
        .collect();
    std::thread::scope(|scope| {
        for _ in 0..4 {
            scope.spawn(|| {
                for (o, bits) in observations.iter().zip(&expected) {
                    let mut a = [0.0f32];
                    let status = unsafe {
                        policy_act(
                            handle as *const PolicyHandle,
                            o.as_ptr(),
                            2,
                            a.as_mut_ptr(),
                            1,
                        )
                    };
                    assert_eq!(status, POLICY_OK);
                    assert_eq!(a[0].to_bits(), *bits);
                }
            });
        }
    });
    assert_eq!(
        unsafe { policy_free(handle as *mut PolicyHandle) },
        POLICY_OK
    );
    assert_eq!(
        unsafe { policy_free(handle as *mut PolicyHandle) },
        POLICY_ERR_INVALID_HANDLE
    );
}
