//! Resolving a [`Binding`] against a model description: the variables behind actions,
//! observations, reward and termination, the parameters to set, and the time grid.
//!
//! Defaults when the binding is silent: float inputs are the actions (range = declared min/max),
//! the output `reward` is the reward, the output `terminated` (Boolean or Real) the termination,
//! every other number output is observed; `seed` receives the reset seed; step size and episode
//! length come from `DefaultExperiment`. An FMI 3.0 array plays a role element by element: `u[1]`
//! names one element (of the row-major flattened array), `u` all of them in order.

use evalexpr::{ContextWithMutableVariables, HashMapContext, Node, Value};

use crate::binding::{ActionBinding, Binding, ParameterValue, ResetMode};
use crate::instance::ScalarValue;
use crate::model::{Causality, Interface, InterfaceKind, ModelInfo, VarType, Variable};
use crate::solver::SolverSettings;
use crate::EnvError;
use policy_runtime::ActionRange;

/// Name of the output used as reward when the binding names none.
pub const DEFAULT_REWARD: &str = "reward";
/// Name of the output used as termination when the binding names none.
pub const DEFAULT_TERMINATED: &str = "terminated";
/// Name of the parameter that receives the reset seed when the binding names none.
pub const DEFAULT_SEED_PARAMETER: &str = "seed";

/// An action (an input, or one element of an array input) and the range that [-1, 1] is scaled to.
#[derive(Debug, Clone)]
pub(crate) struct ActionVariable {
    pub name: String,
    pub range: ActionRange<f64>,
}

/// The variables set before every step, grouped by type for one FMI call each: every element of
/// each variable; the actions' elements are overwritten, the others keep their start values.
#[derive(Debug, Clone, Default)]
pub(crate) struct Inputs {
    pub groups: Vec<Group>,
    /// Where each action goes: (group, position in its `values`).
    pub targets: Vec<(usize, usize)>,
}

/// Variables of one type, set or read in one FMI call.
#[derive(Debug, Clone)]
pub(crate) struct Group {
    pub var_type: VarType,
    pub vrs: Vec<u32>,
    /// For inputs: the values to set, every element of every variable in order.
    pub values: Vec<f64>,
    /// For outputs: the readout slot of each element the call returns, in order.
    pub slots: Vec<usize>,
}

/// The variables read after every step: numbers (every float and integer type, converted to f64)
/// grouped by type for one FMI call each, and Booleans.
#[derive(Debug, Clone, Default)]
pub(crate) struct Readout {
    /// The name of each number slot (`x`, or `xs[2]` for an array element).
    pub number_names: Vec<String>,
    pub groups: Vec<Group>,
    pub boolean_names: Vec<String>,
    pub boolean_vrs: Vec<u32>,
    /// First number slot of each variable read, by value reference.
    first_slots: Vec<(u32, usize)>,
}

/// Where a value of the readout is.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Slot {
    Number(usize),
    Boolean(usize),
}

/// One scalar the binding names: a variable, or one element of an array.
pub(crate) struct Element<'m> {
    pub name: String,
    pub variable: &'m Variable,
    pub index: usize,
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
    pub inputs: Inputs,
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
    /// The interface that drives the FMU.
    pub interface: Interface,
    /// How a model-exchange FMU is integrated (the defaults for co-simulation, unused).
    pub solver: SolverSettings,
}

impl Roles {
    /// Resolves `binding` against `model`; every error names the variable or key at fault.
    pub fn resolve(model: &ModelInfo, binding: &Binding) -> Result<Roles, EnvError> {
        let mut readout = Readout::default();
        let (actions, inputs) = resolve_actions(model, binding)?;
        let texts = SignalTexts::of(model, binding)?;
        let observations = resolve_observations(model, binding, &texts, &mut readout)?;
        let reward = Signal::resolve(model, &mut readout, texts.reward, "reward")?;
        reward.validate_number(&readout)?;
        let terminated = texts
            .terminated
            .map(|text| Signal::resolve(model, &mut readout, text, "terminated"))
            .transpose()?;
        if let Some(signal) = &terminated {
            signal.validate_boolean(&readout)?;
        }
        let time = TimeGrid::resolve(model, binding)?;
        let (interface, solver) = resolve_interface(model, binding)?;
        Ok(Roles {
            interface,
            solver,
            actions,
            inputs,
            observations,
            readout,
            reward,
            terminated,
            seed: resolve_seed(model, binding)?,
            parameters: resolve_parameters(model, binding)?,
            step_size: time.step_size,
            start_time: time.start_time,
            max_episode_steps: time.max_episode_steps,
            reset_mode: binding.reset.unwrap_or_default(),
        })
    }

