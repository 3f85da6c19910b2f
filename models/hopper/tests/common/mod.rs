//! What the Hopper's integration tests share.

use fmi2_export::testing::{last_message, TestInstance};
use fmi2_export::types::Fmi2Status;
use hopper::{vr, Hopper};
use std::path::{Path, PathBuf};

/// The control step [s].
pub const DT: f64 = 0.0165;

/// The crate's resources folder (what the FMU carries in `resources/`).
pub fn resources() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("resources")
}

/// An instance initialised with `seed`, ready to step.
pub fn started(seed: i32) -> TestInstance<Hopper> {
    let mut h = TestInstance::<Hopper>::new(Some(&resources())).expect("instantiates");
    assert_eq!(
        h.initialize(&[(vr::SEED, seed)], &[]),
        Fmi2Status::Ok,
        "{}",
        last_message()
    );
    h
}
