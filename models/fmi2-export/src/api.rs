//! The FMI 2.0 functions, generic over the model; [`crate::export_fmu!`] exports them by name.
//!
//! Every function checks its pointers, checks the state machine, and runs behind a panic
//! boundary, so that no misuse by the host and no bug in a model unwinds into C.

use crate::description::VariableKind;
use crate::instance::{CallResult, Failure, Instance, Logger, Snapshot, Verbosity};
use crate::state::{Call, State};
use crate::types::*;
use crate::Model;
use std::ffi::{c_char, c_int, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// Runs `body` on the instance behind `c` after the state check, turning failures into statuses.
///
/// # Safety
/// `c` must be NULL or a component returned by [`instantiate`] for the same `M` and not yet freed.
unsafe fn with_instance<M: Model>(
    c: Fmi2Component,
    function: &str,
    call: Call,
    body: impl FnOnce(&mut Instance<M>) -> CallResult,
) -> Fmi2Status {
    if c.is_null() {
        return Fmi2Status::Error;
    }
    let instance = &mut *(c as *mut Instance<M>);
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        instance.check_state(call, function)?;
        body(instance)
    }));
    let (status, category, message) = match outcome {
        Ok(Ok(status)) => return status,
        Ok(Err(Failure::Refused(m))) => (Fmi2Status::Error, "logStatusError", m),
        Ok(Err(Failure::Discarded(m))) => (Fmi2Status::Discard, "logStatusDiscard", m),
        Ok(Err(Failure::Failed(m))) => {
            instance.state = State::Error;
            (Fmi2Status::Error, "logStatusError", m)
        }
        Err(_) => {
            instance.state = State::Error;
            (
                Fmi2Status::Error,
                "logStatusError",
                "internal error (panic) in the model".to_string(),
            )
        }
    };
    instance
        .logger
        .log(status, category, &format!("{function}: {message}"));
    status
}

/// Reads a C string argument, refusing NULL and invalid UTF-8.
unsafe fn c_str<'a>(s: *const c_char, what: &str) -> Result<&'a str, String> {
    if s.is_null() {
        return Err(format!("{what} is NULL"));
    }
    CStr::from_ptr(s)
        .to_str()
        .map_err(|_| format!("{what} is not valid UTF-8"))
}

/// Borrows the two arrays of a get/set call, refusing NULL when `n > 0`.
unsafe fn arrays<'a, T>(
    vr: *const Fmi2ValueReference,
    n: usize,
    values: *const T,
) -> Result<(&'a [u32], *const T), Failure> {
    if n == 0 {
        return Ok((&[], values));
    }
    if vr.is_null() || values.is_null() {
        return Err(Failure::Refused(
            "the value reference or value array is NULL".into(),
        ));
    }
    Ok((std::slice::from_raw_parts(vr, n), values))
}

/// fmi2GetTypesPlatform.
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// fmi2GetVersion.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// fmi2Instantiate: NULL (with a logged reason) on a wrong type, a wrong GUID or a model failure.
///
/// # Safety
/// Pointer arguments must be NULL or valid per the FMI 2.0 standard.
pub unsafe fn instantiate<M: Model>(
    instance_name: Fmi2String,
    fmu_type: c_int,
    guid: Fmi2String,
    resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    verbosity: Verbosity,
) -> Fmi2Component {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let (callback, environment) = match functions.as_ref() {
            Some(f) => (f.logger, f.component_environment),
            None => (None, std::ptr::null_mut()),
        };
        let name = c_str(instance_name, "instanceName").unwrap_or("?");
        let logger = Logger::new(callback, environment, name, verbosity);
        match create::<M>(name, fmu_type, guid, resource_location) {
            Ok(model) => {
                let instance = Box::new(Instance::new(model, logger));
                instance
                    .logger
                    .log(Fmi2Status::Ok, "logEvents", "instantiated");
                Box::into_raw(instance) as Fmi2Component
            }
            Err(message) => {
                let message = format!("fmi2Instantiate: {message}");
                logger.log(Fmi2Status::Error, "logStatusError", &message);
                std::ptr::null_mut()
            }
        }
    }));
    outcome.unwrap_or(std::ptr::null_mut())
}