    /// Names of the observation variables (or array elements), in order.
    pub fn observation_names(&self) -> Vec<String> {
        self.observations
            .iter()
            .map(|&i| self.readout.number_names[i].clone())
            .collect()
    }

    /// The FMI functions the bound types need beyond those every FMU must export.
    pub fn typed_functions(&self) -> Vec<(VarType, Access)> {
        let reads = self
            .readout
            .groups
            .iter()
            .map(|g| (g.var_type.clone(), Access::Get));
        let writes = self
            .inputs
            .groups
            .iter()
            .map(|g| (g.var_type.clone(), Access::Set));
        reads.chain(writes).collect()
    }
}

/// The binding's interface (else the FMU's default one) and, for model exchange, its solver.
fn resolve_interface(
    model: &ModelInfo,
    binding: &Binding,
) -> Result<(Interface, SolverSettings), EnvError> {
    let interface = match binding.interface {
        None => model.default_interface(),
        Some(kind) => model.interface(kind).ok_or_else(|| {
            EnvError::Binding(format!(
                "interface = \"{}\": the FMU has no {} interface",
                kind.key(),
                kind
            ))
        })?,
    };
    let solver = match (interface.kind, &binding.solver) {
        (InterfaceKind::ModelExchange, solver) => SolverSettings::resolve(solver.as_ref())?,
        (InterfaceKind::CoSimulation, Some(_)) => {
            return Err(EnvError::Binding(
                "[solver] applies to model exchange; this FMU runs as co-simulation (interface = \"model-exchange\" chooses its ModelExchange interface)".into(),
            ))
        }
        (InterfaceKind::CoSimulation, None) => SolverSettings::default(),
    };
    Ok((interface.clone(), solver))
}

/// What reward and termination are read from: the binding's texts, else the default outputs.
struct SignalTexts<'a> {
    reward: &'a str,
    terminated: Option<&'a str>,
}

impl<'a> SignalTexts<'a> {
    /// The texts of `binding`, or the defaults; no reward at all is an error.
    fn of(model: &'a ModelInfo, binding: &'a Binding) -> Result<SignalTexts<'a>, EnvError> {
        if binding.reward.is_none() && model.variable(DEFAULT_REWARD).is_none() {
            return Err(EnvError::Binding(format!(
                "the FMU has no output named `{DEFAULT_REWARD}`; give `reward = \"<variable or \
                 expression>\"` in a binding file"
            )));
        }
        let terminated = match &binding.terminated {
            Some(text) => Some(text.as_str()),
            None => model
                .variable(DEFAULT_TERMINATED)
                .map(|_| DEFAULT_TERMINATED),
        };
        Ok(SignalTexts {
            reward: binding.reward.as_deref().unwrap_or(DEFAULT_REWARD),
            terminated,
        })
    }
}

