//! [`FmuEnv`]: one FMU instance in the gymnasium shape, `reset(seed) -> obs` and
//! `step(action) -> (obs, reward, terminated, truncated)`, the action in [-1, 1] (or
//! `step_inputs(values)`, the same step in FMU units).
//!
//! Time of step k is `t_k = t0 + k * h` (computed, never accumulated), so step 10^6 happens at
//! exactly the time the FMU's own clock would name.

use std::path::{Path, PathBuf};

use crate::archive;
use crate::binding::{Binding, ResetMode};
use crate::instance::{Import, Instance};
use crate::model::{Interface, ModelInfo};
use crate::model_exchange::SolverStats;
use crate::roles::{seed_value, Inputs, Roles};
use crate::EnvError;

/// Path, inside an FMU, of the binding it carries for itself.
pub const FMU_BINDING_PATH: &str = "resources/rl_binding.toml";

/// Shape of the environment: what the learner sees.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// Observation variable names, in observation-vector order.
    pub observation_names: Vec<String>,
    /// Action variable names, in action-vector order.
    pub action_names: Vec<String>,
    /// FMU input value that action -1 maps to, per action.
    pub action_low: Vec<f64>,
    /// FMU input value that action +1 maps to, per action.
    pub action_high: Vec<f64>,
    /// Communication step size h.
    pub step_size: f64,
    /// Simulation time at reset, t0.
    pub start_time: f64,
    /// Steps after which `truncated` is true.
    pub max_episode_steps: Option<usize>,
    /// `modelName` of the FMU.
    pub model_name: String,
    /// `fmiVersion` of the FMU.
    pub fmi_version: String,
}

/// The result of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub observation: Vec<f32>,
    /// Reward of the step.
    pub reward: f64,
    /// The task ended (the MDP reached a terminal state).
    pub terminated: bool,
    /// The episode was cut by the time limit (or by a failure, see `failure`).
    pub truncated: bool,
    /// Set only by [`crate::VecEnv`]: the FMU step failed with this reason, the instance was
    /// re-created, this transition is not real (do not learn from it) and the env needs a reset.
    pub failure: Option<String>,
}

/// Counters of what an environment has done, for logs and the benchmark.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EnvStats {
    /// Calls to `reset` that succeeded.
    pub resets: u64,
    /// Resets done with `fmi2Reset` / `fmi3Reset`.
    pub fmi_resets: u64,
    /// Instances created after the first (reset fallback, `reset = "reinstantiate"`, recover).
    pub reinstantiations: u64,
    /// Resets where the FMU refused `fmi2Reset` / `fmi3Reset`.
    pub refused_resets: u64,
    /// Steps that succeeded.
    pub steps: u64,
    /// Steps that failed (FMI error status, non-finite value, failed expression).
    pub failed_steps: u64,
}

/// Where the binding in use came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BindingSource {
    /// Given by the caller.
    Caller,
    /// The FMU's own `resources/rl_binding.toml`.
    Fmu,
    /// Default rules only.
    Defaults,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EpisodeState {
    /// Instantiated, never initialised.
    Fresh,
    /// Between reset and the end of the episode.
    Running,
    /// Terminated or truncated.
    Over,
    /// The last FMI call failed; the next reset re-instantiates.
    Failed,
}

/// One FMU instance as an RL environment. Not `Send`: the FMU lives on the thread that made it.
pub struct FmuEnv {
    // Field order is drop order: the instance goes before the import that owns its files.
    instance: Option<Instance>,
    import: Import,
    model: ModelInfo,
    roles: Roles,
    spec: EnvSpec,
    binding: Binding,
    binding_source: BindingSource,
    instance_name: String,
    state: EpisodeState,
    steps_done: usize,
    numbers: Vec<f64>,
    booleans: Vec<bool>,
    /// What is set before each step: the actions' elements and the other elements of their arrays.
    inputs: Inputs,
    /// Scratch space of one typed FMI read.
    read_buffer: Vec<f64>,
    observation: Vec<f32>,
    stats: EnvStats,
}

/// An FMU unpacked into a temporary folder, its model description read.
pub(crate) struct Extracted {
    pub fmu: PathBuf,
    pub dir: tempfile::TempDir,
    pub xml: String,
    pub model: ModelInfo,
}

