//! Resolving a [`Binding`] against a model description: the variables behind actions,
//! observations, reward and termination, the parameters to set, and the time grid.
//!
//! Defaults when the binding is silent: real inputs are the actions (range = declared min/max),
//! the output `reward` is the reward, the output `terminated` (Boolean or Real) the termination,
//! every other real output is observed; `seed` receives the reset seed; step size and episode
//! length come from `DefaultExperiment`.

use evalexpr::{ContextWithMutableVariables, HashMapContext, Node, Value};

use crate::binding::{ActionBinding, Binding, ParameterValue, ResetMode};
use crate::cosim::ScalarValue;
use crate::model::{Causality, ModelInfo, VarType, Variable};
use crate::EnvError;

/// Name of the output used as reward when the binding names none.
pub const DEFAULT_REWARD: &str = "reward";
/// Name of the output used as termination when the binding names none.
pub const DEFAULT_TERMINATED: &str = "terminated";
/// Name of the parameter that receives the reset seed when the binding names none.
pub const DEFAULT_SEED_PARAMETER: &str = "seed";

/// An action variable and the range that [-1, 1] is scaled to.
#[derive(Debug, Clone)]
pub(crate) struct ActionVariable {
    pub name: String,
    pub value_reference: u32,
    pub low: f64,
    pub high: f64,
}

/// The variables read after every step, grouped by type for one FMI call each.
#[derive(Debug, Clone, Default)]
pub(crate) struct Readout {
    pub real_names: Vec<String>,
    pub real_vrs: Vec<u32>,
    pub boolean_names: Vec<String>,
    pub boolean_vrs: Vec<u32>,
}

/// Where a value of the readout is.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Slot {
    Real(usize),
    Boolean(usize),
}

/// Reward or termination: one variable, or an expression over variables.
#[derive(Debug, Clone)]
pub(crate) enum Signal {
    Variable(Slot),
    Expression {
        text: String,
        tree: Node,
        inputs: Vec<(String, Slot)>,
    },
}

/// What the binding resolves to for one model.
#[derive(Debug, Clone)]
pub(crate) struct Roles {
    pub actions: Vec<ActionVariable>,
    pub observations: Vec<usize>,
    pub readout: Readout,
    pub reward: Signal,
    pub terminated: Option<Signal>,
    pub seed: Option<Variable>,
    pub parameters: Vec<(Variable, ScalarValue)>,
    pub step_size: f64,
    pub start_time: f64,
    pub max_episode_steps: Option<usize>,
    pub reset_mode: ResetMode,
}

impl Roles {
    /// Resolves `binding` against `model`; every error names the variable or key at fault.
    pub fn resolve(model: &ModelInfo, binding: &Binding) -> Result<Roles, EnvError> {
        let mut readout = Readout::default();
        let actions = resolve_actions(model, binding)?;

        let reward_text = binding.reward.as_deref().unwrap_or(DEFAULT_REWARD);
        if binding.reward.is_none() && model.variable(DEFAULT_REWARD).is_none() {
            return Err(EnvError::Binding(format!(
                "the FMU has no output named `{DEFAULT_REWARD}`; give `reward = \"<variable or \
                 expression>\"` in a binding file"
            )));
        }
        let terminated_text = match &binding.terminated {
            Some(text) => Some(text.as_str()),
            None => model
                .variable(DEFAULT_TERMINATED)
                .map(|_| DEFAULT_TERMINATED),
        };

        let observation_names: Vec<String> = match &binding.observations {
            Some(names) => names.clone(),
            None => model
                .variables
                .iter()
                .filter(|v| {
                    v.causality == Causality::Output
                        && v.var_type == VarType::Real
                        && v.name != reward_text
                        && Some(v.name.as_str()) != terminated_text
                })
                .map(|v| v.name.clone())
                .collect(),
        };
        if observation_names.is_empty() {
            return Err(EnvError::Binding(
                "no observations: the FMU has no real outputs besides reward/terminated; list \
                 `observations` in a binding file"
                    .into(),
            ));
        }
        let observations = observation_names
            .iter()
            .map(|name| {
                let variable = find(model, name, "observation")?;
                match readout.slot(variable, "observation")? {
                    Slot::Real(index) => Ok(index),
                    Slot::Boolean(_) => Err(EnvError::Binding(format!(
                        "observation `{name}` is Boolean; observations must be Real"
                    ))),
                }
            })
            .collect::<Result<Vec<_>, _>>()?;

        let reward = Signal::resolve(model, &mut readout, reward_text, "reward")?;
        reward.validate_number(&readout)?;
        let terminated = terminated_text
            .map(|text| Signal::resolve(model, &mut readout, text, "terminated"))
            .transpose()?;
        if let Some(signal) = &terminated {
            signal.validate_boolean(&readout)?;
        }

        let step_size = binding
            .step_size
            .or(model.default_experiment.step_size)
            .ok_or_else(|| {
                EnvError::Binding(
                    "no step size: DefaultExperiment has no stepSize; set `step_size` in a binding file"
                        .into(),
                )
            })?;
        if !(step_size.is_finite() && step_size > 0.0) {
            return Err(EnvError::Binding(format!(
                "step size {step_size} is not a positive number"
            )));
        }
        let start_time = binding
            .start_time
            .or(model.default_experiment.start_time)
            .unwrap_or(0.0);
        let max_episode_steps = binding.max_episode_steps.or_else(|| {
            let stop = model.default_experiment.stop_time?;
            let steps = ((stop - start_time) / step_size).round();
            (steps >= 1.0).then_some(steps as usize)
        });

        Ok(Roles {
            actions,
            observations,
            readout,
            reward,
            terminated,
            seed: resolve_seed(model, binding)?,
            parameters: resolve_parameters(model, binding)?,
            step_size,
            start_time,
            max_episode_steps,
            reset_mode: binding.reset.unwrap_or_default(),
        })
    }

