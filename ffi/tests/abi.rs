//! The C ABI called from Rust: status codes are the runtime's, the bits are the runtime's, and a
//! handle is shared by threads.

use std::ptr::null_mut;

use policy_ffi::*;
use policy_runtime::{ActError, Activation, LayerDef, LoadError, Policy, PolicyDef};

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

#[test]
fn status_codes_are_the_runtime_error_codes() {
    let pairs = [
        (
            LoadError::Truncated {
                needed: 0,
                available: 0,
            }
            .code(),
            POLICY_ERR_TRUNCATED,
        ),
        (
            LoadError::BadMagic { found: [0; 4] }.code(),
            POLICY_ERR_BAD_MAGIC,
        ),
        (
            LoadError::UnsupportedVersion {
                found: 0,
                supported: 1,
            }
            .code(),
            POLICY_ERR_UNSUPPORTED_VERSION,
        ),
        (
            LoadError::ChecksumMismatch {
                stored: 0,
                computed: 0,
            }
            .code(),
            POLICY_ERR_CHECKSUM_MISMATCH,
        ),
        (
            LoadError::UnknownFlags { flags: 0 }.code(),
            POLICY_ERR_UNKNOWN_FLAGS,
        ),
        (
            LoadError::BadLayerCount { count: 0, max: 0 }.code(),
            POLICY_ERR_BAD_LAYER_COUNT,
        ),
        (
            LoadError::BadLayerWidth {
                index: 0,
                width: 0,
                max: 0,
            }
            .code(),
            POLICY_ERR_BAD_LAYER_WIDTH,
        ),
        (
            LoadError::UnknownActivation { layer: 0, code: 0 }.code(),
            POLICY_ERR_UNKNOWN_ACTIVATION,
        ),
        (
            LoadError::NonFiniteParameter { layer: 0, index: 0 }.code(),
            POLICY_ERR_NON_FINITE_PARAMETER,
        ),
        (
            LoadError::BadNormalisation { index: 0 }.code(),
            POLICY_ERR_BAD_NORMALISATION,
        ),
        (
            LoadError::BadActionRange { index: 0 }.code(),
            POLICY_ERR_BAD_ACTION_RANGE,
        ),
        (LoadError::BadName { index: 0 }.code(), POLICY_ERR_BAD_NAME),
        (
            LoadError::TrailingBytes { extra: 0 }.code(),
            POLICY_ERR_TRAILING_BYTES,
        ),
        (
            ActError::ObservationLength {
                expected: 0,
                found: 0,
            }
            .code(),
            POLICY_ERR_OBSERVATION_LENGTH,
        ),
        (
            ActError::ActionLength {
                expected: 0,
                found: 0,
            }
            .code(),
            POLICY_ERR_ACTION_LENGTH,
        ),
        (
            ActError::NonFiniteObservation { index: 0 }.code(),
            POLICY_ERR_NON_FINITE_OBSERVATION,
        ),
        (
            ActError::NonFiniteAction { index: 0 }.code(),
            POLICY_ERR_NON_FINITE_ACTION,
        ),
        (
            ActError::Overflow { stage: 0, index: 0 }.code(),
            POLICY_ERR_OVERFLOW,
        ),
    ];
    for (runtime, abi) in pairs {
        assert_eq!(runtime, abi);
        let message = unsafe { std::ffi::CStr::from_ptr(policy_status_message(abi)) };
        assert_ne!(message.to_str().unwrap(), "unknown status code");
    }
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