impl Extracted {
    /// Extracts `fmu` and reads its `modelDescription.xml`.
    pub fn open(fmu: &Path) -> Result<Extracted, EnvError> {
        let dir = archive::extract(fmu)?;
        let xml = std::fs::read_to_string(dir.path().join("modelDescription.xml"))
            .map_err(|_| EnvError::MissingModelDescription)?;
        let model = ModelInfo::parse(&xml)?;
        Ok(Extracted {
            fmu: fmu.to_owned(),
            dir,
            xml,
            model,
        })
    }
}

impl FmuEnv {
    /// Loads the FMU at `fmu` and creates one instance. `binding: None` uses the FMU's
    /// `resources/rl_binding.toml` if it has one, else the default rules.
    pub fn load(fmu: &Path, binding: Option<&Binding>) -> Result<FmuEnv, EnvError> {
        FmuEnv::from_extracted(Extracted::open(fmu)?, binding)
    }

    /// [`FmuEnv::load`] of an FMU already extracted.
    pub(crate) fn from_extracted(
        extracted: Extracted,
        binding: Option<&Binding>,
    ) -> Result<FmuEnv, EnvError> {
        let Extracted {
            fmu,
            dir,
            xml,
            model,
        } = extracted;
        let fmu = fmu.as_path();
        let (binding, binding_source) = choose_binding(binding, dir.path())?;
        let roles = Roles::resolve(&model, &binding)?;
        let import = Import::open(
            dir,
            &xml,
            &model,
            &roles.typed_functions(),
            &roles.interface,
            roles.solver,
        )?;
        let instance_name = instance_name(fmu, &model);
        let instance = import.instantiate(&instance_name, &model)?;
        let spec = EnvSpec {
            observation_names: roles.observation_names(),
            action_names: roles.actions.iter().map(|a| a.name.clone()).collect(),
            action_low: roles.actions.iter().map(|a| a.range.low).collect(),
            action_high: roles.actions.iter().map(|a| a.range.high).collect(),
            step_size: roles.step_size,
            start_time: roles.start_time,
            max_episode_steps: roles.max_episode_steps,
            model_name: model.model_name.clone(),
            fmi_version: model.fmi_version_string.clone(),
        };
        Ok(FmuEnv {
            instance: Some(instance),
            import,
            numbers: vec![0.0; roles.readout.number_names.len()],
            booleans: vec![false; roles.readout.boolean_vrs.len()],
            inputs: roles.inputs.clone(),
            read_buffer: Vec::new(),
            observation: vec![0.0; roles.observations.len()],
            model,
            roles,
            spec,
            binding,
            binding_source,
            instance_name,
            state: EpisodeState::Fresh,
            steps_done: 0,
            stats: EnvStats::default(),
        })
    }

    /// The environment's shape.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// The parsed model description.
    pub fn model(&self) -> &ModelInfo {
        &self.model
    }

    /// The interface that drives the FMU (the binding's `interface`, else co-simulation where
    /// the FMU has it).
    pub fn interface(&self) -> &Interface {
        &self.roles.interface
    }

    /// The Model Exchange solver's counters (None for co-simulation).
    pub fn solver_stats(&self) -> Option<SolverStats> {
        self.instance.as_ref().and_then(Instance::solver_stats)
    }

    /// The binding in use (the caller's, the FMU's own, or the default one).
    pub fn binding(&self) -> &Binding {
        &self.binding
    }

    /// Where the binding in use came from.
    pub fn binding_source(&self) -> &BindingSource {
        &self.binding_source
    }

    /// What the environment has done so far.
    pub fn stats(&self) -> EnvStats {
        self.stats
    }

    /// Simulation time now: `t0 + k * h` after k steps.
    pub fn time(&self) -> f64 {
        self.roles.start_time + self.steps_done as f64 * self.roles.step_size
    }

