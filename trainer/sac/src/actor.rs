//! The policy π_φ(a|s): an MLP s -> [μ, log σ] followed by the tanh-squashed Gaussian.

use crate::mlp::Activations;
use crate::network::Network;
use crate::squashed_gaussian::{mean_action, SquashedSample};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// The actor network and the buffers of its last sample.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Actor {
    net: Network,
    action_dim: usize,
    #[serde(skip)]
    work: Work,
}

#[derive(Clone, Debug, Default)]
struct Work {
    acts: Activations,
    noise: Vec<f32>,
    sample: SquashedSample,
    head_grad: Vec<f32>,
}

impl Actor {
    /// A network `obs -> hidden.. -> 2 action_dim`.
    pub fn new(
        obs_dim: usize,
        action_dim: usize,
        hidden: &[usize],
        lr: f32,
        rng: &mut impl Rng,
    ) -> Actor {
        let sizes: Vec<usize> = std::iter::once(obs_dim)
            .chain(hidden.iter().copied())
            .chain([2 * action_dim])
            .collect();
        Actor {
            net: Network::new(&sizes, lr, rng),
            action_dim,
            work: Work::default(),
        }
    }

    /// The network (its last layer's first `action_dim` rows are the mean head).
    pub fn network(&self) -> &Network {
        &self.net
    }

    /// Action dimension |A|.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// ã = tanh(μ(s) + σ(s) ε), ε ~ N(0, I) drawn from `rng`, for each of the `batch` rows of `obs`.
    pub fn sample(&mut self, obs: &[f32], batch: usize, rng: &mut impl Rng) -> &SquashedSample {
        let Work {
            acts,
            noise,
            sample,
            ..
        } = &mut self.work;
        noise.clear();
        noise.extend((0..batch * self.action_dim).map(|_| rng.sample::<f32, _>(StandardNormal)));
        self.net.forward(obs, batch, acts);
        sample.draw(acts.output(), noise, self.action_dim);
        sample
    }

    /// The deterministic action tanh(μ(s)) for each row.
    pub fn mean(&mut self, obs: &[f32], batch: usize) -> Vec<f32> {
        self.net.forward(obs, batch, &mut self.work.acts);
        mean_action(self.work.acts.output(), self.action_dim)
    }

    /// One Adam step on the loss whose gradients at the last `sample(obs)` are `action_grad`
    /// (dL/dã, `batch x A`) and `log_prob_grad` (dL/d log π, one per row).
    pub fn step(&mut self, obs: &[f32], action_grad: &[f32], log_prob_grad: &[f32]) {
        let Work {
            acts,
            sample,
            head_grad,
            ..
        } = &mut self.work;
        head_grad.resize(acts.output().len(), 0.0);
        sample.backward(action_grad, log_prob_grad, head_grad);
        self.net.backward_and_step(obs, acts, head_grad);
    }
}
