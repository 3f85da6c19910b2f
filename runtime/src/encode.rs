//! The writer (`alloc` feature): an owned description of a policy and its encoding into a file
//! that [`Policy::parse`] accepts. `trainer export` builds a [`PolicyDef`] from the SAC actor.

use alloc::string::{String, ToString};
use alloc::vec::Vec;

use crate::error::LoadError;
use crate::format::{Activation, CHECKSUM, FLAG_NAMES, FLAG_NORMALISATION, FORMAT_VERSION, MAGIC};
use crate::policy::Policy;
use crate::reader::f32_at;

/// One linear layer `y = activation(W x + b)`.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerDef {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// `W`, row-major `[outputs][inputs]` (the layout of a `torch`/candle `Linear` weight).
    pub weights: Vec<f32>,
    /// `b`, `[outputs]`.
    pub bias: Vec<f32>,
    /// Applied after the bias.
    pub activation: Activation,
}

/// Observation normalisation `(obs - mean) / std`.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalisationDef {
    /// One value per observation.
    pub mean: Vec<f32>,
    /// One value per observation, each finite and > 0.
    pub std: Vec<f32>,
}

/// The FMU variable names of the observations and actions.
#[derive(Clone, Debug, PartialEq)]
pub struct NamesDef {
    /// One name per observation.
    pub observations: Vec<String>,
    /// One name per action.
    pub actions: Vec<String>,
}

/// Everything a policy file holds, owned.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyDef {
    /// Linear layers, input first (hidden layers `Relu`, then the mean head; squash with `Tanh`).
    pub layers: Vec<LayerDef>,
    /// FMU input minimum per action (tanh's -1 maps here).
    pub action_low: Vec<f32>,
    /// FMU input maximum per action (tanh's +1 maps here).
    pub action_high: Vec<f32>,
    /// Optional observation normalisation.
    pub normalisation: Option<NormalisationDef>,
    /// Optional observation and action names.
    pub names: Option<NamesDef>,
}

/// Why a [`PolicyDef`] cannot be encoded.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
// The fields are named for what they hold; the display message says how it is wrong.
#[allow(missing_docs)]
pub enum EncodeError {
    /// The policy has no layers.
    #[error("a policy needs at least one layer")]
    NoLayers,
    /// A vector's length does not match the width it belongs to.
    #[error("{what} has {found} values, expected {expected}")]
    Length {
        what: String,
        expected: usize,
        found: usize,
    },
    /// A width, count or name does not fit its field.
    #[error("{what} ({value}) does not fit the file format")]
    TooLarge { what: String, value: usize },
    /// The encoded file would not load (for example a NaN weight or an oversized layer).
    #[error("the policy would not load: {0}")]
    Invalid(#[from] LoadError),
}

impl PolicyDef {
    /// Observation width.
    pub fn observation_size(&self) -> usize {
        self.layers.first().map_or(0, |layer| layer.inputs)
    }

    /// Action width.
    pub fn action_size(&self) -> usize {
        self.layers.last().map_or(0, |layer| layer.outputs)
    }