    /// Starts an episode: back to the initial state (fmi reset, or a fresh instance when the FMU
    /// refuses or the binding asks for it), parameters and `seed` set, initialisation run.
    pub fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        let observation = self.try_reset(seed);
        self.state = match observation {
            Ok(_) => EpisodeState::Running,
            Err(_) => EpisodeState::Failed,
        };
        observation
    }

    /// One step: scale `action` from [-1, 1] onto the input ranges (the f64 map of
    /// [`ActionRange`](policy_runtime::ActionRange), `a` clipped to [-1, 1] first), set them,
    /// advance by h, read.
    pub fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        self.check_step(action.iter().map(|&a| f64::from(a)))?;
        let targets = self.inputs.targets.iter();
        for ((&(group, position), &a), variable) in targets.zip(action).zip(&self.roles.actions) {
            self.inputs.groups[group].values[position] = variable.range.to_input(f64::from(a));
        }
        self.advance()
    }

    /// One step in FMU units, for hosts that compute input values (an exported policy, a
    /// controller FMU): `inputs` set as given (not scaled, not clipped; an FMU warns about a value
    /// outside its declared range itself), advance by h, read.
    pub fn step_inputs(&mut self, inputs: &[f64]) -> Result<Step, EnvError> {
        self.check_step(inputs.iter().copied())?;
        for (&(group, position), &u) in self.inputs.targets.iter().zip(inputs) {
            self.inputs.groups[group].values[position] = u;
        }
        self.advance()
    }

    /// A step may be taken now, with these values: an episode running, one finite value per action.
    fn check_step(&self, values: impl ExactSizeIterator<Item = f64>) -> Result<(), EnvError> {
        match self.state {
            EpisodeState::Running => {}
            EpisodeState::Fresh => return Err(usage("step before reset: call reset first")),
            EpisodeState::Over => {
                return Err(usage(
                    "the episode is over (terminated or truncated): call reset",
                ))
            }
            EpisodeState::Failed => {
                return Err(usage("the last FMU call failed: call reset or recover"))
            }
        }
        if values.len() != self.roles.actions.len() {
            return Err(usage(&format!(
                "action has {} values, the environment has {} actions",
                values.len(),
                self.roles.actions.len()
            )));
        }
        let mut values = values.enumerate();
        match values.find(|(_, v)| !v.is_finite()) {
            Some((bad, value)) => Err(usage(&format!(
                "action {} (`{}`) is {}",
                bad, self.roles.actions[bad].name, value
            ))),
            None => Ok(()),
        }
    }

    /// Sets the inputs, advances by h and reads; the episode's state follows the outcome.
    fn advance(&mut self) -> Result<Step, EnvError> {
        let step = self.try_step();
        self.state = match &step {
            Ok(s) if s.terminated || s.truncated => EpisodeState::Over,
            Ok(_) => EpisodeState::Running,
            Err(_) => {
                self.stats.failed_steps += 1;
                EpisodeState::Failed
            }
        };
        step
    }

    /// Frees the instance and creates a fresh one (after a failed step); call `reset` next.
    pub fn recover(&mut self) -> Result<(), EnvError> {
        self.instance = None;
        self.state = EpisodeState::Failed;
        let instance = self.import.instantiate(&self.instance_name, &self.model)?;
        self.instance = Some(instance);
        self.state = EpisodeState::Fresh;
        self.stats.reinstantiations += 1;
        Ok(())
    }

    /// The observation of the last successful reset or step.
    pub fn last_observation(&self) -> &[f32] {
        &self.observation
    }

    fn try_reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        let time = self.roles.start_time;
        match (self.state, self.roles.reset_mode) {
            (EpisodeState::Fresh, _) => {}
            (EpisodeState::Running | EpisodeState::Over, ResetMode::Fmi) => {
                match live(&mut self.instance)?.reset() {
                    Ok(()) => self.stats.fmi_resets += 1,
                    Err(_) => {
                        self.stats.refused_resets += 1;
                        self.recover()?;
                    }
                }
            }
            (EpisodeState::Running | EpisodeState::Over, ResetMode::Reinstantiate)
            | (EpisodeState::Failed, _) => self.recover()?,
        }
        let instance = live(&mut self.instance)?;
        for (variable, value) in &self.roles.parameters {
            instance
                .set_scalar(variable.value_reference, *value)
                .map_err(|e| e.at(time))?;
        }
        if let Some(variable) = &self.roles.seed {
            let value = seed_value(&variable.var_type, seed);
            instance
                .set_scalar(variable.value_reference, value)
                .map_err(|e| e.at(time))?;
        }
        instance
            .enter_initialization(time)
            .map_err(|e| e.at(time))?;
        if instance.exit_initialization(time)? {
            return Err(EnvError::solver(
                &self.model.model_name,
                "the FMU asked to terminate during initialisation",
                time,
            ));
        }
        self.steps_done = 0;
        self.read_outputs()?;
        self.stats.resets += 1;
        Ok(self.observation.clone())
    }

    fn try_step(&mut self) -> Result<Step, EnvError> {
        let time = self.time();
        let step_size = self.roles.step_size;
        let instance = live(&mut self.instance)?;
        for group in &self.inputs.groups {
            instance
                .set_floats(&group.var_type, &group.vrs, &group.values)
                .map_err(|e| e.at(time))?;
        }
        let fmu_terminates = instance.advance(time, step_size)?;
        self.steps_done += 1;
        self.read_outputs()?;
        let reward = self.roles.reward.number(&self.numbers, &self.booleans)?;
        if !reward.is_finite() {
            return Err(EnvError::NonFinite {
                variable: "reward".into(),
                value: reward,
                time: self.time(),
            });
        }
        let terminated = fmu_terminates
            || match &self.roles.terminated {
                Some(signal) => signal.boolean(&self.numbers, &self.booleans)?,
                None => false,
            };
        let truncated = self
            .roles
            .max_episode_steps
            .is_some_and(|max| self.steps_done >= max);
        self.stats.steps += 1;
        Ok(Step {
            observation: self.observation.clone(),
            reward,
            terminated,
            truncated,
            failure: None,
        })
    }

    /// Reads every bound variable, checks it is finite and fills the observation.
    fn read_outputs(&mut self) -> Result<(), EnvError> {
        let time = self.time();
        let instance = live(&mut self.instance)?;
        let readout = &self.roles.readout;
        for group in &readout.groups {
            self.read_buffer.resize(group.slots.len(), 0.0);
            instance
                .get_numbers(&group.var_type, &group.vrs, &mut self.read_buffer)
                .map_err(|e| e.at(time))?;
            for (&slot, &value) in group.slots.iter().zip(&self.read_buffer) {
                self.numbers[slot] = value;
            }
        }
        instance
            .get_booleans(&readout.boolean_vrs, &mut self.booleans)
            .map_err(|e| e.at(time))?;
        if let Some(i) = self.numbers.iter().position(|v| !v.is_finite()) {
            return Err(EnvError::NonFinite {
                variable: readout.number_names[i].clone(),
                value: self.numbers[i],
                time,
            });
        }
        // Observations are f32: each number (f64, or an integer or Float32 converted to f64
        // exactly, except integers beyond 2^53) rounded to the nearest f32.
        for (o, &slot) in self.observation.iter_mut().zip(&self.roles.observations) {
            *o = self.numbers[slot] as f32;
        }
        Ok(())
    }

    /// Description of the resolved roles, for `inspect`.
    pub(crate) fn roles(&self) -> &Roles {
        &self.roles
    }
}