/// The readout slots of the observations: the binding's list, else every number output but the
/// reward and the termination.
fn resolve_observations(
    model: &ModelInfo,
    binding: &Binding,
    texts: &SignalTexts,
    readout: &mut Readout,
) -> Result<Vec<usize>, EnvError> {
    let observation_names: Vec<String> = match &binding.observations {
        Some(names) => names.clone(),
        None => model
            .variables
            .iter()
            .filter(|v| {
                v.causality == Causality::Output
                    && v.var_type.is_number()
                    && v.name != texts.reward
                    && Some(v.name.as_str()) != texts.terminated
            })
            .map(|v| v.name.clone())
            .collect(),
    };
    if observation_names.is_empty() {
        return Err(EnvError::Binding(
            "no observations: the FMU has no number outputs besides reward/terminated; list \
             `observations` in a binding file"
                .into(),
        ));
    }
    let mut observations = Vec::new();
    for name in &observation_names {
        for element in elements(model, name, "observation")? {
            if !element.variable.var_type.is_number() {
                return Err(EnvError::Binding(format!(
                    "observation `{name}` is {}; observations must be numbers (floats or \
                     integers)",
                    kind_of(element.variable)
                )));
            }
            observations.push(readout.number_slot(&element)?);
        }
    }
    Ok(observations)
}

/// The time grid: step size, start time and the episode's step limit.
struct TimeGrid {
    step_size: f64,
    start_time: f64,
    max_episode_steps: Option<usize>,
}

impl TimeGrid {
    /// The binding's values, else `DefaultExperiment`'s (the limit from its stop time).
    fn resolve(model: &ModelInfo, binding: &Binding) -> Result<TimeGrid, EnvError> {
        let experiment = &model.default_experiment;
        let step_size = binding.step_size.or(experiment.step_size).ok_or_else(|| {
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
        let start_time = binding.start_time.or(experiment.start_time).unwrap_or(0.0);
        let max_episode_steps = binding.max_episode_steps.or_else(|| {
            let stop = experiment.stop_time?;
            let steps = ((stop - start_time) / step_size).round();
            (steps >= 1.0).then_some(steps as usize)
        });
        Ok(TimeGrid {
            step_size,
            start_time,
            max_episode_steps,
        })
    }
}

/// Reading or writing a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Access {
    Get,
    Set,
}

impl Readout {
    /// The slot of a scalar or array element, adding its variable to the readout the first time.
    fn slot(&mut self, element: &Element, role: &str) -> Result<Slot, EnvError> {
        let variable = element.variable;
        match variable.var_type {
            VarType::Boolean if variable.dimensions.is_none() => {
                let index = match self.boolean_names.iter().position(|n| *n == variable.name) {
                    Some(index) => index,
                    None => {
                        self.boolean_names.push(variable.name.clone());
                        self.boolean_vrs.push(variable.value_reference);
                        self.boolean_names.len() - 1
                    }
                };
                Ok(Slot::Boolean(index))
            }
            ref t if t.is_number() => Ok(Slot::Number(self.number_slot(element)?)),
            _ => Err(EnvError::Binding(format!(
                "{role} uses `{}`, {}; only numbers and Boolean scalars can be read",
                element.name,
                kind_of(variable)
            ))),
        }
    }

