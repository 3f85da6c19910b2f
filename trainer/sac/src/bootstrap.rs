//! The soft Bellman target's discount and the schedule of the target networks it bootstraps
//! from (Q̄_k or V̄), the same in both SAC variants.

use crate::config::Config;
use crate::replay::Batch;
use serde::{Deserialize, Serialize};

/// γ, τ, and the update count that says when the targets move.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bootstrap {
    gamma: f32,
    tau: f32,
    target_update_interval: u64,
    updates: u64,
}

impl Bootstrap {
    /// γ, τ and the interval of `config`, no update done.
    pub fn new(config: &Config) -> Bootstrap {
        Bootstrap {
            gamma: config.gamma,
            tau: config.tau,
            target_update_interval: config.target_update_interval,
            updates: 0,
        }
    }

    /// y_i = r_i + γ (1 - d_i) v_i for each row of `batch`, v_i the value of s'_i: bootstraps
    /// unless s' is terminal.
    pub fn targets(&self, batch: &Batch, next_value: impl Fn(usize) -> f32, y: &mut Vec<f32>) {
        y.clear();
        y.extend(
            (0..batch.size).map(|i| {
                batch.rewards[i] + self.gamma * (1.0 - batch.terminated[i]) * next_value(i)
            }),
        );
    }

    /// Counts an update; `Some(τ)` every `target_update_interval` updates, when the targets
    /// move: θ̄ ← τ θ + (1 - τ) θ̄.
    pub fn count_update(&mut self) -> Option<f32> {
        self.updates += 1;
        self.updates
            .is_multiple_of(self.target_update_interval)
            .then_some(self.tau)
    }
}
