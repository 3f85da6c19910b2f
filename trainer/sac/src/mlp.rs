//! A multilayer perceptron (Linear + ReLU hidden layers, a linear output layer) with its
//! backward pass written out, over one flat parameter vector so that Adam, Polyak averaging
//! and checkpoints each are one loop over a slice.
//!
//! Layer `l` maps `x` (`batch x in`) to `y = x W^T + b`, `W` stored row-major `[out][in]`
//! (the policy file's layout), then `relu(y)` on hidden layers.

use crate::matmul::{matmul, Mat, Output};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The shape of a network and where each layer's weight and bias live in the flat parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    sizes: Vec<usize>,
    offsets: Vec<usize>,
}

/// Per-batch buffers of one forward pass (kept for its backward), reused between calls.
#[derive(Clone, Debug, Default)]
pub struct Activations {
    batch: usize,
    /// `outputs[l]`: layer `l`'s output (after ReLU for hidden layers), `batch x sizes[l+1]`.
    outputs: Vec<Vec<f32>>,
    /// `grads[l]`: the loss gradient with respect to `outputs[l]`.
    grads: Vec<Vec<f32>>,
}

impl Activations {
    /// The network's output of the last forward pass, `batch x outputs`.
    pub fn output(&self) -> &[f32] {
        self.outputs.last().expect("forward pass ran")
    }
}

impl Mlp {
    /// A network with layer widths `sizes` (input first, output last).
    pub fn new(sizes: &[usize]) -> Mlp {
        assert!(sizes.len() >= 2, "an MLP needs an input and an output size");
        let mut offsets = vec![0];
        for pair in sizes.windows(2) {
            let last = *offsets.last().unwrap();
            offsets.push(last + pair[0] * pair[1] + pair[1]);
        }
        Mlp {
            sizes: sizes.to_vec(),
            offsets,
        }
    }

    /// Layer widths, input first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// The number of parameters.
    pub fn parameter_count(&self) -> usize {
        *self.offsets.last().unwrap()
    }

    /// The number of layers.
    pub fn layers(&self) -> usize {
        self.sizes.len() - 1
    }

    /// Floating-point operations of one forward pass over `batch` rows (multiply-adds count 2).
    pub fn forward_flops(&self, batch: usize) -> f64 {
        self.sizes
            .windows(2)
            .map(|p| 2.0 * (batch * p[0] * p[1]) as f64)
            .sum()
    }