    /// The number slot of a scalar or array element, adding its variable (all its elements) to
    /// the readout the first time.
    fn number_slot(&mut self, element: &Element) -> Result<usize, EnvError> {
        let variable = element.variable;
        let vr = variable.value_reference;
        if let Some(&(_, first)) = self.first_slots.iter().find(|(v, _)| *v == vr) {
            return Ok(first + element.index);
        }
        let first = self.number_names.len();
        let count = element_count(variable)?;
        self.number_names.extend(element_names(variable, count));
        self.first_slots.push((vr, first));
        let index = group_of(&mut self.groups, &variable.var_type);
        let group = &mut self.groups[index];
        group.vrs.push(vr);
        group.slots.extend(first..first + count);
        Ok(first + element.index)
    }
}

/// The index of the group of `var_type` in `groups`, added if there is none yet.
fn group_of(groups: &mut Vec<Group>, var_type: &VarType) -> usize {
    groups
        .iter()
        .position(|g| g.var_type == *var_type)
        .unwrap_or_else(|| {
            groups.push(Group {
                var_type: var_type.clone(),
                vrs: Vec::new(),
                values: Vec::new(),
                slots: Vec::new(),
            });
            groups.len() - 1
        })
}

/// The number of elements of `variable` (1 for a scalar), or why it cannot be bound.
fn element_count(variable: &Variable) -> Result<usize, EnvError> {
    variable.elements().ok_or_else(|| {
        EnvError::Binding(format!(
            "array `{}` ({}) has a dimension whose size cannot be read from the model description",
            variable.name, variable.type_name
        ))
    })
}

/// `x` for a scalar, `u[0]`, `u[1]`, ... for an array of `count` elements.
fn element_names(variable: &Variable, count: usize) -> Vec<String> {
    match variable.dimensions {
        None => vec![variable.name.clone()],
        Some(_) => (0..count)
            .map(|i| format!("{}[{i}]", variable.name))
            .collect(),
    }
}

/// The scalars `name` stands for: a scalar variable, every element of an array variable in order,
/// or `base[i]`, element i of the array `base` (an FMI 2.0 name such as `x[1]` is taken as it is).
pub(crate) fn elements<'m>(
    model: &'m ModelInfo,
    name: &str,
    role: &str,
) -> Result<Vec<Element<'m>>, EnvError> {
    if let Some(variable) = model.variable(name) {
        let count = element_count(variable)?;
        return Ok(element_names(variable, count)
            .into_iter()
            .enumerate()
            .map(|(index, name)| Element {
                name,
                variable,
                index,
            })
            .collect());
    }
    let Some((base, index)) = split_index(name) else {
        return Err(not_a_variable(model, name, role));
    };
    let variable = model
        .variable(base)
        .ok_or_else(|| not_a_variable(model, name, role))?;
    if variable.dimensions.is_none() {
        return Err(EnvError::Binding(format!(
            "{role} `{name}`: `{base}` is not an array (it is {})",
            kind_of(variable)
        )));
    }
    let count = element_count(variable)?;
    if index >= count {
        return Err(EnvError::Binding(format!(
            "{role} `{name}`: `{base}` ({}) has {count} elements, numbered from 0",
            variable.type_name
        )));
    }
    Ok(vec![Element {
        name: name.to_owned(),
        variable,
        index,
    }])
}

/// The one scalar `name` stands for in a role that takes one (reward, terminated).
fn scalar<'m>(model: &'m ModelInfo, name: &str, role: &str) -> Result<Element<'m>, EnvError> {
    if let Some(array) = model.variable(name).filter(|v| v.dimensions.is_some()) {
        return Err(EnvError::Binding(format!(
            "{role} `{name}` is an array ({}); name one element, e.g. `{name}[0]`",
            array.type_name
        )));
    }
    Ok(elements(model, name, role)?.remove(0))
}

/// `("u", 1)` for `u[1]`.
fn split_index(name: &str) -> Option<(&str, usize)> {
    let (base, index) = name.strip_suffix(']')?.rsplit_once('[')?;
    Some((base, index.trim().parse().ok()?))
}

/// Whether `text` names a variable or an element of one (rather than being an expression).
fn names_a_variable(model: &ModelInfo, text: &str) -> bool {
    model.variable(text).is_some()
        || split_index(text).is_some_and(|(base, _)| model.variable(base).is_some())
}

impl Signal {
    /// A variable name is that variable; anything else is parsed as an evalexpr expression.
    fn resolve(
        model: &ModelInfo,
        readout: &mut Readout,
        text: &str,
        role: &str,
    ) -> Result<Signal, EnvError> {
        if names_a_variable(model, text) {
            let element = scalar(model, text, role)?;
            return Ok(Signal::Variable(readout.slot(&element, role)?));
        }
        let tree = evalexpr::build_operator_tree(text)
            .map_err(|e| EnvError::Binding(format!("{role} expression `{text}`: {e}")))?;
        let mut inputs = Vec::new();
        for identifier in tree.iter_variable_identifiers() {
            if inputs.iter().any(|(name, _)| name == identifier) {
                continue;
            }
            if model.variable(identifier).is_none() {
                return Err(EnvError::Binding(format!(
                    "{role} expression `{text}` uses `{identifier}`, which is not a variable of the FMU"
                )));
            }
            let element = scalar(model, identifier, role)?;
            inputs.push((identifier.to_owned(), readout.slot(&element, role)?));
        }
        Ok(Signal::Expression {
            text: text.to_owned(),
            tree,
            inputs,
        })
    }