    /// Names of the observation variables, in order.
    pub fn observation_names(&self) -> Vec<String> {
        self.observations
            .iter()
            .map(|&i| self.readout.real_names[i].clone())
            .collect()
    }
}

impl Readout {
    /// The slot of `variable`, adding it to the readout the first time.
    fn slot(&mut self, variable: &Variable, role: &str) -> Result<Slot, EnvError> {
        let (names, vrs, make): (_, _, fn(usize) -> Slot) = match variable.var_type {
            VarType::Real => (&mut self.real_names, &mut self.real_vrs, Slot::Real),
            VarType::Boolean => (
                &mut self.boolean_names,
                &mut self.boolean_vrs,
                Slot::Boolean,
            ),
            ref other => {
                return Err(EnvError::Binding(format!(
                    "{role} uses `{}` of type {other}; only Real and Boolean variables can be read",
                    variable.name
                )))
            }
        };
        let index = match names.iter().position(|n| *n == variable.name) {
            Some(index) => index,
            None => {
                names.push(variable.name.clone());
                vrs.push(variable.value_reference);
                names.len() - 1
            }
        };
        Ok(make(index))
    }
}

impl Signal {
    /// A variable name is that variable; anything else is parsed as an evalexpr expression.
    fn resolve(
        model: &ModelInfo,
        readout: &mut Readout,
        text: &str,
        role: &str,
    ) -> Result<Signal, EnvError> {
        if let Some(variable) = model.variable(text) {
            return Ok(Signal::Variable(readout.slot(variable, role)?));
        }
        let tree = evalexpr::build_operator_tree(text)
            .map_err(|e| EnvError::Binding(format!("{role} expression `{text}`: {e}")))?;
        let mut inputs = Vec::new();
        for identifier in tree.iter_variable_identifiers() {
            if inputs.iter().any(|(name, _)| name == identifier) {
                continue;
            }
            let variable = model.variable(identifier).ok_or_else(|| {
                EnvError::Binding(format!(
                    "{role} expression `{text}` uses `{identifier}`, which is not a variable of the FMU"
                ))
            })?;
            inputs.push((identifier.to_owned(), readout.slot(variable, role)?));
        }
        Ok(Signal::Expression {
            text: text.to_owned(),
            tree,
            inputs,
        })
    }

    /// The signal's value as a number (Booleans are 0 or 1).
    pub fn number(&self, reals: &[f64], booleans: &[bool]) -> Result<f64, EnvError> {
        match self {
            Signal::Variable(Slot::Real(i)) => Ok(reals[*i]),
            Signal::Variable(Slot::Boolean(i)) => Ok(f64::from(u8::from(booleans[*i]))),
            Signal::Expression { text, tree, inputs } => tree
                .eval_number_with_context(&context(inputs, reals, booleans)?)
                .map_err(|e| EnvError::Binding(format!("reward expression `{text}`: {e}"))),
        }
    }

