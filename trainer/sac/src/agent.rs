//! The learner: one of the SAC variants behind one interface.

use crate::actor::Actor;
use crate::config::{Algorithm, Config};
use crate::replay::Batch;
use crate::sac::Sac;
use crate::sac2018::Sac2018;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// What one update measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Losses {
    /// J_Q, summed over the critics.
    pub critic: f32,
    /// J_π.
    pub actor: f32,
    /// J_V (SAC 2018 only).
    pub value: Option<f32>,
    /// J(α) (learned temperature only).
    pub temperature: Option<f32>,
    /// α after the update.
    pub alpha: f32,
    /// Entropy estimate -E[log π(ã|s)] over the minibatch.
    pub entropy: f32,
}

/// How the learner acts in the environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Acting {
    /// ã ~ π(·|s): SAC's exploration.
    Sampled,
    /// tanh(μ(s)): the non-stochastic ablation.
    Mean,
}

/// A SAC variant with its networks and optimisers.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Agent {
    /// Learned temperature, twin target Q.
    Sac(Sac),
    /// Value network, fixed temperature.
    Sac2018(Sac2018),
}

impl Agent {
    /// Fresh networks for `config.algorithm`.
    pub fn new(config: &Config, obs_dim: usize, action_dim: usize, rng: &mut impl Rng) -> Agent {
        match config.algorithm {
            Algorithm::Sac => Agent::Sac(Sac::new(config, obs_dim, action_dim, rng)),
            Algorithm::Sac2018 => Agent::Sac2018(Sac2018::new(config, obs_dim, action_dim, rng)),
        }
    }

    /// The policy.
    pub fn actor(&self) -> &Actor {
        match self {
            Agent::Sac(a) => &a.actor,
            Agent::Sac2018(a) => &a.actor,
        }
    }

    fn actor_mut(&mut self) -> &mut Actor {
        match self {
            Agent::Sac(a) => &mut a.actor,
            Agent::Sac2018(a) => &mut a.actor,
        }
    }

    /// An action for one observation, sampled from π(·|s) or the mean tanh(μ(s)).
    pub fn act(&mut self, obs: &[f32], acting: Acting, rng: &mut impl Rng) -> Vec<f32> {
        let actor = self.actor_mut();
        match acting {
            Acting::Sampled => actor.act(obs, rng),
            Acting::Mean => actor.mean(obs, 1),
        }
    }

    /// One gradient step on every network, with subnormals flushed to zero (see `denormals`).
    pub fn update(&mut self, batch: &Batch, rng: &mut impl Rng) -> Losses {
        let _flush = crate::denormals::FlushToZero::enable();
        match self {
            Agent::Sac(a) => a.update(batch, rng),
            Agent::Sac2018(a) => a.update(batch, rng),
        }
    }
}
