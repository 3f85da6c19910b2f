//! The entropy temperature α: fixed, or learned by dual gradient descent on log α
//! (Haarnoja et al. 2018b, eq. 18) towards the target entropy H̄ = -|A|.

use crate::adam::Adam;
use crate::config::Alpha;
use serde::{Deserialize, Serialize};

/// α and, when learned, its optimiser.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Temperature {
    /// A constant α.
    Fixed(f32),
    /// α = exp(log α), log α trained by Adam.
    Learned {
        /// log α (a one-element vector, as Adam wants a slice).
        log_alpha: Vec<f32>,
        /// Target entropy H̄.
        target_entropy: f32,
        /// Adam on log α.
        adam: Adam,
    },
}

impl Temperature {
    /// The temperature for `setting`, with |A| = `action_dim`.
    pub fn new(setting: Alpha, initial_alpha: f32, action_dim: usize, lr: f32) -> Temperature {
        match setting {
            Alpha::Fixed(a) => Temperature::Fixed(a),
            Alpha::Auto(_) => Temperature::Learned {
                log_alpha: vec![initial_alpha.ln()],
                target_entropy: -(action_dim as f32),
                adam: Adam::new(1, lr),
            },
        }
    }

    /// The current α.
    pub fn alpha(&self) -> f32 {
        match self {
            Temperature::Fixed(a) => *a,
            Temperature::Learned { log_alpha, .. } => log_alpha[0].exp(),
        }
    }

    /// J(α) = E[-log α (log π(ã|s) + H̄)], so ∂J/∂log α = -E[log π + H̄]: one Adam step on log α.
    /// Returns J, or `None` when α is fixed.
    pub fn update(&mut self, log_probs: &[f32]) -> Option<f32> {
        let Temperature::Learned {
            log_alpha,
            target_entropy,
            adam,
        } = self
        else {
            return None;
        };
        let mean_gap =
            log_probs.iter().map(|lp| lp + *target_entropy).sum::<f32>() / log_probs.len() as f32;
        let loss = -log_alpha[0] * mean_gap;
        adam.step(log_alpha, &[-mean_gap]);
        Some(loss)
    }
}