    /// The signal's value as a Boolean (a Real variable is true when non-zero).
    pub fn boolean(&self, reals: &[f64], booleans: &[bool]) -> Result<bool, EnvError> {
        match self {
            Signal::Variable(Slot::Real(i)) => Ok(reals[*i] != 0.0),
            Signal::Variable(Slot::Boolean(i)) => Ok(booleans[*i]),
            Signal::Expression { text, tree, inputs } => tree
                .eval_boolean_with_context(&context(inputs, reals, booleans)?)
                .map_err(|e| EnvError::Binding(format!("terminated expression `{text}`: {e}"))),
        }
    }

    /// Description for `inspect`.
    pub fn describe(&self, readout: &Readout) -> String {
        match self {
            Signal::Variable(Slot::Real(i)) => format!("variable `{}`", readout.real_names[*i]),
            Signal::Variable(Slot::Boolean(i)) => {
                format!("variable `{}`", readout.boolean_names[*i])
            }
            Signal::Expression { text, .. } => format!("expression `{text}`"),
        }
    }

    /// Checks at load time that the expression evaluates to a number (with all inputs zero).
    fn validate_number(&self, readout: &Readout) -> Result<(), EnvError> {
        let (reals, booleans) = zeros(readout);
        self.number(&reals, &booleans).map(|_| ())
    }

    /// Checks at load time that the expression evaluates to a Boolean (with all inputs zero).
    fn validate_boolean(&self, readout: &Readout) -> Result<(), EnvError> {
        let (reals, booleans) = zeros(readout);
        self.boolean(&reals, &booleans).map(|_| ())
    }
}

fn zeros(readout: &Readout) -> (Vec<f64>, Vec<bool>) {
    (
        vec![0.0; readout.real_vrs.len()],
        vec![false; readout.boolean_vrs.len()],
    )
}

fn context(
    inputs: &[(String, Slot)],
    reals: &[f64],
    booleans: &[bool],
) -> Result<HashMapContext, EnvError> {
    let mut context = HashMapContext::new();
    for (name, slot) in inputs {
        let value = match *slot {
            Slot::Real(i) => Value::Float(reals[i]),
            Slot::Boolean(i) => Value::Boolean(booleans[i]),
        };
        context
            .set_value(name.clone(), value)
            .map_err(|e| EnvError::Binding(format!("`{name}`: {e}")))?;
    }
    Ok(context)
}

fn find<'m>(model: &'m ModelInfo, name: &str, role: &str) -> Result<&'m Variable, EnvError> {
    model.variable(name).ok_or_else(|| {
        EnvError::Binding(format!(
            "{role} `{name}` is not a variable of the FMU (model `{}`)",
            model.model_name
        ))
    })
}

fn resolve_actions(model: &ModelInfo, binding: &Binding) -> Result<Vec<ActionVariable>, EnvError> {
    let requested: Vec<ActionBinding> = match &binding.actions {
        Some(actions) => actions.clone(),
        None => model
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Input && v.var_type == VarType::Real)
            .map(|v| ActionBinding::Name(v.name.clone()))
            .collect(),
    };
    if requested.is_empty() {
        return Err(no_actions(model));
    }
    requested
        .iter()
        .map(|action| {
            let variable = find(model, action.name(), "action")?;
            if variable.causality != Causality::Input || variable.var_type != VarType::Real {
                return Err(EnvError::Binding(format!(
                    "action `{}` is {}; actions must be Real (FMI 3.0: Float64) scalar inputs",
                    variable.name,
                    kind_of(variable)
                )));
            }
            let (min, max) = match action {
                ActionBinding::Name(_) => (None, None),
                ActionBinding::Range { min, max, .. } => (*min, *max),
            };
            let (Some(low), Some(high)) = (min.or(variable.min), max.or(variable.max)) else {
                return Err(EnvError::Binding(format!(
                    "input `{0}` has no declared min/max; give its range in a binding file: \
                     actions = [{{ name = \"{0}\", min = .., max = .. }}]",
                    variable.name
                )));
            };
            if !(low.is_finite() && high.is_finite() && low < high) {
                return Err(EnvError::Binding(format!(
                    "action `{}` has the empty or infinite range [{low}, {high}]",
                    variable.name
                )));
            }
            Ok(ActionVariable {
                name: variable.name.clone(),
                value_reference: variable.value_reference,
                low,
                high,
            })
        })
        .collect()
}

