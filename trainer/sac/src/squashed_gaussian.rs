//! The tanh-squashed Gaussian policy head (SAC paper, appendix C).
//!
//! The actor network outputs, per row, `[μ (A values), log σ (A values)]`. An action is
//! `a = tanh(u)`, `u = μ + σ ε`, `ε ~ N(0, I)` (the reparameterisation trick), with log-density
//! `log π(a|s) = Σ_i [ log N(u_i; μ_i, σ_i) - log(1 - tanh²(u_i)) ]` (eq. 21), where
//! `log(1 - tanh²u) = 2 (log 2 - u - softplus(-2u))` keeps it finite for large |u|.

/// log σ is clamped to [-20, 2], as in the SAC authors' code and Stable-Baselines3 (whose
/// numbers we compare with): σ ∈ [2e-9, 7.4]. The gradient through a clamped value is zero.
pub const LOG_STD_MIN: f32 = -20.0;
/// Upper log σ bound, see [`LOG_STD_MIN`].
pub const LOG_STD_MAX: f32 = 2.0;

const HALF_LOG_2PI: f32 = 0.918_938_5;
const LN_2: f32 = std::f32::consts::LN_2;

/// A batch of actions drawn from the head, with what the backward pass needs.
#[derive(Clone, Debug, Default)]
pub struct SquashedSample {
    /// a = tanh(u), `batch x A`.
    pub actions: Vec<f32>,
    /// log π(a|s), one per row.
    pub log_prob: Vec<f32>,
    noise: Vec<f32>,
    std: Vec<f32>,
    clamped: Vec<bool>,
}

fn softplus(x: f32) -> f32 {
    if x > 20.0 {
        x
    } else {
        x.exp().ln_1p()
    }
}

impl SquashedSample {
    /// Draws `a = tanh(μ + σ ε)` for each row of `head` (`batch x 2A`) with the given `noise` ε.
    pub fn draw(&mut self, head: &[f32], noise: &[f32], action_dim: usize) {
        let batch = head.len() / (2 * action_dim);
        assert_eq!(noise.len(), batch * action_dim, "noise is not batch x A");
        let n = batch * action_dim;
        self.actions.resize(n, 0.0);
        self.std.resize(n, 0.0);
        self.clamped.resize(n, false);
        self.log_prob.resize(batch, 0.0);
        self.noise.clear();
        self.noise.extend_from_slice(noise);
        for row in 0..batch {
            let (mean, log_std) =
                head[row * 2 * action_dim..(row + 1) * 2 * action_dim].split_at(action_dim);
            let mut log_prob = 0.0;
            for i in 0..action_dim {
                let k = row * action_dim + i;
                let clamped = log_std[i].clamp(LOG_STD_MIN, LOG_STD_MAX);
                self.clamped[k] = clamped != log_std[i];
                let std = clamped.exp();
                let eps = noise[k];
                let u = mean[i] + std * eps;
                // log N(u; μ, σ) = -ε²/2 - log σ - log(2π)/2 ; minus log(1 - tanh²u)
                log_prob += -0.5 * eps * eps
                    - clamped
                    - HALF_LOG_2PI
                    - 2.0 * (LN_2 - u - softplus(-2.0 * u));
                self.actions[k] = u.tanh();
                self.std[k] = std;
            }
            self.log_prob[row] = log_prob;
        }
    }

    /// dL/d(head) for a loss L with `action_grad` = dL/da (`batch x A`) and `log_prob_grad` =
    /// dL/d log π (one per row), both at fixed ε:
    /// dL/du = dL/da (1 - a²) + dL/dlogπ · 2a   (d/du -log(1 - tanh²u) = 2 tanh u),
    /// dL/dμ = dL/du,  dL/dlog σ = dL/du · σ ε - dL/dlogπ.
    pub fn backward(&self, action_grad: &[f32], log_prob_grad: &[f32], head_grad: &mut [f32]) {
        let action_dim = self.actions.len() / self.log_prob.len();
        for (row, &dlogp) in log_prob_grad.iter().enumerate() {
            let (dmean, dlog_std) = head_grad[row * 2 * action_dim..(row + 1) * 2 * action_dim]
                .split_at_mut(action_dim);
            for i in 0..action_dim {
                let k = row * action_dim + i;
                let a = self.actions[k];
                let du = action_grad[k] * (1.0 - a * a) + dlogp * 2.0 * a;
                dmean[i] = du;
                dlog_std[i] = if self.clamped[k] {
                    0.0
                } else {
                    du * self.std[k] * self.noise[k] - dlogp
                };
            }
        }
    }
}

/// The deterministic action tanh(μ) of each row of `head` (`batch x 2A`).
pub fn mean_action(head: &[f32], action_dim: usize) -> Vec<f32> {
    head.chunks_exact(2 * action_dim)
        .flat_map(|row| row[..action_dim].iter().map(|m| m.tanh()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_prob_matches_the_change_of_variables_formula() {
        let head = [0.3f32, -1.2, -0.5, 0.4]; // μ = (0.3, -1.2), log σ = (-0.5, 0.4)
        let noise = [0.7f32, -0.2];
        let mut s = SquashedSample::default();
        s.draw(&head, &noise, 2);
        let mut expected = 0.0f64;
        for i in 0..2 {
            let (mu, ls, e) = (head[i] as f64, head[2 + i] as f64, noise[i] as f64);
            let u = mu + ls.exp() * e;
            let normal = -0.5 * e * e - ls - 0.5 * (2.0 * std::f64::consts::PI).ln();
            expected += normal - (1.0 - u.tanh().powi(2)).ln();
            assert!((s.actions[i] as f64 - u.tanh()).abs() < 1e-6);
        }
        assert!(
            (s.log_prob[0] as f64 - expected).abs() < 1e-4,
            "{} vs {expected}",
            s.log_prob[0]
        );
    }

    #[test]
    fn backward_matches_finite_differences() {
        let head = [0.3f32, -1.2, -0.5, 0.4];
        let noise = [0.7f32, -0.2];
        let (ca, cl) = ([0.9f32, -0.4], 0.6f32);
        let loss = |h: &[f32]| {
            let mut s = SquashedSample::default();
            s.draw(h, &noise, 2);
            (s.actions[0] * ca[0] + s.actions[1] * ca[1] + s.log_prob[0] * cl) as f64
        };
        let mut s = SquashedSample::default();
        s.draw(&head, &noise, 2);
        let mut grad = [0.0f32; 4];
        s.backward(&ca, &[cl], &mut grad);
        for i in 0..4 {
            let (mut p, mut m) = (head, head);
            p[i] += 1e-3;
            m[i] -= 1e-3;
            let numeric = (loss(&p) - loss(&m)) / 2e-3;
            assert!(
                (numeric - grad[i] as f64).abs() < 1e-2,
                "{i}: {numeric} vs {}",
                grad[i]
            );
        }
    }
}
