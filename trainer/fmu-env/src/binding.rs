//! The binding file: a TOML description of which FMU variables play which RL role.
//!
//! Every field is optional; what is left out follows the default rules. The format and the
//! defaults are documented in `trainer/fmu-env/README.md`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::model::InterfaceKind;
use crate::solver::Method;
use crate::EnvError;

/// A binding, as read from TOML. `Binding::default()` means "default rules everywhere".
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Binding {
    /// Communication step size h (default: DefaultExperiment stepSize).
    pub step_size: Option<f64>,
    /// Simulation start time t0 (default: DefaultExperiment startTime, else 0).
    pub start_time: Option<f64>,
    /// Episode length in steps, after which `truncated` is true.
    pub max_episode_steps: Option<usize>,
    /// Action variables in action-vector order, with optional range overrides.
    pub actions: Option<Vec<ActionBinding>>,
    /// Observation variables in observation-vector order.
    pub observations: Option<Vec<String>>,
    /// Reward: a variable name or an expression over variable names.
    pub reward: Option<String>,
    /// Termination: a variable name or a boolean expression over variable names.
    pub terminated: Option<String>,
    /// The parameter that receives `reset(seed)`.
    pub seed_parameter: Option<String>,
    /// How `reset` returns the FMU to its initial state.
    pub reset: Option<ResetMode>,
    /// Parameters set before every initialisation.
    #[serde(default)]
    pub parameters: BTreeMap<String, ParameterValue>,
    /// Which interface drives the FMU (default: co-simulation where it has one).
    pub interface: Option<InterfaceKind>,
    /// The ODE solver of a Model Exchange FMU.
    pub solver: Option<SolverBinding>,
}

/// `[solver]`: how a Model Exchange FMU is integrated; each key left out takes its default.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverBinding {
    /// The method (default `esdirk34`).
    pub method: Option<Method>,
    /// Relative tolerance of the step-size control (default 1e-6).
    pub rtol: Option<f64>,
    /// Absolute tolerance, scaled by each state's nominal value (default 1e-8).
    pub atol: Option<f64>,
    /// Most solver steps and events within one RL step (default 100000).
    pub max_steps: Option<usize>,
    /// Width of the time interval that locates a state event (default 1e-10, relative to max(1, |t|)).
    pub event_tolerance: Option<f64>,
    /// Most event iterations at one time instant (default 100).
    pub max_event_iterations: Option<usize>,
}

/// One action variable: a bare name, or a table with a range override.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ActionBinding {
    /// `"torque"`: the declared min/max are the range.
    Name(String),
    /// `{ name = "torque", min = -2.0, max = 2.0 }`: either bound may override the declared one.
    Range {
        /// Variable name.
        name: String,
        /// Value the action -1 maps to.
        min: Option<f64>,
        /// Value the action +1 maps to.
        max: Option<f64>,
    },
}

impl ActionBinding {
    /// The variable name.
    pub fn name(&self) -> &str {
        match self {
            ActionBinding::Name(name) | ActionBinding::Range { name, .. } => name,
        }
    }
}

/// A parameter value in the binding file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ParameterValue {
    /// `true` / `false`.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
}

/// How `reset` brings the FMU back to its initial state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ResetMode {
    /// `fmi2Reset` / `fmi3Reset`; a fresh instance if the FMU refuses.
    #[default]
    Fmi,
    /// Always free the instance and instantiate a new one.
    Reinstantiate,
}

impl Binding {
    /// Reads a binding from a TOML file.
    pub fn from_toml_file(path: &Path) -> Result<Binding, EnvError> {
        let text = std::fs::read_to_string(path).map_err(|source| EnvError::Io {
            path: path.to_owned(),
            source,
        })?;
        toml::from_str(&text).map_err(|e| EnvError::Binding(format!("{}: {e}", path.display())))
    }

    /// Reads a binding from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Binding, EnvError> {
        toml::from_str(text).map_err(|e| EnvError::Binding(e.to_string()))
    }
}