/// Why the defaults found no action: no input at all, or none that can be one.
fn no_actions(model: &ModelInfo) -> EnvError {
    let inputs: Vec<String> = model
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .map(|v| format!("`{}` ({})", v.name, v.var_type))
        .collect();
    EnvError::Binding(if inputs.is_empty() {
        format!(
            "no actions: the FMU (model `{}`) has no inputs, and a controller needs at least one \
             input to drive",
            model.model_name
        )
    } else {
        format!(
            "no actions: none of the FMU's inputs is a Real (FMI 3.0: Float64) scalar, which an \
             action must be; its inputs: {}",
            inputs.join(", ")
        )
    })
}

/// "an input of type Int32", "an output array of type Float64[]": what a variable is, in words.
fn kind_of(variable: &Variable) -> String {
    let causality = variable.causality.to_string();
    let article = if causality.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    let array = match &variable.var_type {
        VarType::Other(name) if name.ends_with(']') => " array",
        _ => "",
    };
    format!("{article} {causality}{array} of type {}", variable.var_type)
}

fn resolve_seed(model: &ModelInfo, binding: &Binding) -> Result<Option<Variable>, EnvError> {
    let variable = match &binding.seed_parameter {
        Some(name) => find(model, name, "seed_parameter")?,
        None => match model.variable(DEFAULT_SEED_PARAMETER) {
            Some(v) if v.causality == Causality::Parameter => v,
            _ => return Ok(None),
        },
    };
    match variable.var_type {
        VarType::Real | VarType::Int32 | VarType::Int64 | VarType::UInt32 | VarType::UInt64 => {
            Ok(Some(variable.clone()))
        }
        ref other => Err(EnvError::Binding(format!(
            "seed parameter `{}` is of type {other}; it must be a number",
            variable.name
        ))),
    }
}

fn resolve_parameters(
    model: &ModelInfo,
    binding: &Binding,
) -> Result<Vec<(Variable, ScalarValue)>, EnvError> {
    binding
        .parameters
        .iter()
        .map(|(name, value)| {
            let variable = find(model, name, "parameter")?;
            if variable.causality != Causality::Parameter {
                return Err(EnvError::Binding(format!(
                    "`{name}` is {}, not a parameter",
                    kind_of(variable)
                )));
            }
            let mismatch = || {
                EnvError::Binding(format!(
                    "parameter `{name}` is of type {}, which cannot take the value {value:?}",
                    variable.var_type
                ))
            };
            let scalar = match (&variable.var_type, *value) {
                (VarType::Real, ParameterValue::Float(v)) => ScalarValue::Real(v),
                (VarType::Real, ParameterValue::Int(v)) => ScalarValue::Real(v as f64),
                (VarType::Boolean, ParameterValue::Bool(v)) => ScalarValue::Boolean(v),
                (VarType::Int32, ParameterValue::Int(v)) => {
                    ScalarValue::Int32(v.try_into().map_err(|_| mismatch())?)
                }
                (VarType::Int64, ParameterValue::Int(v)) => ScalarValue::Int64(v),
                (VarType::UInt32, ParameterValue::Int(v)) => {
                    ScalarValue::UInt32(v.try_into().map_err(|_| mismatch())?)
                }
                (VarType::UInt64, ParameterValue::Int(v)) => {
                    ScalarValue::UInt64(v.try_into().map_err(|_| mismatch())?)
                }
                _ => return Err(mismatch()),
            };
            Ok((variable.clone(), scalar))
        })
        .collect()
}

/// The value a seed parameter of type `var_type` receives for `seed` (see the README).
pub(crate) fn seed_value(var_type: &VarType, seed: u64) -> ScalarValue {
    match var_type {
        VarType::Int32 => ScalarValue::Int32(seed as u32 as i32),
        VarType::UInt32 => ScalarValue::UInt32(seed as u32),
        VarType::Int64 => ScalarValue::Int64(seed as i64),
        VarType::UInt64 => ScalarValue::UInt64(seed),
        // resolve_seed admits only numbers; a Real seed is the seed as a float.
        _ => ScalarValue::Real(seed as f64),
    }
}