/// fmi2Instantiate's checks in order (name, resources, the model's preparation, type, GUID),
/// then the model; `Err` is the reason to log.
///
/// # Safety
/// As [`instantiate`].
unsafe fn create<M: Model>(
    name: &str,
    fmu_type: c_int,
    guid: Fmi2String,
    resource_location: Fmi2String,
) -> Result<M, String> {
    if name == "?" || name.is_empty() {
        return Err("instanceName must be a non-empty string".into());
    }
    let resources = match resource_location.is_null() {
        true => None,
        false => match c_str(resource_location, "fmuResourceLocation").map(resource_path) {
            Ok(Some(path)) => Some(path),
            Ok(None) | Err(_) => return Err("fmuResourceLocation is not a file: URI".into()),
        },
    };
    M::prepare(resources.as_deref())?;
    let description = M::description();
    if fmu_type != FMI2_CO_SIMULATION {
        return Err(format!(
            "{} supports co-simulation only (fmuType {fmu_type} asked)",
            description.model_identifier
        ));
    }
    let expected = description.guid();
    let given = c_str(guid, "fmuGUID")?;
    if given != expected {
        return Err(format!(
            "GUID mismatch: modelDescription.xml says {given}, this binary is {expected}"
        ));
    }
    M::instantiate(resources.as_deref())
}

/// The folder a `file:` resource URI names (tools write `file:///p`, `file:/p` or a bare path).
fn resource_path(uri: &str) -> Option<PathBuf> {
    match url::Url::parse(uri) {
        Ok(url) if url.scheme() == "file" => url.to_file_path().ok(),
        Ok(_) => None,
        Err(_) if uri.starts_with('/') => Some(PathBuf::from(uri)),
        Err(_) => None,
    }
}

/// fmi2FreeInstance.
///
/// # Safety
/// `c` must be NULL or a live component of model `M`; it is invalid afterwards.
pub unsafe fn free_instance<M: Model>(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(|| drop(Box::from_raw(c as *mut Instance<M>)));
}

/// fmi2SetDebugLogging.
///
/// # Safety
/// As [`with_instance`]; `categories` holds `n` C strings when `n > 0`.
pub unsafe fn set_debug_logging<M: Model>(
    c: Fmi2Component,
    verbosity: Verbosity,
    n: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    with_instance::<M>(c, "fmi2SetDebugLogging", Call::Manage, |instance| {
        if n > 0 && categories.is_null() {
            return Err(Failure::Refused("categories is NULL".into()));
        }
        for i in 0..n {
            let name = c_str(*categories.add(i), "category").map_err(Failure::Refused)?;
            if !LOG_CATEGORIES.iter().any(|(known, _)| *known == name) {
                return Err(Failure::Refused(format!("unknown log category '{name}'")));
            }
        }
        instance.logger.verbosity = verbosity;
        Ok(Fmi2Status::Ok)
    })
}

/// fmi2SetupExperiment.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn setup_experiment<M: Model>(c: Fmi2Component, start_time: f64) -> Fmi2Status {
    with_instance::<M>(c, "fmi2SetupExperiment", Call::Setup, |instance| {
        if !start_time.is_finite() {
            return Err(Failure::Refused(format!(
                "startTime {start_time} is not finite"
            )));
        }
        instance.start_at(start_time);
        Ok(Fmi2Status::Ok)
    })
}

/// fmi2EnterInitializationMode.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn enter_initialization_mode<M: Model>(c: Fmi2Component) -> Fmi2Status {
    with_instance::<M>(c, "fmi2EnterInitializationMode", Call::Setup, |instance| {
        instance.state = State::InitializationMode;
        Ok(Fmi2Status::Ok)
    })
}

