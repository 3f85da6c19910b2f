//! Adam (Kingma & Ba 2015) with PyTorch's defaults (β1 0.9, β2 0.999, ε 1e-8), over a flat slice.

use serde::{Deserialize, Serialize};

/// Adam's state for one parameter vector: first and second moments and the step count.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Adam {
    lr: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    t: u32,
}

const BETA1: f32 = 0.9;
const BETA2: f32 = 0.999;
const EPS: f32 = 1e-8;

impl Adam {
    /// Adam for `n` parameters with learning rate `lr`.
    pub fn new(n: usize, lr: f32) -> Adam {
        Adam {
            lr,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// One step: m ← β1 m + (1-β1) g,  v ← β2 v + (1-β2) g²,
    /// θ ← θ - lr m̂ / (sqrt(v̂) + ε) with m̂ = m/(1-β1^t), v̂ = v/(1-β2^t).
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(
            params.len(),
            self.m.len(),
            "Adam built for another parameter count"
        );
        self.t += 1;
        let bias1 = 1.0 - BETA1.powi(self.t as i32);
        let bias2 = 1.0 - BETA2.powi(self.t as i32);
        let step_size = self.lr / bias1;
        let inv_sqrt_bias2 = 1.0 / bias2.sqrt();
        for (((p, &g), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(&mut self.m)
            .zip(&mut self.v)
        {
            *m = BETA1 * *m + (1.0 - BETA1) * g;
            *v = BETA2 * *v + (1.0 - BETA2) * g * g;
            *p -= step_size * *m / (v.sqrt() * inv_sqrt_bias2 + EPS);
        }
    }
}

/// Polyak averaging of a target network: θ̄ ← τ θ + (1 - τ) θ̄.
pub fn polyak(target: &mut [f32], online: &[f32], tau: f32) {
    for (t, &o) in target.iter_mut().zip(online) {
        *t += tau * (o - *t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adam_minimises_a_quadratic() {
        let mut x = vec![3.0f32, -2.0];
        let mut adam = Adam::new(2, 0.1);
        for _ in 0..500 {
            let g: Vec<f32> = x.iter().map(|x| 2.0 * x).collect();
            adam.step(&mut x, &g);
        }
        assert!(x.iter().all(|x| x.abs() < 1e-2), "{x:?}");
    }

    #[test]
    fn first_adam_step_moves_each_parameter_by_lr() {
        let mut x = vec![1.0f32, 1.0];
        Adam::new(2, 0.01).step(&mut x, &[5.0, -0.1]);
        assert!(
            (x[0] - 0.99).abs() < 1e-6 && (x[1] - 1.01).abs() < 1e-6,
            "{x:?}"
        );
    }
}
