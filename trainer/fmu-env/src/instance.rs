//! The FMI calls the environment makes, through the `fmi` crate, for FMI 2.0 and 3.0 and both
//! interfaces alike.
//!
//! [`Import`] owns the extracted FMU (its temporary folder) and checks, before the first
//! instantiation, that the binary of the interface in use exists and exports every function the
//! environment calls (the `fmi` crate would panic on a missing one). [`Instance`] is one
//! instance: co-simulation, or model exchange with the host's solver ([`Simulated`]); its
//! methods return [`CallError`] naming the failing FMI function.

use std::path::Path;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{
    CoSimulation as _, Common as _, InstanceCS as Fmi2Cs, InstanceME as Fmi2Me,
};
use fmi::fmi2::Fmi2Error;
use fmi::fmi3::import::Fmi3Import;
use fmi::fmi3::instance::{InstanceCS as Fmi3Cs, InstanceME as Fmi3Me};
use fmi::fmi3::{CoSimulation as _, Fmi3Error, Fmi3Model as _, GetSet};
use fmi::traits::{FmiImport, FmiInstance};
use tempfile::TempDir;

use crate::model::{FmiVersion, Interface, InterfaceKind, ModelInfo, VarType};
use crate::model_exchange::{Simulated, SolverStats, NAMES2, NAMES3};
use crate::roles::Access;
use crate::solver::SolverSettings;
use crate::{EnvError, FmiStatus};

/// A failed FMI call: which function, which status.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CallError {
    pub function: &'static str,
    pub status: FmiStatus,
}

impl CallError {
    /// The environment's error for this call failing at simulation time `time`.
    pub fn at(self, time: f64) -> EnvError {
        EnvError::FmiCall {
            function: self.function,
            status: self.status,
            time,
        }
    }
}

/// A typed value to set on one variable (parameters and the seed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum ScalarValue {
    Real(f64),
    Int32(i32),
    Int64(i64),
    UInt32(u32),
    UInt64(u64),
    Boolean(bool),
}

/// An extracted FMU whose binary is known to load and to export what the environment calls,
/// with the interface that drives it.
pub(crate) struct Import {
    fmu: Fmu,
    interface: Interface,
    solver: SolverSettings,
}

/// The fmi crate's import of one FMI version.
enum Fmu {
    V2(Fmi2Import),
    V3(Fmi3Import),
}

/// One instance (boxed: the fmi crate's instances hold their whole binding table).
pub(crate) enum Instance {
    /// FMI 2.0 co-simulation.
    Cs2(Box<Fmi2Cs>),
    /// FMI 3.0 co-simulation.
    Cs3(Box<Fmi3Cs>),
    /// FMI 2.0 model exchange, integrated by the host.
    Me2(Box<Simulated<Fmi2Me>>),
    /// FMI 3.0 model exchange, integrated by the host.
    Me3(Box<Simulated<Fmi3Me>>),
}

/// `$v2` with `$i` bound to the FMI 2.0 instance, or `$v3` with `$j` bound to the FMI 3.0 one,
/// whichever the interface.
macro_rules! by_version {
    ($instance:expr, $i:ident => $v2:expr, $j:ident => $v3:expr) => {
        match $instance {
            Instance::Cs2(cs) => {
                let $i = &mut **cs;
                $v2
            }
            Instance::Me2(me) => {
                let $i = &mut me.fmu;
                $v2
            }
            Instance::Cs3(cs) => {
                let $j = &mut **cs;
                $v3
            }
            Instance::Me3(me) => {
                let $j = &mut me.fmu;
                $v3
            }
        }
    };
}

impl Import {
    /// Takes over the extracted FMU in `dir` and checks its binary: that it exports what every
    /// FMU is called with, and the getters and setters of the types in `typed`.
    pub fn open(
        dir: TempDir,
        xml: &str,
        model: &ModelInfo,
        typed: &[(VarType, Access)],
        interface: &Interface,
        solver: SolverSettings,
    ) -> Result<Import, EnvError> {
        let malformed = |e: fmi::Error| EnvError::MalformedModelDescription(e.to_string());
        let fmu = match model.fmi_version {
            FmiVersion::V2 => Fmu::V2(Fmi2Import::new(dir, xml).map_err(malformed)?),
            FmiVersion::V3 => Fmu::V3(Fmi3Import::new(dir, xml).map_err(malformed)?),
        };
        let import = Import {
            fmu,
            interface: interface.clone(),
            solver,
        };
        import.check_binary(typed)?;
        Ok(import)
    }

