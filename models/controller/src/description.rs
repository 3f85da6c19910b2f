//! The controller FMU's variables, generated from its policy file: one input per observation,
//! one output per action, each named after the plant variable the policy was trained on.

use fmi2_export::{Causality, ModelDescription, Variability, Variable, VariableKind};
use policy_runtime::Policy;

/// The controller FMU's modelIdentifier: the library's name in `binaries/<platform>/`.
pub const MODEL_IDENTIFIER: &str = "policy_controller";

/// Control steps in the DefaultExperiment (the length of a Hopper episode).
pub const DEFAULT_EXPERIMENT_STEPS: f64 = 1000.0;

/// The description of the controller for `policy` (whose file is `bytes`) sampled every
/// `sample_period` seconds. The policy file's size and CRC-32 are part of the description, so
/// the GUID (a hash of the XML) changes with every byte of the policy.
pub fn describe(
    policy: &Policy,
    bytes: &[u8],
    sample_period: f64,
    strings: &mut Strings,
) -> Result<ModelDescription, String> {
    let (observations, actions) = named_variables(policy)?;
    let mut variables = Vec::with_capacity(observations.len() + actions.len());
    for (index, name) in observations.into_iter().enumerate() {
        let description =
            format!("Observation {index} of the policy: connect the plant's output '{name}' here");
        variables.push(observation_input(
            strings.keep(name),
            strings.keep(description),
        ));
    }
    for (index, (name, (low, high))) in actions.into_iter().zip(policy.action_ranges()).enumerate()
    {
        let description = format!(
            "Action {index} of the policy, in the plant's units [{low}, {high}]: connect it to the plant's input '{name}'"
        );
        variables.push(action_output(
            strings.keep(name),
            strings.keep(description),
            low,
            high,
        ));
    }
    let crc = bytes.len().checked_sub(4).map_or(0, |at| {
        u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
    });
    let description = format!(
        "Deterministic policy (policy-runtime): {} observations in, {} actions out, sampled every {sample_period} s; \
         each fmi2DoStep that reaches a sample instant computes the actions from the inputs held at the start of the step. \
         Policy file: {} bytes, CRC-32 {crc:#010x}.",
        policy.observation_size(),
        policy.action_size(),
        bytes.len()
    );
    Ok(ModelDescription {
        model_name: "policy controller",
        model_identifier: MODEL_IDENTIFIER,
        description: strings.keep(description),
        version: env!("CARGO_PKG_VERSION"),
        control_step: sample_period,
        default_stop_time: DEFAULT_EXPERIMENT_STEPS * sample_period,
        can_get_and_set_state: true,
        variables,
    })
}

/// Checks that the policy file names its variables, each non-empty and unique.
pub fn check_names(policy: &Policy) -> Result<(), String> {
    named_variables(policy).map(|_| ())
}

/// The observation and action names of the policy file, checked non-empty and unique.
fn named_variables(policy: &Policy) -> Result<(Vec<String>, Vec<String>), String> {
    let (Some(observations), Some(actions)) = (policy.observation_names(), policy.action_names())
    else {
        return Err(
            "the policy file has no variable names (it was exported with --no-names); \
                    the controller FMU names its inputs and outputs after the plant's variables"
                .into(),
        );
    };
    let observations: Vec<String> = observations.map(str::to_owned).collect();
    let actions: Vec<String> = actions.map(str::to_owned).collect();
    let all: Vec<&String> = observations.iter().chain(&actions).collect();
    if let Some(index) = all.iter().position(|name| name.is_empty()) {
        return Err(format!("variable name {index} of the policy file is empty"));
    }
    for (i, name) in all.iter().enumerate() {
        if let Some(j) = all[..i].iter().position(|other| other == name) {
            return Err(format!(
                "the policy file names two variables '{name}' ({} and {}); FMI variable names must be unique",
                role(j, observations.len()),
                role(i, observations.len())
            ));
        }
    }
    Ok((observations, actions))
}

/// "observation i" or "action j" for index `k` of the names section.
fn role(k: usize, observations: usize) -> String {
    match k.checked_sub(observations) {
        None => format!("observation {k}"),
        Some(j) => format!("action {j}"),
    }
}

/// An input without a declared range (observations are whatever the plant outputs).
fn observation_input(name: &'static str, description: &'static str) -> Variable {
    Variable {
        name,
        description,
        causality: Causality::Input,
        variability: Variability::Continuous,
        kind: VariableKind::Real {
            start: 0.0,
            min: None,
            max: None,
            unit: None,
        },
    }
}

/// An output in the action's range; discrete: it changes only at sample instants.
fn action_output(name: &'static str, description: &'static str, low: f32, high: f32) -> Variable {
    Variable {
        name,
        description,
        causality: Causality::Output,
        variability: Variability::Discrete,
        kind: VariableKind::Real {
            start: 0.0,
            min: Some(f64::from(low)),
            max: Some(f64::from(high)),
            unit: None,
        },
    }
}

/// Owns the text of a generated description, whose `&'static str` fields point into it.
#[derive(Default)]
pub struct Strings(Vec<Box<str>>);

impl Strings {
    /// Keeps `text` and returns it as the description's field type.
    fn keep(&mut self, text: String) -> &'static str {
        let text = text.into_boxed_str();
        // SAFETY: the characters live on the heap and do not move while the box is in `self`;
        // whoever holds `self` must drop the description first (`Loaded` keeps them together).
        let view: &'static str = unsafe { &*(&*text as *const str) };
        self.0.push(text);
        view
    }
}
