//! One FMU instance: its values, its model, its state and its logger.

use crate::description::{Causality, ModelDescription, VariableKind};
use crate::state::{Call, State};
use crate::types::{Fmi2Boolean, Fmi2CallbackLogger, Fmi2ComponentEnvironment, Fmi2Status};
use crate::Model;
use std::ffi::CString;

/// The value of one variable.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

/// The current values of all variables of an instance, indexed by value reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Values {
    values: Vec<Value>,
}

impl Values {
    /// The start values of the description.
    pub fn start(model: &ModelDescription) -> Self {
        let values = model
            .variables
            .iter()
            .map(|v| match v.kind {
                VariableKind::Real { start, .. } => Value::Real(start),
                VariableKind::Integer { start } => Value::Integer(start),
                VariableKind::Boolean { start } => Value::Boolean(start),
            })
            .collect();
        Self { values }
    }

    /// The real variable `vr` (NaN if `vr` is not a real: a bug the model crates test against).
    pub fn real(&self, vr: u32) -> f64 {
        match self.values.get(vr as usize) {
            Some(Value::Real(x)) => *x,
            _ => f64::NAN,
        }
    }

    /// The integer variable `vr` (0 if it is not an integer).
    pub fn integer(&self, vr: u32) -> i32 {
        match self.values.get(vr as usize) {
            Some(Value::Integer(x)) => *x,
            _ => 0,
        }
    }

    /// The boolean variable `vr` (false if it is not a boolean).
    pub fn boolean(&self, vr: u32) -> bool {
        matches!(self.values.get(vr as usize), Some(Value::Boolean(true)))
    }

    /// Writes the real variable `vr` (ignored if it is not a real).
    pub fn set_real(&mut self, vr: u32, x: f64) {
        if let Some(Value::Real(slot)) = self.values.get_mut(vr as usize) {
            *slot = x;
        }
    }

    /// Writes the integer variable `vr` (ignored if it is not an integer).
    pub fn set_integer(&mut self, vr: u32, x: i32) {
        if let Some(Value::Integer(slot)) = self.values.get_mut(vr as usize) {
            *slot = x;
        }
    }

    /// Writes the boolean variable `vr` (ignored if it is not a boolean).
    pub fn set_boolean(&mut self, vr: u32, x: bool) {
        if let Some(Value::Boolean(slot)) = self.values.get_mut(vr as usize) {
            *slot = x;
        }
    }
}

/// Why a call did not succeed, and what it does to the instance.
#[derive(Debug)]
pub enum Failure {
    /// Bad arguments or a call in the wrong state: fmi2Error, the instance is unchanged.
    Refused(String),
    /// The value was not taken (e.g. NaN input): fmi2Discard, the instance is unchanged.
    Discarded(String),
    /// The model itself failed: fmi2Error, the instance enters the Error state.
    Failed(String),
}

/// The result of one FMI call before it becomes an fmi2Status.
pub type CallResult = Result<Fmi2Status, Failure>;

/// Which messages the logger sends to the host (FMI's `loggingOn`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verbosity {
    /// Errors, discards and warnings only (`loggingOn` false).
    Problems,
    /// Informational messages too (`loggingOn` true).
    Debug,
}

impl Verbosity {
    /// The verbosity an fmi2Boolean `loggingOn` asks for.
    pub fn from_logging_on(logging_on: Fmi2Boolean) -> Self {
        match logging_on {
            0 => Self::Problems,
            _ => Self::Debug,
        }
    }
}

/// The host's logger and which messages it gets.
pub struct Logger {
    callback: Fmi2CallbackLogger,
    environment: Fmi2ComponentEnvironment,
    instance_name: CString,
    /// Whether informational messages are sent (errors and warnings always are).
    pub verbosity: Verbosity,
}

impl Logger {
    /// A logger calling the host's callback (which may be NULL).
    pub fn new(
        callback: Fmi2CallbackLogger,
        environment: Fmi2ComponentEnvironment,
        instance_name: &str,
        verbosity: Verbosity,
    ) -> Self {
        let instance_name = CString::new(instance_name.replace('\0', "")).unwrap_or_default();
        Self {
            callback,
            environment,
            instance_name,
            verbosity,
        }
    }

    /// Sends `message` with `status` under `category` to the host.
    pub fn log(&self, status: Fmi2Status, category: &str, message: &str) {
        if status == Fmi2Status::Ok && self.verbosity == Verbosity::Problems {
            return;
        }
        let Some(callback) = self.callback else {
            return;
        };
        let category = CString::new(category).unwrap_or_default();
        // The message is passed as a "%s" argument so that '%' in it is never interpreted.
        let message = CString::new(message.replace('\0', "")).unwrap_or_default();
        // SAFETY: the host promised a printf-style logger; every pointer is a valid C string.
        unsafe {
            callback(
                self.environment,
                self.instance_name.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            )
        };
    }
}

/// One instance of model `M` behind an fmi2Component.
pub struct Instance<M: Model> {
    /// The host's logger.
    pub logger: Logger,
    /// State machine position.
    pub state: State,
    /// Current variable values.
    pub values: Values,
    /// The model's own state.
    pub model: M,
    /// Control steps taken since initialisation: the model is at `start_time + steps * control_step`.
    pub steps: u64,
    /// fmi2SetupExperiment's start time.
    pub start_time: f64,
    /// The communication point the host has reached (the end of its last fmi2DoStep); at or after
    /// the model's last control instant, before the next one.
    pub time: f64,
    /// Whether parameters changed since the model was last initialised (in initialisation mode).
    pub needs_initialize: bool,
}

