//! The same actor as a candle CPU forward pass: the reference for the tolerance test and the bench.

use candle_core::{Device, Tensor};
use policy_runtime::{Activation, PolicyDef};

/// One candle `Linear` (`x W^T + b`) and its activation.
struct CandleLayer {
    weight_t: Tensor,
    bias: Tensor,
    activation: Activation,
}

/// The actor's mean path in candle: linear layers, activations, then the affine action map.
pub struct CandleActor {
    layers: Vec<CandleLayer>,
    normalisation: Option<(Tensor, Tensor)>,
    action_mid: Tensor,
    action_half: Tensor,
}

impl CandleActor {
    /// Uploads the definition's parameters to candle's CPU device.
    pub fn new(def: &PolicyDef) -> CandleActor {
        let cpu = Device::Cpu;
        let vector = |v: &[f32]| Tensor::from_slice(v, (1, v.len()), &cpu).unwrap();
        let layers = def
            .layers
            .iter()
            .map(|l| CandleLayer {
                weight_t: Tensor::from_slice(&l.weights, (l.outputs, l.inputs), &cpu)
                    .unwrap()
                    .t()
                    .unwrap()
                    .contiguous()
                    .unwrap(),
                bias: vector(&l.bias),
                activation: l.activation,
            })
            .collect();
        let halves = |f: fn(f32, f32) -> f32| -> Vec<f32> {
            def.action_low
                .iter()
                .zip(&def.action_high)
                .map(|(&lo, &hi)| f(0.5 * lo, 0.5 * hi))
                .collect()
        };
        CandleActor {
            layers,
            normalisation: def
                .normalisation
                .as_ref()
                .map(|n| (vector(&n.mean), vector(&n.std))),
            action_mid: vector(&halves(|lo, hi| hi + lo)),
            action_half: vector(&halves(|lo, hi| hi - lo)),
        }
    }

    /// The action for one observation (a `[1, n]` row through every layer).
    pub fn act(&self, observation: &[f32]) -> Vec<f32> {
        let mut x = Tensor::from_slice(observation, (1, observation.len()), &Device::Cpu).unwrap();
        if let Some((mean, std)) = &self.normalisation {
            x = x.sub(mean).unwrap().div(std).unwrap();
        }
        for layer in &self.layers {
            x = x.matmul(&layer.weight_t).unwrap().add(&layer.bias).unwrap();
            x = match layer.activation {
                Activation::Identity => x,
                Activation::Relu => x.relu().unwrap(),
                Activation::Tanh => x.tanh().unwrap(),
            };
        }
        let action = self
            .action_mid
            .add(&x.mul(&self.action_half).unwrap())
            .unwrap();
        action.flatten_all().unwrap().to_vec1().unwrap()
    }
}
