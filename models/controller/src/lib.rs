//! A trained policy as an FMI 2.0 co-simulation FMU (`trainer export-fmu`).
//!
//! One library serves every policy: `fmi2Instantiate` reads `resources/policy.fpol` (the
//! policy-runtime file, CRC-checked by [`Policy::parse`]) and `resources/sample_period.txt`,
//! builds the model description from them and only then checks the GUID, so an
//! archive whose XML was generated for another policy is refused with the reason logged.
//!
//! Semantics: inputs are the observations, outputs the actions (`a = act(o)`, exactly
//! `policy_act`'s bits: the inputs are rounded to f32 as `trainer eval` rounds the plant's
//! outputs). The controller is sampled every `sample_period` seconds: an `fmi2DoStep` that
//! reaches a sample instant computes the actions from the inputs held at the start of the step;
//! between instants the outputs hold. `fmi2ExitInitializationMode` computes the first actions
//! from the inputs set during initialisation.
//!
//! A library copy (one loaded file) serves one policy: a second instance from other resources
//! with a different policy is refused by name. Hosts extract each FMU into its own folder, so
//! two controller FMUs in one process are two copies.

mod description;
mod loaded;
mod resources;

pub use description::MODEL_IDENTIFIER;
pub use resources::{parse_sample_period, Resources, POLICY_FILE, SAMPLE_PERIOD_FILE};

use fmi2_export::{Model, ModelDescription, Values};
use policy_runtime::Policy;
use std::ffi::{c_char, CStr, CString};
use std::path::Path;
use std::sync::Mutex;

/// Before any policy is loaded: a description with no variables (its GUID matches no archive).
static UNLOADED: ModelDescription = ModelDescription {
    model_name: "policy controller",
    model_identifier: MODEL_IDENTIFIER,
    description: "no policy loaded: fmi2Instantiate reads it from resources/",
    version: env!("CARGO_PKG_VERSION"),
    control_step: 1.0,
    default_stop_time: 1.0,
    can_get_and_set_state: true,
    variables: Vec::new(),
};

/// One controller instance: the loaded policy and its buffers.
pub struct Controller {
    policy: Policy<'static>,
    observation: Vec<f32>,
    action: Vec<f32>,
}

impl Controller {
    /// `action = act(observation)` from the input values, written to the outputs.
    fn act(&mut self, values: &mut Values) -> Result<(), String> {
        for (vr, o) in (0u32..).zip(self.observation.iter_mut()) {
            *o = values.real(vr) as f32;
        }
        if let Err(e) = self.policy.act(&self.observation, &mut self.action) {
            return Err(match self.observation.iter().position(|o| !o.is_finite()) {
                Some(i) => format!(
                    "input '{}' = {} is outside the f32 range the policy computes in",
                    Self::description().variables[i].name,
                    values.real(i as u32)
                ),
                None => format!("the policy failed: {e}"),
            });
        }
        let first_output = self.observation.len() as u32;
        for (vr, &a) in (first_output..).zip(&self.action) {
            values.set_real(vr, f64::from(a));
        }
        Ok(())
    }
}

impl Model for Controller {
    type Snapshot = ();

    fn description() -> &'static ModelDescription {
        loaded::current().map_or(&UNLOADED, |loaded| &loaded.description)
    }

    fn prepare(resources: Option<&Path>) -> Result<(), String> {
        let dir = resources.ok_or(
            "no fmuResourceLocation was given: the controller reads its policy from the FMU's resources/ folder",
        )?;
        loaded::load(dir).map(|_| ())
    }

    fn instantiate(_resources: Option<&Path>) -> Result<Self, String> {
        let loaded = loaded::current().ok_or("no policy loaded")?;
        let policy = loaded.policy;
        Ok(Controller {
            policy,
            observation: vec![0.0; policy.observation_size()],
            action: vec![0.0; policy.action_size()],
        })
    }

    fn initialize(&mut self, values: &mut Values) -> Result<(), String> {
        self.act(values)
    }

    fn step(&mut self, values: &mut Values) -> Result<(), String> {
        self.act(values)
    }

    fn save(&self) -> Result<Self::Snapshot, String> {
        Ok(())
    }

    fn restore(&mut self, _snapshot: &Self::Snapshot) -> Result<(), String> {
        Ok(())
    }
}

fmi2_export::export_fmu!(Controller);

/// The reason of the last failed `policy_controller_model_description` call.
static REASON: Mutex<Option<CString>> = Mutex::new(None);

/// Frees the stored reason (when the library is unloaded).
fn clear_reason() {
    REASON.lock().unwrap_or_else(|e| e.into_inner()).take();
}

/// Not part of FMI: the modelDescription.xml for the controller FMU whose `resources/` folder is
/// `resources_dir` (a path, not a URI), so that `trainer export-fmu` packages the XML of the very
/// library it ships. On success returns NULL and sets `*xml`; on failure returns the reason.
/// Both strings stay valid while the library is loaded (the reason until the next call).
///
/// # Safety
/// `resources_dir` is NULL or a C string; `xml` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn policy_controller_model_description(
    resources_dir: *const c_char,
    xml: *mut *const c_char,
) -> *const c_char {
    let outcome = std::panic::catch_unwind(|| {
        if resources_dir.is_null() || xml.is_null() {
            return Err("resources_dir and xml must not be NULL".to_string());
        }
        let dir = CStr::from_ptr(resources_dir)
            .to_str()
            .map_err(|_| "resources_dir is not UTF-8".to_string())?;
        *xml = loaded::load(Path::new(dir))?.xml.as_ptr();
        Ok(())
    });
    let reason = match outcome {
        Ok(Ok(())) => return std::ptr::null(),
        Ok(Err(reason)) => reason,
        Err(_) => "internal error (panic) while describing the controller".to_string(),
    };
    let mut slot = REASON.lock().unwrap_or_else(|e| e.into_inner());
    let stored = slot.insert(CString::new(reason.replace('\0', "")).unwrap_or_default());
    stored.as_ptr()
}
