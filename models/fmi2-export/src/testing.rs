//! An in-process FMI 2.0 host over the layer's generic functions, for tests and benchmarks.
//!
//! It calls the same `api` functions that the exported symbols forward to, and records
//! every message the instance logs.

use crate::api;
use crate::instance::Verbosity;
use crate::types::{
    Fmi2CallbackFunctions, Fmi2Component, Fmi2LoggerFunction, Fmi2Status, FMI2_CO_SIMULATION,
};
use crate::Model;
use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr, CString};
use std::marker::PhantomData;
use std::path::Path;
use std::ptr::null_mut;

thread_local! {
    static MESSAGES: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// Records a message. The layer always logs with the format "%s" and one string argument,
/// so this non-variadic function reads that argument correctly under the x86-64 System V ABI.
extern "C" fn record(
    _env: *mut c_void,
    _name: *const c_char,
    _status: Fmi2Status,
    _category: *const c_char,
    _format: *const c_char,
    message: *const c_char,
) {
    // SAFETY: the layer passes a valid C string.
    let text = unsafe { CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    MESSAGES.with(|m| m.borrow_mut().push(text));
}

/// Callbacks whose logger records into [`last_message`].
pub fn recording_callbacks() -> Fmi2CallbackFunctions {
    Fmi2CallbackFunctions {
        // SAFETY: see `record`; the layer never passes more than one variadic argument.
        logger: Some(unsafe {
            std::mem::transmute::<*const (), Fmi2LoggerFunction>(record as *const ())
        }),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: null_mut(),
    }
}

/// The last message any instance on this thread logged.
pub fn last_message() -> String {
    MESSAGES.with(|m| m.borrow().last().cloned().unwrap_or_default())
}

/// One instance of model `M`, freed on drop.
pub struct TestInstance<M: Model> {
    component: Fmi2Component,
    model: PhantomData<M>,
}

/// `file://` URI of a folder.
fn file_uri(path: &Path) -> String {
    format!("file://{}", path.display())
}

impl<M: Model> TestInstance<M> {
    /// fmi2Instantiate with the model's own GUID; Err carries the logged reason.
    pub fn new(resources: Option<&Path>) -> Result<Self, String> {
        let name = CString::new("test").expect("no NUL");
        let guid = CString::new(M::description().guid()).expect("no NUL");
        let uri = resources.map(|p| CString::new(file_uri(p)).expect("no NUL"));
        let functions = recording_callbacks();
        let uri_ptr = uri.as_ref().map_or(std::ptr::null(), |u| u.as_ptr());
        // SAFETY: every pointer is valid for the call.
        let component = unsafe {
            api::instantiate::<M>(
                name.as_ptr(),
                FMI2_CO_SIMULATION,
                guid.as_ptr(),
                uri_ptr,
                &functions,
                Verbosity::Problems,
            )
        };
        if component.is_null() {
            return Err(last_message());
        }
        Ok(Self {
            component,
            model: PhantomData,
        })
    }

    /// The raw component, for calls this host does not wrap.
    pub fn raw(&self) -> Fmi2Component {
        self.component
    }

    /// Sets integer and real parameters, then runs setup, enter and exit initialisation.
    pub fn initialize(&mut self, integers: &[(u32, i32)], reals: &[(u32, f64)]) -> Fmi2Status {
        for &(vr, x) in integers {
            self.check(self.set_integer(vr, x));
        }
        for &(vr, x) in reals {
            self.check(self.set_real(vr, x));
        }
        // SAFETY: a live component.
        unsafe {
            self.check(api::setup_experiment::<M>(self.component, 0.0));
            self.check(api::enter_initialization_mode::<M>(self.component));
            api::exit_initialization_mode::<M>(self.component)
        }
    }

    fn check(&self, status: Fmi2Status) {
        assert!(
            matches!(status, Fmi2Status::Ok | Fmi2Status::Warning),
            "{status:?}: {}",
            last_message()
        );
    }

    /// fmi2SetReal of one variable.
    pub fn set_real(&self, vr: u32, x: f64) -> Fmi2Status {
        // SAFETY: one reference and one value.
        unsafe { api::set::<M, f64>(self.component, &vr, 1, &x) }
    }

    /// fmi2SetInteger of one variable.
    pub fn set_integer(&self, vr: u32, x: i32) -> Fmi2Status {
        // SAFETY: one reference and one value.
        unsafe { api::set::<M, i32>(self.component, &vr, 1, &x) }
    }

    /// fmi2GetReal of several variables (NaN where the call fails).
    pub fn get_reals(&self, vrs: &[u32]) -> Vec<f64> {
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: arrays of equal length.
        unsafe { api::get::<M, f64>(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        out
    }

    /// fmi2GetBoolean of one variable.
    pub fn get_boolean(&self, vr: u32) -> bool {
        let mut out = api::Boolean(0);
        // SAFETY: one reference and one value.
        unsafe { api::get::<M, api::Boolean>(self.component, &vr, 1, &mut out) };
        out.0 != 0
    }

    /// fmi2DoStep.
    pub fn do_step(&self, time: f64, step: f64) -> Fmi2Status {
        // SAFETY: a live component.
        unsafe { api::do_step::<M>(self.component, time, step) }
    }

    /// fmi2Reset.
    pub fn reset(&self) -> Fmi2Status {
        // SAFETY: a live component.
        unsafe { api::reset::<M>(self.component) }
    }
}

impl<M: Model> Drop for TestInstance<M> {
    fn drop(&mut self) {
        // SAFETY: the component is live and not used again.
        unsafe { api::free_instance::<M>(self.component) };
    }
}