/// fmi2ExitInitializationMode: the model starts its episode from the parameters set.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn exit_initialization_mode<M: Model>(c: Fmi2Component) -> Fmi2Status {
    with_instance::<M>(
        c,
        "fmi2ExitInitializationMode",
        Call::ExitInitialization,
        |instance| {
            instance.ensure_initialized()?;
            instance.state = State::StepComplete;
            instance
                .logger
                .log(Fmi2Status::Ok, "logEvents", "initialised");
            Ok(Fmi2Status::Ok)
        },
    )
}

/// fmi2Terminate.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn terminate<M: Model>(c: Fmi2Component) -> Fmi2Status {
    with_instance::<M>(c, "fmi2Terminate", Call::Terminate, |instance| {
        instance.state = State::Terminated;
        Ok(Fmi2Status::Ok)
    })
}

/// fmi2Reset.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn reset<M: Model>(c: Fmi2Component) -> Fmi2Status {
    with_instance::<M>(c, "fmi2Reset", Call::Manage, |instance| {
        instance.reset();
        instance.logger.log(Fmi2Status::Ok, "logEvents", "reset");
        Ok(Fmi2Status::Ok)
    })
}

/// The kinds of scalar the get/set functions move, with their C representation.
pub trait Scalar: Copy {
    /// The FMI type name, for messages.
    const NAME: &'static str;
    /// Whether a variable of `kind` has this type.
    fn matches(kind: &VariableKind) -> bool;
    /// Reads the value from the instance's values.
    fn get(values: &crate::Values, vr: u32) -> Self;
    /// Checks a value the host wants to write; `Err` names the problem.
    fn check(self, var: &crate::Variable) -> Result<Option<String>, Failure>;
    /// Writes the value.
    fn set(self, values: &mut crate::Values, vr: u32);
}

impl Scalar for Fmi2Real {
    const NAME: &'static str = "Real";
    fn matches(kind: &VariableKind) -> bool {
        matches!(kind, VariableKind::Real { .. })
    }
    fn get(values: &crate::Values, vr: u32) -> Self {
        values.real(vr)
    }
    fn check(self, var: &crate::Variable) -> Result<Option<String>, Failure> {
        if !self.is_finite() {
            return Err(Failure::Discarded(format!(
                "'{}' = {self} is not finite; value not taken",
                var.name
            )));
        }
        let VariableKind::Real { min, max, .. } = var.kind else {
            return Ok(None);
        };
        let outside = min.is_some_and(|m| self < m) || max.is_some_and(|m| self > m);
        Ok(outside.then(|| {
            format!(
                "'{}' = {self} is outside its declared range [{min:?}, {max:?}]",
                var.name
            )
        }))
    }
    fn set(self, values: &mut crate::Values, vr: u32) {
        values.set_real(vr, self)
    }
}

impl Scalar for Fmi2Integer {
    const NAME: &'static str = "Integer";
    fn matches(kind: &VariableKind) -> bool {
        matches!(kind, VariableKind::Integer { .. })
    }
    fn get(values: &crate::Values, vr: u32) -> Self {
        values.integer(vr)
    }
    fn check(self, _var: &crate::Variable) -> Result<Option<String>, Failure> {
        Ok(None)
    }
    fn set(self, values: &mut crate::Values, vr: u32) {
        values.set_integer(vr, self)
    }
}

/// fmi2Boolean shares its C type with fmi2Integer, so booleans travel in this wrapper.
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct Boolean(pub Fmi2Boolean);

impl Scalar for Boolean {
    const NAME: &'static str = "Boolean";
    fn matches(kind: &VariableKind) -> bool {
        matches!(kind, VariableKind::Boolean { .. })
    }
    fn get(values: &crate::Values, vr: u32) -> Self {
        Boolean(values.boolean(vr) as Fmi2Boolean)
    }
    fn check(self, _var: &crate::Variable) -> Result<Option<String>, Failure> {
        Ok(None)
    }
    fn set(self, values: &mut crate::Values, vr: u32) {
        values.set_boolean(vr, self.0 != 0)
    }
}