    /// Layer `l`'s `(weight [out][in], bias [out])` inside `params`.
    pub fn layer<'p>(&self, params: &'p [f32], l: usize) -> (&'p [f32], &'p [f32]) {
        let (inputs, outputs) = (self.sizes[l], self.sizes[l + 1]);
        let w = self.offsets[l];
        let b = w + inputs * outputs;
        (&params[w..b], &params[b..b + outputs])
    }

    fn layer_mut<'p>(&self, params: &'p mut [f32], l: usize) -> (&'p mut [f32], &'p mut [f32]) {
        let (inputs, outputs) = (self.sizes[l], self.sizes[l + 1]);
        let w = self.offsets[l];
        let (weight, rest) = params[w..].split_at_mut(inputs * outputs);
        (weight, &mut rest[..outputs])
    }

    /// PyTorch's default `nn.Linear` initialisation: weights and biases ~ U(-1/sqrt(in), 1/sqrt(in)).
    pub fn init(&self, rng: &mut impl Rng) -> Vec<f32> {
        let mut params = vec![0.0; self.parameter_count()];
        for l in 0..self.layers() {
            let bound = 1.0 / (self.sizes[l] as f32).sqrt();
            let (w, b) = self.layer_mut(&mut params, l);
            for x in w.iter_mut().chain(b.iter_mut()) {
                *x = rng.random_range(-bound..bound);
            }
        }
        params
    }

    /// Forward pass over `input` (`batch x sizes[0]`); the output is `acts.output()`.
    pub fn forward(&self, params: &[f32], input: &[f32], batch: usize, acts: &mut Activations) {
        assert_eq!(
            input.len(),
            batch * self.sizes[0],
            "input is not batch x inputs"
        );
        if acts.batch != batch || acts.outputs.len() != self.layers() {
            acts.batch = batch;
            acts.outputs = self.sizes[1..]
                .iter()
                .map(|&n| vec![0.0; batch * n])
                .collect();
            acts.grads = acts.outputs.clone();
        }
        for l in 0..self.layers() {
            let (inputs, outputs) = (self.sizes[l], self.sizes[l + 1]);
            let (w, b) = self.layer(params, l);
            let (before, after) = acts.outputs.split_at_mut(l);
            let x = if l == 0 { input } else { &before[l - 1] };
            let y = &mut after[0];
            // y = x W^T + 1 b^T, then relu(y) on hidden layers (bias and ReLU in one pass)
            matmul(
                y,
                Output::Overwrite,
                Mat::new(x, batch, inputs),
                Mat::new(w, outputs, inputs).t(),
            );
            let hidden = l + 1 < self.layers();
            for row in y.chunks_exact_mut(outputs) {
                for (v, &b) in row.iter_mut().zip(b) {
                    let z = *v + b;
                    *v = if hidden { z.max(0.0) } else { z };
                }
            }
        }
    }

    /// Backward pass of the last `forward` on `input`, given `output_grad` = dL/d(output).
    ///
    /// With `param_grads`, writes dL/dθ there (overwriting); with `input_grad`, writes dL/d(input).
    /// Either may be skipped: the actor loss needs only the critic's gradient with respect to its
    /// input, so the critic's weight gradients are never formed for it.
    pub fn backward(
        &self,
        params: &[f32],
        input: &[f32],
        acts: &mut Activations,
        output_grad: &[f32],
        mut param_grads: Option<&mut [f32]>,
        input_grad: Option<&mut [f32]>,
    ) {
        let batch = acts.batch;
        let last = self.layers() - 1;
        acts.grads[last].copy_from_slice(output_grad);
        let mut input_grad = input_grad;
        for l in (0..self.layers()).rev() {
            let (inputs, outputs) = (self.sizes[l], self.sizes[l + 1]);
            // dL/dz = dL/dy ⊙ relu'(z), relu'(z) = [y > 0] on hidden layers.
            if l < last {
                let (y, g) = (&acts.outputs[l], &mut acts.grads[l]);
                g.iter_mut()
                    .zip(y)
                    .for_each(|(g, &y)| *g = if y > 0.0 { *g } else { 0.0 });
            }
            let (grads_before, grads_after) = acts.grads.split_at_mut(l);
            let dz = &grads_after[0];
            let x = if l == 0 { input } else { &acts.outputs[l - 1] };
            if let Some(pg) = param_grads.as_deref_mut() {
                let (dw, db) = self.layer_mut(pg, l);
                // dL/dW = dz^T x,  dL/db = Σ_rows dz
                matmul(
                    dw,
                    Output::Overwrite,
                    Mat::new(dz, batch, outputs).t(),
                    Mat::new(x, batch, inputs),
                );
                db.fill(0.0);
                for row in dz.chunks_exact(outputs) {
                    db.iter_mut().zip(row).for_each(|(d, r)| *d += r);
                }
            }
            // dL/dx = dz W
            let (w, _) = self.layer(params, l);
            if l > 0 {
                let dx = &mut grads_before[l - 1];
                matmul(
                    dx,
                    Output::Overwrite,
                    Mat::new(dz, batch, outputs),
                    Mat::new(w, outputs, inputs),
                );
            } else if let Some(dx) = input_grad.as_deref_mut() {
                matmul(
                    dx,
                    Output::Overwrite,
                    Mat::new(dz, batch, outputs),
                    Mat::new(w, outputs, inputs),
                );
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Loss L = Σ c ⊙ output for fixed c, so dL/doutput = c.
    fn loss(mlp: &Mlp, params: &[f32], x: &[f32], batch: usize, c: &[f32]) -> f64 {
        let mut acts = Activations::default();
        mlp.forward(params, x, batch, &mut acts);
        acts.output()
            .iter()
            .zip(c)
            .map(|(o, c)| (o * c) as f64)
            .sum()
    }

    #[test]
    fn backward_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mlp = Mlp::new(&[4, 8, 6, 3]);
        let batch = 5;
        let params = mlp.init(&mut rng);
        let x: Vec<f32> = (0..batch * 4)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let c: Vec<f32> = (0..batch * 3)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let mut acts = Activations::default();
        mlp.forward(&params, &x, batch, &mut acts);
        let mut grads = vec![0.0; mlp.parameter_count()];
        let mut dx = vec![0.0; x.len()];
        mlp.backward(&params, &x, &mut acts, &c, Some(&mut grads), Some(&mut dx));
        let h = 1e-3;
        for i in (0..params.len()).step_by(7) {
            let (mut plus, mut minus) = (params.clone(), params.clone());
            plus[i] += h;
            minus[i] -= h;
            let numeric = (loss(&mlp, &plus, &x, batch, &c) - loss(&mlp, &minus, &x, batch, &c))
                / (2.0 * h as f64);
            assert!(
                (numeric - grads[i] as f64).abs() < 1e-2,
                "param {i}: {numeric} vs {}",
                grads[i]
            );
        }
        for i in 0..x.len() {
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[i] += h;
            minus[i] -= h;
            let numeric = (loss(&mlp, &params, &plus, batch, &c)
                - loss(&mlp, &params, &minus, batch, &c))
                / (2.0 * h as f64);
            assert!((numeric - dx[i] as f64).abs() < 1e-2, "input {i}");
        }
    }
}