    /// The signal's value as a number (Booleans are 0 or 1).
    pub fn number(&self, numbers: &[f64], booleans: &[bool]) -> Result<f64, EnvError> {
        match self {
            Signal::Variable(Slot::Number(i)) => Ok(numbers[*i]),
            Signal::Variable(Slot::Boolean(i)) => Ok(f64::from(u8::from(booleans[*i]))),
            Signal::Expression { text, tree, inputs } => tree
                .eval_number_with_context(&context(inputs, numbers, booleans)?)
                .map_err(|e| EnvError::Binding(format!("reward expression `{text}`: {e}"))),
        }
    }

    /// The signal's value as a Boolean (a Real variable is true when non-zero).
    pub fn boolean(&self, numbers: &[f64], booleans: &[bool]) -> Result<bool, EnvError> {
        match self {
            Signal::Variable(Slot::Number(i)) => Ok(numbers[*i] != 0.0),
            Signal::Variable(Slot::Boolean(i)) => Ok(booleans[*i]),
            Signal::Expression { text, tree, inputs } => tree
                .eval_boolean_with_context(&context(inputs, numbers, booleans)?)
                .map_err(|e| EnvError::Binding(format!("terminated expression `{text}`: {e}"))),
        }
    }

    /// Description for `inspect`.
    pub fn describe(&self, readout: &Readout) -> String {
        match self {
            Signal::Variable(Slot::Number(i)) => {
                format!("variable `{}`", readout.number_names[*i])
            }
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
        vec![0.0; readout.number_names.len()],
        vec![false; readout.boolean_vrs.len()],
    )
}

fn context(
    inputs: &[(String, Slot)],
    numbers: &[f64],
    booleans: &[bool],
) -> Result<HashMapContext, EnvError> {
    let mut context = HashMapContext::new();
    for (name, slot) in inputs {
        let value = match *slot {
            Slot::Number(i) => Value::Float(numbers[i]),
            Slot::Boolean(i) => Value::Boolean(booleans[i]),
        };
        context
            .set_value(name.clone(), value)
            .map_err(|e| EnvError::Binding(format!("`{name}`: {e}")))?;
    }
    Ok(context)
}

fn find<'m>(model: &'m ModelInfo, name: &str, role: &str) -> Result<&'m Variable, EnvError> {
    model
        .variable(name)
        .ok_or_else(|| not_a_variable(model, name, role))
}

fn not_a_variable(model: &ModelInfo, name: &str, role: &str) -> EnvError {
    EnvError::Binding(format!(
        "{role} `{name}` is not a variable of the FMU (model `{}`)",
        model.model_name
    ))
}

/// What actions must be, in the refusals.
const ACTIONS_MUST_BE: &str =
    "actions must be float inputs (Real; FMI 3.0: Float64 or Float32, scalars or array elements)";

/// The actions (the binding's, else every float input) and the inputs they are set through.
fn resolve_actions(
    model: &ModelInfo,
    binding: &Binding,
) -> Result<(Vec<ActionVariable>, Inputs), EnvError> {
    let requested: Vec<ActionBinding> = match &binding.actions {
        Some(actions) => actions.clone(),
        None => model
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Input && v.var_type.is_float())
            .map(|v| ActionBinding::Name(v.name.clone()))
            .collect(),
    };
    if requested.is_empty() {
        return Err(no_actions(model));
    }
    let (mut actions, mut inputs) = (Vec::new(), InputsBuilder::default());
    for action in &requested {
        for element in elements(model, action.name(), "action")? {
            let variable = element.variable;
            if variable.causality != Causality::Input || !variable.var_type.is_float() {
                return Err(EnvError::Binding(format!(
                    "action `{}` is {}; {ACTIONS_MUST_BE}",
                    element.name,
                    kind_of(variable)
                )));
            }
            let range = action_range(action, &element)?;
            inputs.add_target(&element)?;
            actions.push(ActionVariable {
                name: element.name,
                range,
            });
        }
    }
    Ok((actions, inputs.inputs))
}

