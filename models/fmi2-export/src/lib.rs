//! FMI 2.0 co-simulation export layer shared by our FMUs.
//!
//! A model declares its variables once ([`variables!`]: the value references and the list of
//! [`ModelDescription::variables`]), implements [`Model`] (initialise, one control step), and
//! [`export_fmu!`] exports all 34 FMI 2.0 functions for it. The layer owns the variable
//! values, the standard's state machine, argument checks, logging and time keeping; the model
//! owns only its physics. The same description renders `modelDescription.xml`
//! ([`xml::render`]) and yields the GUID checked in `fmi2Instantiate`, and the value references
//! the code uses are numbered from the same declaration, so the XML and the code cannot disagree.

pub mod api;
pub mod description;
pub mod instance;
pub mod state;
#[cfg(feature = "testing")]
pub mod testing;
pub mod types;
pub mod xml;

pub use description::{Causality, ModelDescription, Variability, Variable, VariableKind};
pub use instance::Values;

use std::path::Path;

/// A co-simulation model with a fixed control step, driven by the export layer.
pub trait Model: Sized + 'static {
    /// The model's snapshot for fmi2GetFMUstate (use `()` and `save` returning Err if unsupported).
    type Snapshot;

    /// The single description of the model's variables and metadata.
    fn description() -> &'static ModelDescription;

    /// Reads what [`Model::description`] depends on from the FMU's `resources/` folder, before
    /// fmi2Instantiate checks the GUID (default: nothing; a model whose variables come from a
    /// resource file, such as the policy controller, loads it here). `Err` is logged and refuses.
    fn prepare(_resources: Option<&Path>) -> Result<(), String> {
        Ok(())
    }

    /// Creates the model; `resources` is the FMU's extracted `resources/` folder, if the host gave one.
    fn instantiate(resources: Option<&Path>) -> Result<Self, String>;

    /// Starts an episode from the parameter values in `values`, writing the initial outputs.
    fn initialize(&mut self, values: &mut Values) -> Result<(), String>;

    /// Advances one control step with the inputs in `values`, writing the outputs.
    fn step(&mut self, values: &mut Values) -> Result<(), String>;

    /// Adjusts the freshly reset values given the values before fmi2Reset (e.g. advance a seed).
    fn after_reset(_previous: &Values, _fresh: &mut Values) {}

    /// Takes a snapshot of the model's internal state (fmi2GetFMUstate).
    fn save(&self) -> Result<Self::Snapshot, String>;

    /// Restores a snapshot taken by [`Model::save`] (fmi2SetFMUstate).
    fn restore(&mut self, snapshot: &Self::Snapshot) -> Result<(), String>;
}