/// fmi2GetReal / fmi2GetInteger / fmi2GetBoolean.
///
/// # Safety
/// As [`with_instance`]; `vr` and `out` hold `n` elements when `n > 0`.
pub unsafe fn get<M: Model, T: Scalar>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    out: *mut T,
) -> Fmi2Status {
    let function = format!("fmi2Get{}", T::NAME);
    with_instance::<M>(c, &function, Call::Get, |instance| {
        let (vrs, out) = arrays(vr, n, out as *const T)?;
        if instance.state == State::InitializationMode {
            instance.ensure_initialized()?;
        }
        let description = M::description();
        for (i, &r) in vrs.iter().enumerate() {
            match description.variable(r) {
                Some(var) if T::matches(&var.kind) => {
                    *(out as *mut T).add(i) = T::get(&instance.values, r)
                }
                Some(var) => {
                    return Err(Failure::Refused(format!(
                        "'{}' (value reference {r}) is not a {}",
                        var.name,
                        T::NAME
                    )))
                }
                None => {
                    return Err(Failure::Refused(format!(
                        "no variable has value reference {r}"
                    )))
                }
            }
        }
        Ok(Fmi2Status::Ok)
    })
}

/// fmi2SetReal / fmi2SetInteger / fmi2SetBoolean: all values are checked before any is written.
///
/// # Safety
/// As [`with_instance`]; `vr` and `values` hold `n` elements when `n > 0`.
pub unsafe fn set<M: Model, T: Scalar>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    values: *const T,
) -> Fmi2Status {
    let function = format!("fmi2Set{}", T::NAME);
    with_instance::<M>(c, &function, Call::Set, |instance| {
        let (vrs, values) = arrays(vr, n, values)?;
        let values = if n == 0 {
            &[][..]
        } else {
            std::slice::from_raw_parts(values, n)
        };
        let mut warnings = Vec::new();
        for (&r, &x) in vrs.iter().zip(values) {
            let var = instance.check_settable(r)?;
            if !T::matches(&var.kind) {
                return Err(Failure::Refused(format!(
                    "'{}' (value reference {r}) is not a {}",
                    var.name,
                    T::NAME
                )));
            }
            warnings.extend(x.check(var)?);
        }
        for (&r, &x) in vrs.iter().zip(values) {
            x.set(&mut instance.values, r);
            if M::description().variables[r as usize].causality == crate::Causality::Parameter {
                instance.needs_initialize = true;
            }
        }
        if warnings.is_empty() {
            return Ok(Fmi2Status::Ok);
        }
        instance.logger.log(
            Fmi2Status::Warning,
            "logStatusWarning",
            &format!("{function}: {}", warnings.join("; ")),
        );
        Ok(Fmi2Status::Warning)
    })
}

/// fmi2GetString / fmi2SetString: these FMUs have no String variables.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn string_access<M: Model>(
    c: Fmi2Component,
    function: &str,
    call: Call,
    n: usize,
) -> Fmi2Status {
    with_instance::<M>(c, function, call, |_| match n {
        0 => Ok(Fmi2Status::Ok),
        _ => Err(Failure::Refused("this FMU has no String variables".into())),
    })
}

/// fmi2GetFMUstate: a snapshot that fmi2SetFMUstate restores (overwrites `*state` if non-NULL).
///
/// # Safety
/// As [`with_instance`]; `state` points to NULL or to a snapshot of this model.
pub unsafe fn get_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    with_instance::<M>(c, "fmi2GetFMUstate", Call::Manage, |instance| {
        if state.is_null() {
            return Err(Failure::Refused("FMUstate pointer is NULL".into()));
        }
        let snapshot = instance.save()?;
        match (*state as *mut Snapshot<M>).as_mut() {
            Some(existing) => *existing = snapshot,
            None => *state = Box::into_raw(Box::new(snapshot)) as Fmi2FmuState,
        }
        Ok(Fmi2Status::Ok)
    })
}