    /// Creates a new instance (`fmi2Instantiate`, `fmi3InstantiateCoSimulation` or
    /// `fmi3InstantiateModelExchange`).
    pub fn instantiate(&self, name: &str, model: &ModelInfo) -> Result<Instance, EnvError> {
        let solver = self.solver;
        let (created, function) = match (&self.fmu, self.interface.kind) {
            (Fmu::V2(import), InterfaceKind::CoSimulation) => (
                import
                    .instantiate_cs(name, false, false)
                    .map(|i| Instance::Cs2(Box::new(i))),
                "fmi2Instantiate",
            ),
            (Fmu::V2(import), InterfaceKind::ModelExchange) => (
                import.instantiate_me(name, false, false).map(|i| {
                    let me = Simulated::new(i, model, solver, &NAMES2);
                    Instance::Me2(Box::new(me))
                }),
                "fmi2Instantiate",
            ),
            (Fmu::V3(import), InterfaceKind::CoSimulation) => (
                import
                    .instantiate_cs(name, false, false, false, false, &[])
                    .map(|i| Instance::Cs3(Box::new(i))),
                "fmi3InstantiateCoSimulation",
            ),
            (Fmu::V3(import), InterfaceKind::ModelExchange) => (
                import.instantiate_me(name, false, false).map(|i| {
                    let me = Simulated::new(i, model, solver, &NAMES3);
                    Instance::Me3(Box::new(me))
                }),
                "fmi3InstantiateModelExchange",
            ),
        };
        created.map_err(|e| match e {
            fmi::Error::Instantiation => EnvError::Instantiation {
                function,
                guid: model.guid.clone(),
            },
            other => EnvError::LibraryLoad {
                library: self.interface.model_identifier.clone(),
                reason: other.to_string(),
            },
        })
    }

    /// Checks that the binary exists and exports every function the environment calls with the
    /// types in `typed`.
    fn check_binary(&self, typed: &[(VarType, Access)]) -> Result<(), EnvError> {
        let model_identifier = &self.interface.model_identifier;
        let library = self.library(model_identifier)?;
        let exported = self
            .exported(model_identifier)
            .map_err(|e| EnvError::LibraryLoad {
                library: library.clone(),
                reason: e.to_string(),
            })?;
        let needed: Vec<&'static str> = typed
            .iter()
            .filter_map(|(t, access)| typed_function(self.version(), t, *access))
            .collect();
        // The typed getters and setters only where the binding reads or sets that type.
        let required = |name: &&str| !is_typed(name) || needed.contains(name);
        match exported
            .into_iter()
            .find(|(name, ok)| !ok && required(name))
        {
            Some((function, _)) => Err(EnvError::MissingFunction { library, function }),
            None => Ok(()),
        }
    }

    /// The binary's path inside the extracted FMU, checked to be there.
    fn library(&self, model_identifier: &str) -> Result<String, EnvError> {
        let (root, relative) = match &self.fmu {
            Fmu::V2(import) => (
                import.archive_path(),
                import.shared_lib_path(model_identifier),
            ),
            Fmu::V3(import) => (
                import.archive_path(),
                import.shared_lib_path(model_identifier),
            ),
        };
        let relative = relative.map_err(|e| EnvError::NoBinary {
            expected: e.to_string(),
            found: binaries_in(root),
        })?;
        let library = relative.display().to_string();
        if !root.join(&relative).is_file() {
            return Err(EnvError::NoBinary {
                expected: library,
                found: binaries_in(root),
            });
        }
        Ok(library)
    }

