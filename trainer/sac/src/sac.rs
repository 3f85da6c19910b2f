//! SAC with a learned temperature and twin target Q-networks (Haarnoja et al. 2018b,
//! "Soft Actor-Critic Algorithms and Applications"): the default algorithm.

use crate::actor::Actor;
use crate::agent::Losses;
use crate::config::Config;
use crate::critics::{Critics, TargetCopies};
use crate::replay::Batch;
use crate::temperature::Temperature;
use rand::Rng;
use serde::{Deserialize, Serialize};

#[cfg(test)]
mod gradient_check;

/// Actor, critics with target copies, temperature, and the update count.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sac {
    /// π_φ.
    pub actor: Actor,
    critics: Critics,
    temperature: Temperature,
    gamma: f32,
    tau: f32,
    target_update_interval: u64,
    updates: u64,
    #[serde(skip)]
    work: Work,
}

#[derive(Clone, Debug, Default)]
struct Work {
    q: Vec<f32>,
    y: Vec<f32>,
    action_grad: Vec<f32>,
    log_prob_grad: Vec<f32>,
}

impl Sac {
    /// Fresh networks for the given dimensions.
    pub fn new(config: &Config, obs_dim: usize, action_dim: usize, rng: &mut impl Rng) -> Sac {
        let lr = config.learning_rate;
        Sac {
            actor: Actor::new(obs_dim, action_dim, &config.hidden, lr, rng),
            critics: Critics::new(
                config.critics,
                obs_dim,
                action_dim,
                &config.hidden,
                lr,
                TargetCopies::Averaged,
                rng,
            ),
            temperature: Temperature::new(config.alpha, config.initial_alpha, action_dim, lr),
            gamma: config.gamma,
            tau: config.tau,
            target_update_interval: config.target_update_interval,
            updates: 0,
            work: Work::default(),
        }
    }

    /// Q_k and their target copies Q̄_k.
    pub fn critics(&self) -> &Critics {
        &self.critics
    }

    /// α.
    pub fn temperature(&self) -> &Temperature {
        &self.temperature
    }

    /// Floating-point operations of one update with minibatch `batch` (see `update`).
    pub fn update_flops(&self, batch: usize) -> f64 {
        let actor = self.actor.network().mlp.forward_flops(batch);
        let critics = self.critics.forward_flops(batch);
        // actor: 2 forwards, 1 backward (≈ 2 forwards); critics: target, regress (+ backward with
        // weight gradients ≈ 2), actor-loss forward and input-only backward (≈ 1)
        4.0 * actor + 6.0 * critics
    }

    /// One gradient step on every network from a minibatch.
    pub fn update(&mut self, batch: &Batch, rng: &mut impl Rng) -> Losses {
        let b = batch.size;
        let alpha = self.temperature.alpha();
        let Work {
            q,
            y,
            action_grad,
            log_prob_grad,
        } = &mut self.work;

        // Soft Bellman target with clipped double-Q, bootstrapping unless s' is terminal:
        // y = r + γ (1 - d) (min_k Q̄_k(s', ã') - α log π(ã'|s')),  ã' ~ π(·|s')
        let next = self.actor.sample(&batch.next_obs, b, rng);
        self.critics
            .target_min(&batch.next_obs, &next.actions, b, q);
        y.clear();
        y.extend((0..b).map(|i| {
            let soft_value = q[i] - alpha * next.log_prob[i];
            batch.rewards[i] + self.gamma * (1.0 - batch.terminated[i]) * soft_value
        }));

        // Critic loss: J_Q = Σ_k ½ E[(Q_k(s, a) - y)²]
        let critic_loss = self.critics.regress(&batch.obs, &batch.actions, y, b);

        // Policy loss (reparameterised): J_π = E[α log π(ã|s) - min_k Q_k(s, ã)],
        // ã = tanh(μ(s) + σ(s) ε); the critics only pass ∂Q/∂ã back, no weight gradients.
        let sample = self.actor.sample(&batch.obs, b, rng);
        self.critics
            .min_and_action_grad(&batch.obs, &sample.actions, b, q, action_grad);
        let log_probs = sample.log_prob.clone();
        let actor_loss = (0..b).map(|i| alpha * log_probs[i] - q[i]).sum::<f32>() / b as f32;
        // ∂J_π/∂ã = -∂min Q/∂ã / B,  ∂J_π/∂log π = α / B
        action_grad.iter_mut().for_each(|g| *g = -*g / b as f32);
        log_prob_grad.clear();
        log_prob_grad.resize(b, alpha / b as f32);
        self.actor.step(&batch.obs, action_grad, log_prob_grad);

        // Temperature loss: J(α) = E[-log α (log π(ã|s) + H̄)]
        let temperature_loss = self.temperature.update(&log_probs);

        // Targets: Q̄_k ← τ Q_k + (1 - τ) Q̄_k every `target_update_interval` updates
        self.updates += 1;
        if self.updates.is_multiple_of(self.target_update_interval) {
            self.critics.update_targets(self.tau);
        }
        Losses {
            critic: critic_loss,
            actor: actor_loss,
            value: None,
            temperature: temperature_loss,
            alpha: self.temperature.alpha(),
            entropy: -log_probs.iter().sum::<f32>() / b as f32,
        }
    }
}