/// A saved instance for fmi2GetFMUstate.
pub struct Snapshot<M: Model> {
    state: State,
    values: Values,
    model: M::Snapshot,
    steps: u64,
    start_time: f64,
    time: f64,
    needs_initialize: bool,
}

impl<M: Model> Instance<M> {
    /// A freshly instantiated model.
    pub fn new(model: M, logger: Logger) -> Self {
        Self {
            logger,
            state: State::Instantiated,
            values: Values::start(M::description()),
            model,
            steps: 0,
            start_time: 0.0,
            time: 0.0,
            needs_initialize: true,
        }
    }

    /// fmi2SetupExperiment: the experiment starts, and the first control instant is, at `start_time`.
    pub fn start_at(&mut self, start_time: f64) {
        self.start_time = start_time;
        self.time = start_time;
    }

    /// The time of control instant `k`, computed from whole control steps (never accumulated).
    fn instant(&self, k: u64) -> f64 {
        self.start_time + k as f64 * M::description().control_step
    }

    /// Refuses `call` unless the current state allows it.
    pub fn check_state(&self, call: Call, function: &str) -> Result<(), Failure> {
        if self.state.allows(call) {
            Ok(())
        } else {
            Err(Failure::Refused(format!(
                "{function} is not allowed in state {:?}",
                self.state
            )))
        }
    }

    /// Runs the model's initialisation if parameters changed since it last ran.
    pub fn ensure_initialized(&mut self) -> Result<(), Failure> {
        if self.needs_initialize {
            self.model
                .initialize(&mut self.values)
                .map_err(Failure::Failed)?;
            self.needs_initialize = false;
        }
        Ok(())
    }

    /// fmi2Reset: back to the instantiated state with start values (the model may carry some over).
    pub fn reset(&mut self) {
        let mut fresh = Values::start(M::description());
        M::after_reset(&self.values, &mut fresh);
        self.values = fresh;
        self.state = State::Instantiated;
        self.steps = 0;
        self.start_time = 0.0;
        self.time = 0.0;
        self.needs_initialize = true;
    }

    /// Checks that the host may write variable `vr` now, naming it in the refusal.
    pub fn check_settable(&self, vr: u32) -> Result<&'static crate::Variable, Failure> {
        let var = M::description()
            .variable(vr)
            .ok_or_else(|| Failure::Refused(format!("no variable has value reference {vr}")))?;
        match (var.causality, self.state) {
            (Causality::Input, _) => Ok(var),
            (Causality::Parameter, State::Instantiated | State::InitializationMode) => Ok(var),
            (Causality::Parameter, _) => Err(Failure::Refused(format!(
                "parameter '{}' is fixed: set it before fmi2ExitInitializationMode (or after fmi2Reset)",
                var.name
            ))),
            _ => Err(Failure::Refused(format!("variable '{}' is an {:?}, which the host cannot set", var.name, var.causality))),
        }
    }

    /// fmi2DoStep: the model is sampled, one control step per control instant
    /// `t_k = start_time + k * control_step`. A communication step from `current` to
    /// `current + step_size` (any positive size) takes the control steps of the instants in
    /// `(current, current + step_size]`, each with the inputs held at their values of this call;
    /// instants within 1e-9 relative of the end count as reached, so that a host stepping whole
    /// control steps gets exactly one model step per control step. Between instants the outputs
    /// hold the last control step's values (its reward included).
    pub fn do_step(&mut self, current: f64, step_size: f64) -> CallResult {
        let dt = M::description().control_step;
        if !current.is_finite() || !near(current, self.time) {
            return Err(Failure::Refused(format!(
                "currentCommunicationPoint {current} does not match the FMU's time {}",
                self.time
            )));
        }
        if !step_size.is_finite() || step_size <= 0.0 {
            return Err(Failure::Refused(format!(
                "communicationStepSize {step_size} is not a positive number of seconds"
            )));
        }
        let end = current + step_size;
        let reached = (end - self.start_time) / dt;
        let mut last = reached.floor() as u64;
        if near(self.instant(last + 1), end) {
            last += 1;
        }
        while self.steps < last {
            if let Err(message) = self.model.step(&mut self.values) {
                return Err(Failure::Failed(format!(
                    "step at t = {} failed: {message}",
                    self.instant(self.steps)
                )));
            }
            self.steps += 1;
        }
        self.time = end;
        Ok(Fmi2Status::Ok)
    }

    /// fmi2GetFMUstate.
    pub fn save(&self) -> Result<Snapshot<M>, Failure> {
        let model = self.model.save().map_err(Failure::Refused)?;
        Ok(Snapshot {
            state: self.state,
            values: self.values.clone(),
            model,
            steps: self.steps,
            start_time: self.start_time,
            time: self.time,
            needs_initialize: self.needs_initialize,
        })
    }

    /// fmi2SetFMUstate.
    pub fn restore(&mut self, snapshot: &Snapshot<M>) -> CallResult {
        self.model
            .restore(&snapshot.model)
            .map_err(Failure::Failed)?;
        self.state = snapshot.state;
        self.values = snapshot.values.clone();
        self.steps = snapshot.steps;
        self.start_time = snapshot.start_time;
        self.time = snapshot.time;
        self.needs_initialize = snapshot.needs_initialize;
        Ok(Fmi2Status::Ok)
    }
}

/// Whether two times are the same up to rounding: 1e-9 relative (absolute below 1 s).
fn near(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}