/// [`Inputs`] being built, one action at a time.
#[derive(Default)]
struct InputsBuilder {
    inputs: Inputs,
    /// Where each input variable's elements start: (value reference, group, first position).
    offsets: Vec<(u32, usize, usize)>,
}

impl InputsBuilder {
    /// Makes `element` the next action's target, adding its variable (every element, at its
    /// start values) the first time; an element listed twice is an error.
    fn add_target(&mut self, element: &Element) -> Result<(), EnvError> {
        let (group, first) = self.offset_of(element.variable)?;
        let target = (group, first + element.index);
        if self.inputs.targets.contains(&target) {
            return Err(EnvError::Binding(format!(
                "action `{}` is listed twice",
                element.name
            )));
        }
        self.inputs.targets.push(target);
        Ok(())
    }

    /// The group of `variable` and the position of its first element there.
    fn offset_of(&mut self, variable: &Variable) -> Result<(usize, usize), EnvError> {
        let vr = variable.value_reference;
        if let Some(&(_, group, first)) = self.offsets.iter().find(|(v, _, _)| *v == vr) {
            return Ok((group, first));
        }
        let group_index = group_of(&mut self.inputs.groups, &variable.var_type);
        let group = &mut self.inputs.groups[group_index];
        let first = group.values.len();
        group.vrs.push(vr);
        group
            .values
            .extend(start_values(variable, element_count(variable)?));
        self.offsets.push((vr, group_index, first));
        Ok((group_index, first))
    }
}

/// The range [-1, 1] maps to for one action: the binding's, else the input's declared min/max.
fn action_range(action: &ActionBinding, element: &Element) -> Result<ActionRange<f64>, EnvError> {
    let variable = element.variable;
    let (min, max) = match action {
        ActionBinding::Name(_) => (None, None),
        ActionBinding::Range { min, max, .. } => (*min, *max),
    };
    let (Some(low), Some(high)) = (min.or(variable.min), max.or(variable.max)) else {
        let name = &element.name;
        let example = format!("actions = [{{ name = \"{name}\", min = .., max = .. }}]");
        return Err(EnvError::Binding(format!(
            "input `{name}` has no declared min/max; give its range in a binding file: {example}"
        )));
    };
    if !(low.is_finite() && high.is_finite() && low < high) {
        return Err(EnvError::Binding(format!(
            "action `{}` has the empty or infinite range [{low}, {high}]",
            element.name
        )));
    }
    Ok(ActionRange { low, high })
}

/// The start values of an input's `count` elements as the model description gives them
/// (space-separated for an array), 0 where it gives none: what an element that is not an action
/// is held at.
fn start_values(variable: &Variable, count: usize) -> Vec<f64> {
    let given: Vec<f64> = variable
        .start
        .as_deref()
        .unwrap_or("")
        .split_whitespace()
        .map(|v| v.parse().unwrap_or(0.0))
        .collect();
    (0..count)
        .map(|i| given.get(i).copied().unwrap_or(0.0))
        .collect()
}

/// Why the defaults found no action: no input at all, or none that can be one.
fn no_actions(model: &ModelInfo) -> EnvError {
    let inputs: Vec<String> = model
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .map(|v| format!("`{}` ({})", v.name, v.type_name))
        .collect();
    EnvError::Binding(if inputs.is_empty() {
        format!(
            "no actions: the FMU (model `{}`) has no inputs, and a controller needs at least one \
             input to drive",
            model.model_name
        )
    } else {
        format!(
            "no actions: none of the FMU's inputs is a float, which an action must be (Real; \
             FMI 3.0: Float64 or Float32); its inputs: {}",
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
    let array = if variable.dimensions.is_some() {
        " array"
    } else {
        ""
    };
    format!(
        "{article} {causality}{array} of type {}",
        variable.type_name
    )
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
