//! The controller FMU's variables, generated from its policy file: one input per observation,
//! one output per action, each named after the plant variable the policy was trained on.

use fmi2_export::{ModelDescription, Variable};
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
        // Without a declared range: observations are whatever the plant outputs.
        variables.push(Variable::real_input(
            strings.keep(name),
            strings.keep(description),
        ));
    }
    for (index, (name, (low, high))) in actions.into_iter().zip(policy.action_ranges()).enumerate()
    {
        let description = format!(
            "Action {index} of the policy, in the plant's units [{low}, {high}]: connect it to the plant's input '{name}'"
        );
        // Discrete: the actions change only at sample instants.
        let action = Variable::real_output(strings.keep(name), strings.keep(description));
        variables.push(action.discrete().range(f64::from(low), f64::from(high)));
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

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2_export::{Causality, VariableKind};
    use policy_runtime::{Activation, LayerDef, NamesDef, PolicyDef};

    /// A one-layer policy 2 -> 1 with `weight`, named as given.
    fn policy(observations: &[&str], action: &str, weight: f32) -> Vec<u8> {
        let layer = LayerDef {
            inputs: 2,
            outputs: 1,
            weights: vec![weight, 0.5],
            bias: vec![0.0],
            activation: Activation::Tanh,
        };
        let names = NamesDef {
            observations: observations.iter().map(|s| s.to_string()).collect(),
            actions: vec![action.to_string()],
        };
        let def = PolicyDef {
            layers: vec![layer],
            action_low: vec![-2.0],
            action_high: vec![2.0],
            normalisation: None,
            names: Some(names),
        };
        def.encode().unwrap()
    }

    fn description(bytes: &[u8]) -> Result<ModelDescription, String> {
        let policy = Policy::parse(bytes).unwrap();
        // the test's strings live until the end of the process
        describe(&policy, bytes, 0.05, Box::leak(Box::default()))
    }

    #[test]
    fn inputs_are_observations_and_outputs_actions_in_their_range() {
        let d = description(&policy(&["x", "v"], "u", 1.0)).unwrap();
        let shape: Vec<_> = d.variables.iter().map(|v| (v.name, v.causality)).collect();
        use Causality::{Input, Output};
        assert_eq!(shape, [("x", Input), ("v", Input), ("u", Output)]);
        assert!(matches!(
            d.variables[2].kind,
            VariableKind::Real {
                min: Some(-2.0),
                max: Some(2.0),
                ..
            }
        ));
        assert_eq!((d.control_step, d.default_stop_time), (0.05, 50.0));
    }

    #[test]
    fn the_guid_changes_with_one_weight() {
        let a = description(&policy(&["x", "v"], "u", 1.0)).unwrap();
        let b = description(&policy(&["x", "v"], "u", 1.0 + f32::EPSILON)).unwrap();
        assert_eq!(a.variables, b.variables);
        assert_ne!(a.guid(), b.guid());
    }

    #[test]
    fn names_must_be_unique_and_non_empty() {
        let twice = description(&policy(&["x", "u"], "u", 1.0)).unwrap_err();
        assert!(
            twice.contains("two variables 'u' (observation 1 and action 0)"),
            "{twice}"
        );
        let empty = description(&policy(&["x", ""], "u", 1.0)).unwrap_err();
        assert!(
            empty.contains("variable name 1 of the policy file is empty"),
            "{empty}"
        );
    }
}
