//! A trainable network: an [`Mlp`] shape, its parameters, their gradient and Adam state.

use crate::adam::Adam;
use crate::mlp::{Activations, Mlp};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Parameters, gradient buffer and optimiser of one network.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Network {
    /// The shape.
    pub mlp: Mlp,
    /// The flat parameter vector (layer by layer: weight `[out][in]`, then bias).
    pub params: Vec<f32>,
    adam: Adam,
    #[serde(skip)]
    grads: Vec<f32>,
}

impl Network {
    /// A freshly initialised network of layer widths `sizes`, trained by Adam with rate `lr`.
    pub fn new(sizes: &[usize], lr: f32, rng: &mut impl Rng) -> Network {
        let mlp = Mlp::new(sizes);
        let params = mlp.init(rng);
        let n = params.len();
        Network {
            mlp,
            params,
            adam: Adam::new(n, lr),
            grads: vec![0.0; n],
        }
    }

    /// Forward pass with the current parameters.
    pub fn forward(&self, input: &[f32], batch: usize, acts: &mut Activations) {
        self.mlp.forward(&self.params, input, batch, acts);
    }

    /// Backpropagates `output_grad` from the last forward on `input` and takes one Adam step.
    pub fn backward_and_step(
        &mut self,
        input: &[f32],
        acts: &mut Activations,
        output_grad: &[f32],
    ) {
        self.grads.resize(self.params.len(), 0.0);
        self.mlp.backward(
            &self.params,
            input,
            acts,
            output_grad,
            Some(&mut self.grads),
            None,
        );
        self.adam.step(&mut self.params, &self.grads);
    }

    /// The gradient the last `backward_and_step` fed to Adam.
    pub fn gradient(&self) -> &[f32] {
        &self.grads
    }

    /// dL/d(input) only, from the last forward on `input`: no weight gradients are formed.
    pub fn input_grad(
        &self,
        input: &[f32],
        acts: &mut Activations,
        output_grad: &[f32],
        input_grad: &mut [f32],
    ) {
        self.mlp.backward(
            &self.params,
            input,
            acts,
            output_grad,
            None,
            Some(input_grad),
        );
    }
}
