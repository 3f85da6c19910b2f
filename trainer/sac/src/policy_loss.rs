//! The policy loss of both SAC variants, reparameterised (Haarnoja et al. 2018a, eq. 12):
//! J_π = E[α log π(ã|s) - min_k Q_k(s, ã)],  ã = tanh(μ(s) + σ(s) ε),
//! where the critics only pass ∂Q/∂ã back (no critic weight gradients are formed).

use crate::actor::{Actor, Draw};
use crate::critics::Critics;
use rand::Rng;

/// The draw ã ~ π(·|s) of one update, min_k Q_k(s, ã) and the gradients, reused between updates.
#[derive(Clone, Debug, Default)]
pub struct PolicyLoss {
    draw: Draw,
    q: Vec<f32>,
    action_grad: Vec<f32>,
    log_prob_grad: Vec<f32>,
}

impl PolicyLoss {
    /// Draws ã ~ π(·|s) for the `batch` rows of `obs` from `rng`, and evaluates min_k Q_k(s, ã)
    /// with its gradient in ã (through the critic attaining the minimum in each row).
    pub fn evaluate(
        &mut self,
        actor: &Actor,
        critics: &mut Critics,
        obs: &[f32],
        batch: usize,
        rng: &mut impl Rng,
    ) {
        actor.sample(obs, batch, rng, &mut self.draw);
        let actions = self.draw.actions();
        critics.min_and_action_grad(obs, actions, batch, &mut self.q, &mut self.action_grad);
    }

    /// min_k Q_k(s, ã), one per row.
    pub fn q(&self) -> &[f32] {
        &self.q
    }

    /// log π(ã|s), one per row.
    pub fn log_prob(&self) -> &[f32] {
        self.draw.log_prob()
    }

    /// The entropy estimate -E[log π(ã|s)] over the batch.
    pub fn entropy(&self) -> f32 {
        let log_probs = self.log_prob();
        -log_probs.iter().sum::<f32>() / log_probs.len() as f32
    }

    /// One Adam step of `actor` on J_π at temperature `alpha`; returns J_π.
    pub fn step(&mut self, actor: &mut Actor, alpha: f32) -> f32 {
        let (b, q, log_probs) = (self.q.len(), &self.q, self.draw.log_prob());
        let loss = (0..b).map(|i| alpha * log_probs[i] - q[i]).sum::<f32>() / b as f32;
        // ∂J_π/∂ã = -∂min Q/∂ã / B,  ∂J_π/∂log π = α / B
        self.action_grad
            .iter_mut()
            .for_each(|g| *g = -*g / b as f32);
        self.log_prob_grad.clear();
        self.log_prob_grad.resize(b, alpha / b as f32);
        actor.step(&mut self.draw, &self.action_grad, &self.log_prob_grad);
        loss
    }
}