/// Exports the 25 common and 9 co-simulation FMI 2.0 functions for model type `$model`.
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        /// The exported FMI 2.0 functions (plus `fmi2exportModelDescription`, the XML this binary implements).
        pub mod fmi2_exports {
            // The FMI 2.0 standard documents these functions, their names and their safety rules.
            #![allow(clippy::missing_safety_doc, missing_docs, non_snake_case)]
            use super::*;
            use std::ffi::{c_char, c_int};
            use $crate::api;
            use $crate::instance::Verbosity;
            use $crate::state::Call;
            use $crate::types::*;
            type M = $model;

            /// Not part of FMI: the modelDescription.xml this binary implements, for the packager.
            #[no_mangle]
            pub extern "C" fn fmi2exportModelDescription() -> *const c_char {
                static XML: std::sync::OnceLock<std::ffi::CString> = std::sync::OnceLock::new();
                XML.get_or_init(|| {
                    std::ffi::CString::new($crate::xml::render(<M as $crate::Model>::description()))
                        .unwrap_or_default()
                })
                .as_ptr()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                api::get_types_platform()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                api::get_version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: Fmi2Component,
                on: Fmi2Boolean,
                n: usize,
                categories: *const Fmi2String,
            ) -> Fmi2Status {
                api::set_debug_logging::<M>(c, Verbosity::from_logging_on(on), n, categories)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: Fmi2String,
                fmu_type: c_int,
                guid: Fmi2String,
                resources: Fmi2String,
                functions: *const Fmi2CallbackFunctions,
                _visible: Fmi2Boolean,
                logging_on: Fmi2Boolean,
            ) -> Fmi2Component {
                let verbosity = Verbosity::from_logging_on(logging_on);
                api::instantiate::<M>(name, fmu_type, guid, resources, functions, verbosity)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
                api::free_instance::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Fmi2Component,
                _tol_defined: Fmi2Boolean,
                _tol: f64,
                start: f64,
                _stop_defined: Fmi2Boolean,
                _stop: f64,
            ) -> Fmi2Status {
                api::setup_experiment::<M>(c, start)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
                api::enter_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
                api::exit_initialization_mode::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
                api::terminate::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
                api::reset::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut Fmi2Real,
            ) -> Fmi2Status {
                api::get::<M, Fmi2Real>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut Fmi2Integer,
            ) -> Fmi2Status {
                api::get::<M, Fmi2Integer>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut Fmi2Boolean,
            ) -> Fmi2Status {
                api::get::<M, api::Boolean>(c, vr, n, v as *mut api::Boolean)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: Fmi2Component,
                _vr: *const Fmi2ValueReference,
                n: usize,
                _v: *mut Fmi2String,
            ) -> Fmi2Status {
                api::string_access::<M>(c, "fmi2GetString", Call::Get, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const Fmi2Real,
            ) -> Fmi2Status {
                api::set::<M, Fmi2Real>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const Fmi2Integer,
            ) -> Fmi2Status {
                api::set::<M, Fmi2Integer>(c, vr, n, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const Fmi2Boolean,
            ) -> Fmi2Status {
                api::set::<M, api::Boolean>(c, vr, n, v as *const api::Boolean)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: Fmi2Component,
                _vr: *const Fmi2ValueReference,
                n: usize,
                _v: *const Fmi2String,
            ) -> Fmi2Status {
                api::string_access::<M>(c, "fmi2SetString", Call::Set, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: Fmi2Component,
                s: *mut Fmi2FmuState,
            ) -> Fmi2Status {
                api::get_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: Fmi2Component,
                s: Fmi2FmuState,
            ) -> Fmi2Status {
                api::set_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: Fmi2Component,
                s: *mut Fmi2FmuState,
            ) -> Fmi2Status {
                api::free_fmu_state::<M>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: Fmi2Component,
                _s: Fmi2FmuState,
                _size: *mut usize,
            ) -> Fmi2Status {
                api::unsupported::<M>(
                    c,
                    "fmi2SerializedFMUstateSize",
                    "canSerializeFMUstate is false",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: Fmi2Component,
                _s: Fmi2FmuState,
                _b: *mut Fmi2Byte,
                _n: usize,
            ) -> Fmi2Status {
                api::unsupported::<M>(c, "fmi2SerializeFMUstate", "canSerializeFMUstate is false")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: Fmi2Component,
                _b: *const Fmi2Byte,
                _n: usize,
                _s: *mut Fmi2FmuState,
            ) -> Fmi2Status {
                api::unsupported::<M>(
                    c,
                    "fmi2DeSerializeFMUstate",
                    "canSerializeFMUstate is false",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Fmi2Component,
                _unknown: *const Fmi2ValueReference,
                _n_unknown: usize,
                _known: *const Fmi2ValueReference,
                _n_known: usize,
                _dv_known: *const Fmi2Real,
                _dv_unknown: *mut Fmi2Real,
            ) -> Fmi2Status {
                api::unsupported::<M>(
                    c,
                    "fmi2GetDirectionalDerivative",
                    "providesDirectionalDerivative is false",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Fmi2Component,
                _vr: *const Fmi2ValueReference,
                _n: usize,
                _order: *const Fmi2Integer,
                _v: *const Fmi2Real,
            ) -> Fmi2Status {
                api::unsupported::<M>(
                    c,
                    "fmi2SetRealInputDerivatives",
                    "canInterpolateInputs is false",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Fmi2Component,
                _vr: *const Fmi2ValueReference,
                _n: usize,
                _order: *const Fmi2Integer,
                _v: *mut Fmi2Real,
            ) -> Fmi2Status {
                api::unsupported::<M>(
                    c,
                    "fmi2GetRealOutputDerivatives",
                    "maxOutputDerivativeOrder is 0",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: Fmi2Component,
                current: Fmi2Real,
                step: Fmi2Real,
                _no_set_prior: Fmi2Boolean,
            ) -> Fmi2Status {
                api::do_step::<M>(c, current, step)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
                api::cancel_step::<M>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: Fmi2Component,
                kind: c_int,
                _v: *mut Fmi2Status,
            ) -> Fmi2Status {
                api::no_status::<M>(c, "fmi2GetStatus", kind)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: Fmi2Component,
                kind: c_int,
                v: *mut Fmi2Real,
            ) -> Fmi2Status {
                api::get_real_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: Fmi2Component,
                kind: c_int,
                _v: *mut Fmi2Integer,
            ) -> Fmi2Status {
                api::no_status::<M>(c, "fmi2GetIntegerStatus", kind)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: Fmi2Component,
                kind: c_int,
                v: *mut Fmi2Boolean,
            ) -> Fmi2Status {
                api::get_boolean_status::<M>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: Fmi2Component,
                kind: c_int,
                _v: *mut Fmi2String,
            ) -> Fmi2Status {
                api::no_status::<M>(c, "fmi2GetStringStatus", kind)
            }
        }
    };
}