/// The caller's binding, else the FMU's own (in the extracted folder `dir`), else the defaults.
fn choose_binding(
    binding: Option<&Binding>,
    dir: &Path,
) -> Result<(Binding, BindingSource), EnvError> {
    let fmu_binding_path = dir.join(FMU_BINDING_PATH);
    Ok(match binding {
        Some(binding) => (binding.clone(), BindingSource::Caller),
        None if fmu_binding_path.is_file() => {
            let text =
                std::fs::read_to_string(&fmu_binding_path).map_err(|source| EnvError::Io {
                    path: fmu_binding_path.clone(),
                    source,
                })?;
            let binding = toml::from_str(&text)
                .map_err(|e| EnvError::Binding(format!("the FMU's {FMU_BINDING_PATH}: {e}")))?;
            (binding, BindingSource::Fmu)
        }
        None => (Binding::default(), BindingSource::Defaults),
    })
}

fn instance_name(fmu: &Path, model: &ModelInfo) -> String {
    PathBuf::from(fmu)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| model.model_name.clone())
}

/// The instance, or an error if re-creating it failed.
fn live(instance: &mut Option<Instance>) -> Result<&mut Instance, EnvError> {
    instance
        .as_mut()
        .ok_or_else(|| usage("the FMU instance could not be re-created: call recover"))
}

fn usage(message: &str) -> EnvError {
    EnvError::Usage(message.to_owned())
}