    /// Encodes the policy file, in the section order of [`crate::format`]; the result is checked
    /// by parsing it, so anything returned here loads.
    pub fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        self.check_shapes()?;
        let mut flags = 0;
        if self.normalisation.is_some() {
            flags |= FLAG_NORMALISATION;
        }
        if self.names.is_some() {
            flags |= FLAG_NAMES;
        }
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&flags.to_le_bytes());
        put_u32(&mut out, "layer count", self.layers.len())?;
        put_u32(&mut out, "observation width", self.observation_size())?;
        for layer in &self.layers {
            put_u32(&mut out, "layer width", layer.outputs)?;
        }
        for layer in &self.layers {
            out.extend_from_slice(&layer.activation.code().to_le_bytes());
        }
        put_f32s(&mut out, &self.action_low);
        put_f32s(&mut out, &self.action_high);
        if let Some(n) = &self.normalisation {
            put_f32s(&mut out, &n.mean);
            put_f32s(&mut out, &n.std);
        }
        for layer in &self.layers {
            put_f32s(&mut out, &layer.weights);
            put_f32s(&mut out, &layer.bias);
        }
        if let Some(names) = &self.names {
            for name in names.observations.iter().chain(&names.actions) {
                let len = u16::try_from(name.len()).map_err(|_| EncodeError::TooLarge {
                    what: alloc::format!("name {name:?}"),
                    value: name.len(),
                })?;
                out.extend_from_slice(&len.to_le_bytes());
                out.extend_from_slice(name.as_bytes());
            }
        }
        let checksum = CHECKSUM.checksum(&out);
        out.extend_from_slice(&checksum.to_le_bytes());
        Policy::parse(&out)?;
        Ok(out)
    }

    /// The owned copy of a parsed policy (`PolicyDef::from_policy(&p).encode()` gives back its bytes).
    pub fn from_policy(policy: &Policy) -> PolicyDef {
        let floats = |values: &[[u8; 4]]| values.iter().map(f32_at).collect::<Vec<f32>>();
        PolicyDef {
            layers: policy
                .layers()
                .map(|layer| LayerDef {
                    inputs: layer.inputs,
                    outputs: layer.outputs,
                    weights: floats(layer.weights),
                    bias: floats(layer.bias),
                    activation: layer.activation,
                })
                .collect(),
            action_low: policy.action_ranges().map(|(low, _)| low).collect(),
            action_high: policy.action_ranges().map(|(_, high)| high).collect(),
            normalisation: policy.normalisation().map(|n| NormalisationDef {
                mean: floats(n.mean),
                std: floats(n.std),
            }),
            names: policy.observation_names().map(|observations| NamesDef {
                observations: observations.map(str::to_string).collect(),
                actions: policy
                    .action_names()
                    .into_iter()
                    .flatten()
                    .map(str::to_string)
                    .collect(),
            }),
        }
    }

    /// Every vector has the length its widths demand.
    fn check_shapes(&self) -> Result<(), EncodeError> {
        if self.layers.is_empty() {
            return Err(EncodeError::NoLayers);
        }
        let mut previous_outputs = self.observation_size();
        for (l, layer) in self.layers.iter().enumerate() {
            expect_len(
                alloc::format!("layer {l} inputs"),
                previous_outputs,
                layer.inputs,
            )?;
            expect_len(
                alloc::format!("layer {l} weights"),
                layer.inputs * layer.outputs,
                layer.weights.len(),
            )?;
            expect_len(
                alloc::format!("layer {l} bias"),
                layer.outputs,
                layer.bias.len(),
            )?;
            previous_outputs = layer.outputs;
        }
        let (observations, actions) = (self.observation_size(), self.action_size());
        expect_len("action_low".to_string(), actions, self.action_low.len())?;
        expect_len("action_high".to_string(), actions, self.action_high.len())?;
        if let Some(n) = &self.normalisation {
            expect_len("normalisation mean".to_string(), observations, n.mean.len())?;
            expect_len("normalisation std".to_string(), observations, n.std.len())?;
        }
        if let Some(names) = &self.names {
            expect_len(
                "observation names".to_string(),
                observations,
                names.observations.len(),
            )?;
            expect_len("action names".to_string(), actions, names.actions.len())?;
        }
        Ok(())
    }
}

fn expect_len(what: String, expected: usize, found: usize) -> Result<(), EncodeError> {
    if expected == found {
        Ok(())
    } else {
        Err(EncodeError::Length {
            what,
            expected,
            found,
        })
    }
}

fn put_u32(out: &mut Vec<u8>, what: &str, value: usize) -> Result<(), EncodeError> {
    let value32 = u32::try_from(value).map_err(|_| EncodeError::TooLarge {
        what: what.to_string(),
        value,
    })?;
    out.extend_from_slice(&value32.to_le_bytes());
    Ok(())
}

fn put_f32s(out: &mut Vec<u8>, values: &[f32]) {
    for value in values {
        out.extend_from_slice(&value.to_le_bytes());
    }
}