/// fmi2SetFMUstate.
///
/// # Safety
/// As [`with_instance`]; `state` is a snapshot from [`get_fmu_state`] of this model.
pub unsafe fn set_fmu_state<M: Model>(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    with_instance::<M>(c, "fmi2SetFMUstate", Call::Manage, |instance| match (state
        as *const Snapshot<M>)
        .as_ref()
    {
        Some(snapshot) => instance.restore(snapshot),
        None => Err(Failure::Refused("FMUstate is NULL".into())),
    })
}

/// fmi2FreeFMUstate: frees `*state` and sets it to NULL.
///
/// # Safety
/// As [`with_instance`]; `state` is NULL or points to NULL or to a snapshot of this model.
pub unsafe fn free_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    with_instance::<M>(c, "fmi2FreeFMUstate", Call::Manage, |_| {
        if let Some(slot) = state.as_mut() {
            if !slot.is_null() {
                drop(Box::from_raw(*slot as *mut Snapshot<M>));
                *slot = std::ptr::null_mut();
            }
        }
        Ok(Fmi2Status::Ok)
    })
}

/// The functions these FMUs declare as unsupported: fmi2Error with the reason logged.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn unsupported<M: Model>(c: Fmi2Component, function: &str, reason: &str) -> Fmi2Status {
    with_instance::<M>(c, function, Call::Manage, |_| {
        Err(Failure::Refused(reason.to_string()))
    })
}

/// fmi2DoStep.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn do_step<M: Model>(c: Fmi2Component, current: f64, step_size: f64) -> Fmi2Status {
    with_instance::<M>(c, "fmi2DoStep", Call::DoStep, |instance| {
        instance.do_step(current, step_size)
    })
}

/// fmi2CancelStep: steps are synchronous, so there is never one to cancel.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn cancel_step<M: Model>(c: Fmi2Component) -> Fmi2Status {
    with_instance::<M>(c, "fmi2CancelStep", Call::Manage, |_| {
        Err(Failure::Refused(
            "no asynchronous step is in progress (steps are synchronous)".into(),
        ))
    })
}

/// fmi2GetRealStatus: fmi2LastSuccessfulTime is the current time.
///
/// # Safety
/// As [`with_instance`]; `value` points to writable memory.
pub unsafe fn get_real_status<M: Model>(
    c: Fmi2Component,
    kind: c_int,
    value: *mut f64,
) -> Fmi2Status {
    with_instance::<M>(c, "fmi2GetRealStatus", Call::Status, |instance| {
        match (kind, value.as_mut()) {
            (_, None) => Err(Failure::Refused("value is NULL".into())),
            (FMI2_LAST_SUCCESSFUL_TIME, Some(v)) => {
                *v = instance.time;
                Ok(Fmi2Status::Ok)
            }
            _ => Err(Failure::Discarded(format!(
                "status kind {kind} has no Real value"
            ))),
        }
    })
}

/// fmi2GetBooleanStatus: fmi2Terminated is always false (ending an episode is the host's choice).
///
/// # Safety
/// As [`with_instance`]; `value` points to writable memory.
pub unsafe fn get_boolean_status<M: Model>(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    with_instance::<M>(c, "fmi2GetBooleanStatus", Call::Status, |_| {
        match (kind, value.as_mut()) {
            (_, None) => Err(Failure::Refused("value is NULL".into())),
            (FMI2_TERMINATED, Some(v)) => {
                *v = 0;
                Ok(Fmi2Status::Ok)
            }
            _ => Err(Failure::Discarded(format!(
                "status kind {kind} has no Boolean value"
            ))),
        }
    })
}

/// fmi2GetStatus, fmi2GetIntegerStatus, fmi2GetStringStatus: nothing is ever pending.
///
/// # Safety
/// As [`with_instance`].
pub unsafe fn no_status<M: Model>(c: Fmi2Component, function: &str, kind: c_int) -> Fmi2Status {
    with_instance::<M>(c, function, Call::Status, |_| {
        Err(Failure::Discarded(format!(
            "status kind {kind} is not provided: steps are synchronous"
        )))
    })
}
