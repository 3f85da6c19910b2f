//! The C types of the FMI 2.0 standard (fmi2TypesPlatform.h, fmi2FunctionTypes.h).

use std::ffi::{c_char, c_int, c_uint, c_void};

/// fmi2Component: the opaque instance pointer handed to the host.
pub type Fmi2Component = *mut c_void;
/// fmi2ComponentEnvironment: the host's pointer passed back to its callbacks.
pub type Fmi2ComponentEnvironment = *mut c_void;
/// fmi2FMUstate: an opaque snapshot pointer.
pub type Fmi2FmuState = *mut c_void;
/// fmi2ValueReference.
pub type Fmi2ValueReference = c_uint;
/// fmi2Real.
pub type Fmi2Real = f64;
/// fmi2Integer.
pub type Fmi2Integer = c_int;
/// fmi2Boolean (0 is false, anything else true).
pub type Fmi2Boolean = c_int;
/// fmi2String.
pub type Fmi2String = *const c_char;
/// fmi2Byte.
pub type Fmi2Byte = c_char;

/// fmi2Status.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fmi2Status {
    /// All well.
    Ok = 0,
    /// Things are not quite right, but the computation can continue.
    Warning = 1,
    /// The call was refused; the instance is still usable.
    Discard = 2,
    /// The call failed; the instance must be reset or freed.
    Error = 3,
    /// The instance is unusable.
    Fatal = 4,
    /// An asynchronous step is pending (never used here).
    Pending = 5,
}

/// fmi2Type: what the host asks to instantiate.
pub const FMI2_MODEL_EXCHANGE: c_int = 0;
/// fmi2Type value for co-simulation.
pub const FMI2_CO_SIMULATION: c_int = 1;

/// fmi2StatusKind values.
pub const FMI2_DO_STEP_STATUS: c_int = 0;
/// fmi2StatusKind: fmi2PendingStatus.
pub const FMI2_PENDING_STATUS: c_int = 1;
/// fmi2StatusKind: fmi2LastSuccessfulTime.
pub const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
/// fmi2StatusKind: fmi2Terminated.
pub const FMI2_TERMINATED: c_int = 3;

/// The logger function: variadic, printf-style.
pub type Fmi2LoggerFunction = unsafe extern "C" fn(
    Fmi2ComponentEnvironment,
    Fmi2String,
    Fmi2Status,
    Fmi2String,
    Fmi2String,
    ...
);

/// fmi2CallbackLogger: the host's logger, or NULL.
pub type Fmi2CallbackLogger = Option<Fmi2LoggerFunction>;

/// fmi2CallbackFunctions as the host hands it to fmi2Instantiate.
#[repr(C)]
pub struct Fmi2CallbackFunctions {
    /// Logger; may be NULL (then messages are dropped).
    pub logger: Fmi2CallbackLogger,
    /// calloc-like allocator (unused: Rust allocates).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// free-like deallocator (unused).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// Asynchronous step callback (unused: steps are synchronous).
    pub step_finished: Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status)>,
    /// The host's environment pointer passed to the logger.
    pub component_environment: Fmi2ComponentEnvironment,
}

/// The log categories the FMUs declare and accept in fmi2SetDebugLogging.
pub const LOG_CATEGORIES: [(&str, &str); 5] = [
    ("logStatusWarning", "Calls that return fmi2Warning"),
    ("logStatusDiscard", "Calls that return fmi2Discard"),
    ("logStatusError", "Calls that return fmi2Error"),
    ("logEvents", "Initialisation, reset and termination"),
    ("logAll", "Everything"),
];