    /// Every function the environment may call, and whether the binary exports it.
    fn exported(&self, model_identifier: &str) -> Result<Vec<(&'static str, bool)>, fmi::Error> {
        /// `(name, exported)` of each listed function of a loaded binding table.
        macro_rules! exported {
            ($binding:expr; $($function:ident),+ $(,)?) => {{
                let binding = $binding;
                vec![$((stringify!($function), binding.$function.is_ok())),+]
            }};
        }
        let me = self.interface.kind == InterfaceKind::ModelExchange;
        Ok(match &self.fmu {
            Fmu::V2(import) => {
                let binding = import.binding(model_identifier)?;
                let mut list = exported!(&binding;
                    fmi2Instantiate, fmi2FreeInstance, fmi2SetupExperiment,
                    fmi2EnterInitializationMode, fmi2ExitInitializationMode, fmi2Reset,
                    fmi2GetReal, fmi2SetReal, fmi2GetInteger, fmi2GetBoolean, fmi2SetBoolean,
                    fmi2SetInteger,
                );
                list.extend(match me {
                    false => exported!(&binding; fmi2DoStep, fmi2GetBooleanStatus),
                    true => exported!(&binding;
                        fmi2SetTime, fmi2SetContinuousStates, fmi2GetContinuousStates,
                        fmi2GetDerivatives, fmi2GetEventIndicators,
                        fmi2GetNominalsOfContinuousStates, fmi2EnterEventMode,
                        fmi2NewDiscreteStates, fmi2EnterContinuousTimeMode,
                        fmi2CompletedIntegratorStep,
                    ),
                });
                list
            }
            Fmu::V3(import) => {
                let binding = import.binding(model_identifier)?;
                let mut list = exported!(&binding;
                    fmi3FreeInstance, fmi3EnterInitializationMode,
                    fmi3ExitInitializationMode, fmi3Reset,
                    fmi3GetFloat64, fmi3SetFloat64, fmi3GetFloat32, fmi3SetFloat32,
                    fmi3GetInt8, fmi3GetInt16, fmi3GetInt32, fmi3GetInt64,
                    fmi3GetUInt8, fmi3GetUInt16, fmi3GetUInt32, fmi3GetUInt64,
                    fmi3GetBoolean, fmi3SetBoolean,
                    fmi3SetInt32, fmi3SetInt64, fmi3SetUInt32, fmi3SetUInt64,
                );
                list.extend(match me {
                    false => exported!(&binding; fmi3InstantiateCoSimulation, fmi3DoStep),
                    true => exported!(&binding;
                        fmi3InstantiateModelExchange, fmi3EnterEventMode,
                        fmi3UpdateDiscreteStates, fmi3EnterContinuousTimeMode,
                        fmi3CompletedIntegratorStep, fmi3SetTime, fmi3SetContinuousStates,
                        fmi3GetContinuousStates, fmi3GetContinuousStateDerivatives,
                        fmi3GetEventIndicators, fmi3GetNominalsOfContinuousStates,
                    ),
                });
                list
            }
        })
    }
}

impl Import {
    fn version(&self) -> FmiVersion {
        match self.fmu {
            Fmu::V2(_) => FmiVersion::V2,
            Fmu::V3(_) => FmiVersion::V3,
        }
    }
}

/// The getter or setter of values of type `var_type` (`None`: the environment never calls one).
fn typed_function(version: FmiVersion, var_type: &VarType, access: Access) -> Option<&'static str> {
    Some(match (version, var_type, access) {
        (FmiVersion::V2, VarType::Real, Access::Get) => "fmi2GetReal",
        (FmiVersion::V2, VarType::Real, Access::Set) => "fmi2SetReal",
        (FmiVersion::V2, VarType::Int32, Access::Get) => "fmi2GetInteger",
        (FmiVersion::V3, VarType::Real, Access::Get) => "fmi3GetFloat64",
        (FmiVersion::V3, VarType::Real, Access::Set) => "fmi3SetFloat64",
        (FmiVersion::V3, VarType::Float32, Access::Get) => "fmi3GetFloat32",
        (FmiVersion::V3, VarType::Float32, Access::Set) => "fmi3SetFloat32",
        (FmiVersion::V3, VarType::Int8, Access::Get) => "fmi3GetInt8",
        (FmiVersion::V3, VarType::Int16, Access::Get) => "fmi3GetInt16",
        (FmiVersion::V3, VarType::Int32, Access::Get) => "fmi3GetInt32",
        (FmiVersion::V3, VarType::Int64, Access::Get) => "fmi3GetInt64",
        (FmiVersion::V3, VarType::UInt8, Access::Get) => "fmi3GetUInt8",
        (FmiVersion::V3, VarType::UInt16, Access::Get) => "fmi3GetUInt16",
        (FmiVersion::V3, VarType::UInt32, Access::Get) => "fmi3GetUInt32",
        (FmiVersion::V3, VarType::UInt64, Access::Get) => "fmi3GetUInt64",
        _ => return None,
    })
}

