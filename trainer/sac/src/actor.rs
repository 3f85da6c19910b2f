//! The policy π_φ(a|s): an MLP s -> [μ, log σ] followed by the tanh-squashed Gaussian.

use crate::mlp::Activations;
use crate::network::Network;
use crate::squashed_gaussian::{mean_action, SquashedSample};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// The actor network and its acting buffers.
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
    acting: Draw,
    head_grad: Vec<f32>,
}

/// One draw ã ~ π(·|s) for a batch of observations, with all that [`Actor::step`]
/// differentiates: the observations, the network's activations and the head's sample.
/// [`Actor::sample`] fills it and `step` takes it, so a step differentiates the draw it is given.
#[derive(Clone, Debug, Default)]
pub struct Draw {
    obs: Vec<f32>,
    acts: Activations,
    noise: Vec<f32>,
    head: SquashedSample,
}

impl Draw {
    /// ã, `batch x A`.
    pub fn actions(&self) -> &[f32] {
        &self.head.actions
    }

    /// log π(ã|s), one per row.
    pub fn log_prob(&self) -> &[f32] {
        &self.head.log_prob
    }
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

    /// The weight average φ̄ = (1/N) Σ_i φ_i of `actors` (of one shape), summed in f64 in the
    /// given order; the first actor's optimiser state comes along. None for an empty list or
    /// actors of different shapes.
    pub fn averaged(actors: &[Actor]) -> Option<Actor> {
        let first = actors.first()?;
        let shape = |a: &Actor| (a.net.mlp.sizes().to_vec(), a.action_dim);
        if actors.iter().any(|a| shape(a) != shape(first)) {
            return None;
        }
        let mut average = first.clone();
        let n = actors.len() as f64;
        for (i, p) in average.net.params.iter_mut().enumerate() {
            let sum: f64 = actors.iter().map(|a| f64::from(a.net.params[i])).sum();
            *p = (sum / n) as f32;
        }
        Some(average)
    }

    /// ã = tanh(μ(s) + σ(s) ε), ε ~ N(0, I) drawn from `rng`, for each of the `batch` rows of
    /// `obs`, into `draw`.
    pub fn sample(&self, obs: &[f32], batch: usize, rng: &mut impl Rng, draw: &mut Draw) {
        let Draw {
            obs: kept,
            acts,
            noise,
            head,
        } = draw;
        noise.clear();
        noise.extend((0..batch * self.action_dim).map(|_| rng.sample::<f32, _>(StandardNormal)));
        self.net.forward(obs, batch, acts);
        head.draw(acts.output(), noise, self.action_dim);
        kept.clear();
        kept.extend_from_slice(obs);
    }

    /// An action ã ~ π(·|s) for one observation.
    pub fn act(&mut self, obs: &[f32], rng: &mut impl Rng) -> Vec<f32> {
        let mut acting = std::mem::take(&mut self.work.acting);
        self.sample(obs, 1, rng, &mut acting);
        let action = acting.actions().to_vec();
        self.work.acting = acting;
        action
    }

    /// The deterministic action tanh(μ(s)) for each row.
    pub fn mean(&mut self, obs: &[f32], batch: usize) -> Vec<f32> {
        self.net.forward(obs, batch, &mut self.work.acts);
        mean_action(self.work.acts.output(), self.action_dim)
    }

    /// One Adam step on the loss whose gradients at `draw` are `action_grad` (dL/dã, `batch x A`)
    /// and `log_prob_grad` (dL/d log π, one per row).
    pub fn step(&mut self, draw: &mut Draw, action_grad: &[f32], log_prob_grad: &[f32]) {
        let Draw {
            obs, acts, head, ..
        } = draw;
        let head_grad = &mut self.work.head_grad;
        head_grad.resize(acts.output().len(), 0.0);
        head.backward(action_grad, log_prob_grad, head_grad);
        self.net.backward_and_step(obs, acts, head_grad);
    }
}
