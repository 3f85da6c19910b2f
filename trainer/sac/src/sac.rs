//! SAC with a learned temperature and twin target Q-networks (Haarnoja et al. 2018b,
//! "Soft Actor-Critic Algorithms and Applications"): the default algorithm.

use crate::actor::{Actor, Draw};
use crate::agent::Losses;
use crate::bootstrap::Bootstrap;
use crate::config::Config;
use crate::critics::{Critics, TargetCopies};
use crate::policy_loss::PolicyLoss;
use crate::replay::Batch;
use crate::temperature::Temperature;
use rand::Rng;
use serde::{Deserialize, Serialize};

#[cfg(test)]
mod gradient_check;

/// Actor, critics with target copies, temperature, γ and the target schedule.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sac {
    /// π_φ.
    pub actor: Actor,
    critics: Critics,
    temperature: Temperature,
    bootstrap: Bootstrap,
    #[serde(skip)]
    work: Work,
}

#[derive(Clone, Debug, Default)]
struct Work {
    next: Draw,
    next_q: Vec<f32>,
    y: Vec<f32>,
    policy: PolicyLoss,
}

impl Sac {
    /// Fresh networks for the given dimensions.
    pub fn new(config: &Config, obs_dim: usize, action_dim: usize, rng: &mut impl Rng) -> Sac {
        let lr = config.learning_rate;
        Sac {
            actor: Actor::new(obs_dim, action_dim, &config.hidden, lr, rng),
            critics: Critics::new(config, obs_dim, action_dim, TargetCopies::Averaged, rng),
            temperature: Temperature::new(config.alpha, config.initial_alpha, action_dim, lr),
            bootstrap: Bootstrap::new(config),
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
        let (b, alpha) = (batch.size, self.temperature.alpha());
        let Work {
            next,
            next_q,
            y,
            policy,
        } = &mut self.work;

        // Soft Bellman target with clipped double-Q, bootstrapping unless s' is terminal:
        // y = r + γ (1 - d) (min_k Q̄_k(s', ã') - α log π(ã'|s')),  ã' ~ π(·|s')
        self.actor.sample(&batch.next_obs, b, rng, next);
        self.critics
            .target_min(&batch.next_obs, next.actions(), b, next_q);
        let next_log_prob = next.log_prob();
        let soft_value = |i: usize| next_q[i] - alpha * next_log_prob[i];
        self.bootstrap.targets(batch, soft_value, y);

        // Critic loss: J_Q = Σ_k ½ E[(Q_k(s, a) - y)²]
        let critic_loss = self.critics.regress(&batch.obs, &batch.actions, y, b);

        // Policy loss (reparameterised): J_π = E[α log π(ã|s) - min_k Q_k(s, ã)],
        // ã = tanh(μ(s) + σ(s) ε); the critics only pass ∂Q/∂ã back, no weight gradients.
        policy.evaluate(&self.actor, &mut self.critics, &batch.obs, b, rng);
        let actor_loss = policy.step(&mut self.actor, alpha);

        // Temperature loss: J(α) = E[-log α (log π(ã|s) + H̄)]
        let temperature_loss = self.temperature.update(policy.log_prob());

        // Targets: Q̄_k ← τ Q_k + (1 - τ) Q̄_k every `target_update_interval` updates
        if let Some(tau) = self.bootstrap.count_update() {
            self.critics.update_targets(tau);
        }
        Losses {
            critic: critic_loss,
            actor: actor_loss,
            value: None,
            temperature: temperature_loss,
            alpha: self.temperature.alpha(),
            entropy: policy.entropy(),
        }
    }
}