/// Whether `function` is one the environment calls only for the types a binding uses.
fn is_typed(function: &str) -> bool {
    function.starts_with("fmi3GetFloat32")
        || function == "fmi3SetFloat32"
        || function == "fmi2GetInteger"
        || (function.starts_with("fmi3GetInt") || function.starts_with("fmi3GetUInt"))
}

/// Files under `binaries/` of an extracted FMU, for the "no binary for this platform" message.
fn binaries_in(root: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let Ok(platforms) = std::fs::read_dir(root.join("binaries")) else {
        return found;
    };
    for platform in platforms.flatten() {
        let platform_name = platform.file_name().to_string_lossy().into_owned();
        match std::fs::read_dir(platform.path()) {
            Ok(files) => found.extend(files.flatten().map(|f| {
                format!(
                    "binaries/{platform_name}/{}",
                    f.file_name().to_string_lossy()
                )
            })),
            Err(_) => found.push(format!("binaries/{platform_name}")),
        }
    }
    found.sort();
    found
}

/// The FMI status carried by an fmi-crate error, for both versions.
pub(crate) trait Status {
    /// The FMI status.
    fn status(self) -> FmiStatus;
}

impl Status for Fmi2Error {
    fn status(self) -> FmiStatus {
        match self {
            Fmi2Error::Discard => FmiStatus::Discard,
            Fmi2Error::Fatal => FmiStatus::Fatal,
            Fmi2Error::Error | Fmi2Error::TypesPlatformMismatch(_) => FmiStatus::Error,
        }
    }
}

impl Status for Fmi3Error {
    fn status(self) -> FmiStatus {
        match self {
            Fmi3Error::Discard => FmiStatus::Discard,
            Fmi3Error::Error => FmiStatus::Error,
            Fmi3Error::Fatal => FmiStatus::Fatal,
        }
    }
}

/// An fmi-crate result as `Result<(), CallError>` naming the FMI function.
pub(crate) fn check<T, E: Status>(
    result: Result<T, E>,
    function: &'static str,
) -> Result<(), CallError> {
    result.map(|_| ()).map_err(|e| CallError {
        function,
        status: e.status(),
    })
}

impl Instance {
    /// Sets one variable of any supported type.
    pub fn set_scalar(&mut self, vr: u32, value: ScalarValue) -> Result<(), CallError> {
        by_version!(self,
            i => match value {
                ScalarValue::Real(v) => check(i.set_real(&[vr], &[v]), "fmi2SetReal"),
                ScalarValue::Boolean(v) => {
                    check(i.set_boolean(&[vr], &[v as i32]), "fmi2SetBoolean")
                }
                ScalarValue::Int32(v) => check(i.set_integer(&[vr], &[v]), "fmi2SetInteger"),
                // FMI 2.0 has no 64-bit or unsigned integers; the roles never bind them.
                ScalarValue::Int64(_) | ScalarValue::UInt32(_) | ScalarValue::UInt64(_) => {
                    Err(CallError {
                        function: "fmi2SetInteger",
                        status: FmiStatus::Error,
                    })
                }
            },
            j => match value {
                ScalarValue::Real(v) => check(j.set_float64(&[vr], &[v]), "fmi3SetFloat64"),
                ScalarValue::Boolean(v) => check(j.set_boolean(&[vr], &[v]), "fmi3SetBoolean"),
                ScalarValue::Int32(v) => check(j.set_int32(&[vr], &[v]), "fmi3SetInt32"),
                ScalarValue::Int64(v) => check(j.set_int64(&[vr], &[v]), "fmi3SetInt64"),
                ScalarValue::UInt32(v) => check(j.set_uint32(&[vr], &[v]), "fmi3SetUInt32"),
                ScalarValue::UInt64(v) => check(j.set_uint64(&[vr], &[v]), "fmi3SetUInt64"),
            }
        )
    }

