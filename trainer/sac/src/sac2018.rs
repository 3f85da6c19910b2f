//! SAC as first published (Haarnoja et al. 2018a, "Soft Actor-Critic: Off-Policy Maximum
//! Entropy Deep Reinforcement Learning with a Stochastic Actor") and as in the report: a state
//! value network V_ψ with a Polyak-averaged target V_ψ̄, twin Q with the minimum, fixed α.

use crate::actor::Actor;
use crate::adam::polyak;
use crate::agent::Losses;
use crate::bootstrap::Bootstrap;
use crate::config::{Alpha, Config};
use crate::critics::{Critics, TargetCopies};
use crate::mlp::Activations;
use crate::network::Network;
use crate::policy_loss::PolicyLoss;
use crate::replay::Batch;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Actor, critics (no target copies), value network and its target, α, γ and the target schedule.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Sac2018 {
    /// π_φ.
    pub actor: Actor,
    critics: Critics,
    value: Network,
    value_target: Vec<f32>,
    alpha: f32,
    bootstrap: Bootstrap,
    #[serde(skip)]
    work: Work,
}

#[derive(Clone, Debug, Default)]
struct Work {
    value_acts: Activations,
    y: Vec<f32>,
    value_grad: Vec<f32>,
    policy: PolicyLoss,
}

impl Sac2018 {
    /// Fresh networks for the given dimensions.
    pub fn new(config: &Config, obs_dim: usize, action_dim: usize, rng: &mut impl Rng) -> Sac2018 {
        let lr = config.learning_rate;
        let Alpha::Fixed(alpha) = config.alpha else {
            panic!("sac2018 needs a fixed alpha (Config::validate)")
        };
        let value_sizes: Vec<usize> = std::iter::once(obs_dim)
            .chain(config.hidden.iter().copied())
            .chain([1])
            .collect();
        let value = Network::new(&value_sizes, lr, rng);
        Sac2018 {
            actor: Actor::new(obs_dim, action_dim, &config.hidden, lr, rng),
            critics: Critics::new(config, obs_dim, action_dim, TargetCopies::Absent, rng),
            value_target: value.params.clone(),
            value,
            alpha,
            bootstrap: Bootstrap::new(config),
            work: Work::default(),
        }
    }

    /// Q_k (no target copies).
    pub fn critics(&self) -> &Critics {
        &self.critics
    }

    /// V_ψ (its target V_ψ̄ starts as a copy of it).
    pub fn value(&self) -> &Network {
        &self.value
    }

    /// One gradient step on every network from a minibatch.
    pub fn update(&mut self, batch: &Batch, rng: &mut impl Rng) -> Losses {
        let (b, alpha) = (batch.size, self.alpha);
        let Work {
            value_acts,
            y,
            value_grad,
            policy,
        } = &mut self.work;

        // ã ~ π(·|s) reparameterised, and min_k Q_k(s, ã) with its gradient in ã (no weight gradients)
        policy.evaluate(&self.actor, &mut self.critics, &batch.obs, b, rng);

        // Value loss (eq. 5): J_V = ½ E[(V_ψ(s) - (min_k Q_k(s, ã) - α log π(ã|s)))²]
        let (q, log_probs) = (policy.q(), policy.log_prob());
        self.value.forward(&batch.obs, b, value_acts);
        value_grad.clear();
        let mut value_loss = 0.0;
        for (i, v) in value_acts.output().iter().enumerate() {
            let residual = v - (q[i] - alpha * log_probs[i]);
            value_loss += 0.5 * residual * residual / b as f32;
            value_grad.push(residual / b as f32);
        }
        self.value
            .backward_and_step(&batch.obs, value_acts, value_grad);

        // Critic loss (eqs. 7-8): J_Q = Σ_k ½ E[(Q_k(s, a) - y)²],  y = r + γ (1 - d) V_ψ̄(s')
        self.value
            .mlp
            .forward(&self.value_target, &batch.next_obs, b, value_acts);
        let next_value = value_acts.output();
        self.bootstrap.targets(batch, |i| next_value[i], y);
        let critic_loss = self.critics.regress(&batch.obs, &batch.actions, y, b);

        // Policy loss (eq. 12, reparameterised): J_π = E[α log π(ã|s) - min_k Q_k(s, ã)], with
        // the critics before their step
        let actor_loss = policy.step(&mut self.actor, alpha);

        // Target value network: ψ̄ ← τ ψ + (1 - τ) ψ̄
        if let Some(tau) = self.bootstrap.count_update() {
            polyak(&mut self.value_target, &self.value.params, tau);
        }
        Losses {
            critic: critic_loss,
            actor: actor_loss,
            value: Some(value_loss),
            temperature: None,
            alpha,
            entropy: policy.entropy(),
        }
    }
}