    /// Sets float variables (`Real`/`Float64`, or `Float32`: each value rounded to the nearest
    /// f32); `values` holds every element of every variable in `vrs`, in order.
    pub fn set_floats(
        &mut self,
        var_type: &VarType,
        vrs: &[u32],
        values: &[f64],
    ) -> Result<(), CallError> {
        // The roles bind only float inputs, of the FMU's FMI version.
        let unbound = Err(CallError {
            function: "fmi3SetFloat32",
            status: FmiStatus::Error,
        });
        by_version!(self,
            i => match var_type {
                VarType::Real => check(i.set_real(vrs, values), "fmi2SetReal"),
                _ => unbound,
            },
            j => match var_type {
                VarType::Real => check(j.set_float64(vrs, values), "fmi3SetFloat64"),
                VarType::Float32 => {
                    let values: Vec<f32> = values.iter().map(|&v| v as f32).collect();
                    check(j.set_float32(vrs, &values), "fmi3SetFloat32")
                }
                _ => unbound,
            }
        )
    }

    /// Reads number variables of one type into `values` (every element of every variable in
    /// `vrs`, in order), converted to f64: exactly, except 64-bit integers beyond 2^53 (rounded
    /// to the nearest f64).
    pub fn get_numbers(
        &mut self,
        var_type: &VarType,
        vrs: &[u32],
        values: &mut [f64],
    ) -> Result<(), CallError> {
        by_version!(self,
            i => match var_type {
                VarType::Real => check(i.get_real(vrs, values), "fmi2GetReal"),
                _ => {
                    let mut raw = vec![0; values.len()];
                    check(i.get_integer(vrs, &mut raw), "fmi2GetInteger")?;
                    convert(&raw, values, f64::from);
                    Ok(())
                }
            },
            j => get_numbers3(j, var_type, vrs, values)
        )
    }

    /// Reads Boolean variables.
    pub fn get_booleans(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<(), CallError> {
        if vrs.is_empty() {
            return Ok(());
        }
        by_version!(self,
            i => {
                let mut raw = vec![0; vrs.len()];
                check(i.get_boolean(vrs, &mut raw), "fmi2GetBoolean")?;
                for (value, raw) in values.iter_mut().zip(raw) {
                    *value = raw != 0;
                }
                Ok(())
            },
            j => check(j.get_boolean(vrs, values), "fmi3GetBoolean")
        )
    }

    /// `fmi2SetupExperiment` + `fmi2EnterInitializationMode` / `fmi3EnterInitializationMode`,
    /// with the solver's relative tolerance for model exchange.
    pub fn enter_initialization(&mut self, start_time: f64) -> Result<(), CallError> {
        let tolerance = match self {
            Instance::Me2(me) => Some(me.settings().rtol),
            Instance::Me3(me) => Some(me.settings().rtol),
            Instance::Cs2(_) | Instance::Cs3(_) => None,
        };
        by_version!(self,
            i => check(
                FmiInstance::enter_initialization_mode(i, tolerance, start_time, None),
                "fmi2EnterInitializationMode",
            ),
            j => check(
                FmiInstance::enter_initialization_mode(j, tolerance, start_time, None),
                "fmi3EnterInitializationMode",
            )
        )
    }

    /// `fmi2ExitInitializationMode` / `fmi3ExitInitializationMode`; for model exchange then the
    /// first event iteration and continuous-time mode. Ok(true): the FMU asks to terminate.
    pub fn exit_initialization(&mut self, time: f64) -> Result<bool, EnvError> {
        by_version!(&mut *self,
            i => check(
                FmiInstance::exit_initialization_mode(i),
                "fmi2ExitInitializationMode",
            ),
            j => check(
                FmiInstance::exit_initialization_mode(j),
                "fmi3ExitInitializationMode",
            )
        )
        .map_err(|e| e.at(time))?;
        match self {
            Instance::Me2(me) => me.begin(time),
            Instance::Me3(me) => me.begin(time),
            Instance::Cs2(_) | Instance::Cs3(_) => Ok(false),
        }
    }

    /// `fmi2Reset` / `fmi3Reset`.
    pub fn reset(&mut self) -> Result<(), CallError> {
        by_version!(self,
            i => check(FmiInstance::reset(i), "fmi2Reset"),
            j => check(FmiInstance::reset(j), "fmi3Reset")
        )
    }

    /// One step from `time` to `time + step_size`: a communication step, or the host's
    /// integration of a model-exchange FMU. `Ok(true)` when the FMU asks to end the simulation
    /// (`terminateSimulation`; FMI 2.0 co-simulation: `fmi2Discard` with `fmi2Terminated` set).
    pub fn advance(&mut self, time: f64, step_size: f64) -> Result<bool, EnvError> {
        match self {
            Instance::Cs2(i) => match i.do_step(time, step_size, true) {
                Ok(_) => Ok(false),
                Err(Fmi2Error::Discard) if matches!(i.terminated(), Ok(true)) => Ok(true),
                Err(e) => Err(CallError {
                    function: "fmi2DoStep",
                    status: e.status(),
                }
                .at(time)),
            },
            Instance::Cs3(i) => {
                let (mut event_needed, mut terminate, mut early_return) = (false, false, false);
                let mut last_successful_time = time;
                check(
                    i.do_step(
                        time,
                        step_size,
                        true,
                        &mut event_needed,
                        &mut terminate,
                        &mut early_return,
                        &mut last_successful_time,
                    ),
                    "fmi3DoStep",
                )
                .map_err(|e| e.at(time))?;
                Ok(terminate)
            }
            Instance::Me2(me) => me.advance(time, time + step_size),
            Instance::Me3(me) => me.advance(time, time + step_size),
        }
    }

    /// The solver's counters (model exchange only).
    pub fn solver_stats(&self) -> Option<SolverStats> {
        match self {
            Instance::Me2(me) => Some(me.stats()),
            Instance::Me3(me) => Some(me.stats()),
            Instance::Cs2(_) | Instance::Cs3(_) => None,
        }
    }
}

/// [`Instance::get_numbers`] for FMI 3.0: one typed call, then the conversion to f64.
fn get_numbers3(
    i: &mut impl GetSet,
    var_type: &VarType,
    vrs: &[u32],
    values: &mut [f64],
) -> Result<(), CallError> {
    macro_rules! typed {
        ($get:ident, $t:ty, $function:literal) => {{
            let mut raw: Vec<$t> = vec![Default::default(); values.len()];
            check(i.$get(vrs, &mut raw), $function)?;
            convert(&raw, values, |v| v as f64);
            Ok(())
        }};
    }
    match var_type {
        VarType::Real => check(i.get_float64(vrs, values), "fmi3GetFloat64"),
        VarType::Float32 => typed!(get_float32, f32, "fmi3GetFloat32"),
        VarType::Int8 => typed!(get_int8, i8, "fmi3GetInt8"),
        VarType::Int16 => typed!(get_int16, i16, "fmi3GetInt16"),
        VarType::Int32 => typed!(get_int32, i32, "fmi3GetInt32"),
        VarType::Int64 => typed!(get_int64, i64, "fmi3GetInt64"),
        VarType::UInt8 => typed!(get_uint8, u8, "fmi3GetUInt8"),
        VarType::UInt16 => typed!(get_uint16, u16, "fmi3GetUInt16"),
        VarType::UInt32 => typed!(get_uint32, u32, "fmi3GetUInt32"),
        VarType::UInt64 => typed!(get_uint64, u64, "fmi3GetUInt64"),
        // The roles read only numbers.
        VarType::Boolean | VarType::Other(_) => Err(CallError {
            function: "fmi3GetFloat64",
            status: FmiStatus::Error,
        }),
    }
}

fn convert<T: Copy>(raw: &[T], values: &mut [f64], to_f64: impl Fn(T) -> f64) {
    for (value, &r) in values.iter_mut().zip(raw) {
        *value = to_f64(r);
    }
}
