//! An ensemble of soft Q-functions Q_k(s, a) (two for clipped double-Q, one for the ablation),
//! with optional Polyak-averaged target copies Q̄_k.

use crate::adam::polyak;
use crate::config::Config;
use crate::matmul::for_each_at_once;
use crate::mlp::Activations;
use crate::network::Network;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Whether the critics keep target copies Q̄_k.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetCopies {
    /// Polyak-averaged copies Q̄_k, for targets that bootstrap from the critics (SAC 2018b).
    Averaged,
    /// None: the targets bootstrap from a value network instead (SAC 2018a).
    Absent,
}

/// The critics, their target copies (empty when the algorithm bootstraps from a value network
/// instead) and reusable buffers.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Critics {
    nets: Vec<Network>,
    targets: Vec<Vec<f32>>,
    obs_dim: usize,
    action_dim: usize,
    #[serde(skip)]
    work: Work,
}

#[derive(Clone, Debug, Default)]
struct Work {
    input: Vec<f32>,
    lanes: Vec<Lane>,
}

/// Which parameters a forward pass uses.
#[derive(Clone, Copy)]
enum Params {
    Online,
    Target,
}

/// One critic's buffers, so that the critics can run at once (`matmul::for_each_at_once`).
#[derive(Clone, Debug, Default)]
struct Lane {
    acts: Activations,
    output_grad: Vec<f32>,
    input_grad: Vec<f32>,
    loss: f32,
}

impl Critics {
    /// `config.critics` critics `[obs ‖ action] -> config.hidden.. -> 1` trained at
    /// `config.learning_rate`, with or without target copies.
    pub fn new(
        config: &Config,
        obs_dim: usize,
        action_dim: usize,
        targets: TargetCopies,
        rng: &mut impl Rng,
    ) -> Critics {
        let (count, lr) = (config.critics, config.learning_rate);
        let sizes: Vec<usize> = std::iter::once(obs_dim + action_dim)
            .chain(config.hidden.iter().copied())
            .chain([1])
            .collect();
        let nets: Vec<Network> = (0..count).map(|_| Network::new(&sizes, lr, rng)).collect();
        let targets = match targets {
            TargetCopies::Averaged => nets.iter().map(|n| n.params.clone()).collect(),
            TargetCopies::Absent => vec![],
        };
        Critics {
            nets,
            targets,
            obs_dim,
            action_dim,
            work: Work::default(),
        }
    }

    /// The online networks.
    pub fn networks(&self) -> &[Network] {
        &self.nets
    }

    /// The target copies' parameters (empty without targets).
    pub fn target_params(&self) -> &[Vec<f32>] {
        &self.targets
    }

    /// Floating-point operations of one forward pass of all critics over `batch` rows.
    pub fn forward_flops(&self, batch: usize) -> f64 {
        self.nets.iter().map(|n| n.mlp.forward_flops(batch)).sum()
    }

    /// Writes the rows `[s ‖ a]` into the shared input buffer.
    fn pack(&mut self, obs: &[f32], actions: &[f32], batch: usize) {
        let (o, a) = (self.obs_dim, self.action_dim);
        let input = &mut self.work.input;
        input.clear();
        for row in 0..batch {
            input.extend_from_slice(&obs[row * o..(row + 1) * o]);
            input.extend_from_slice(&actions[row * a..(row + 1) * a]);
        }
        self.work.lanes.resize_with(self.nets.len(), Lane::default);
    }

    /// Runs every critic, with the online or the target parameters, on the packed input.
    fn forward_all(&mut self, batch: usize, params: Params) {
        let Work { input, lanes } = &mut self.work;
        let (nets, targets, input) = (&self.nets, &self.targets, &*input);
        for_each_at_once(lanes, |k, lane| match params {
            Params::Target => nets[k]
                .mlp
                .forward(&targets[k], input, batch, &mut lane.acts),
            Params::Online => nets[k].forward(input, batch, &mut lane.acts),
        });
    }

    /// Row-wise minimum over the critics of the last forward pass.
    fn min_into(&self, out: &mut Vec<f32>) {
        out.clear();
        out.extend_from_slice(self.work.lanes[0].acts.output());
        for lane in &self.work.lanes[1..] {
            out.iter_mut()
                .zip(lane.acts.output())
                .for_each(|(m, &q)| *m = m.min(q));
        }
    }

    /// min_k Q̄_k(s, a) over the target copies, one value per row.
    pub fn target_min(&mut self, obs: &[f32], actions: &[f32], batch: usize, out: &mut Vec<f32>) {
        assert!(
            !self.targets.is_empty(),
            "these critics have no target copies"
        );
        self.pack(obs, actions, batch);
        self.forward_all(batch, Params::Target);
        self.min_into(out);
    }

    /// min_k Q_k(s, a) over the online critics, one value per row.
    pub fn online_min(&mut self, obs: &[f32], actions: &[f32], batch: usize, out: &mut Vec<f32>) {
        self.pack(obs, actions, batch);
        self.forward_all(batch, Params::Online);
        self.min_into(out);
    }

    /// min_k Q_k(s, a) and its gradient with respect to the actions, ∂ min_k Q_k / ∂a (`batch x A`),
    /// flowing through the critic attaining the minimum in each row. No weight gradients.
    pub fn min_and_action_grad(
        &mut self,
        obs: &[f32],
        actions: &[f32],
        batch: usize,
        q_min: &mut Vec<f32>,
        action_grad: &mut Vec<f32>,
    ) {
        self.online_min(obs, actions, batch, q_min);
        let (o, a) = (self.obs_dim, self.action_dim);
        let Work { input, lanes } = &mut self.work;
        for k in 0..lanes.len() {
            let (before, rest) = lanes.split_at_mut(k);
            let lane = &mut rest[0];
            // each row's gradient goes to the first critic attaining the minimum
            lane.output_grad.clear();
            lane.output_grad.extend((0..batch).map(|row| {
                let first_min = before.iter().all(|l| l.acts.output()[row] != q_min[row]);
                f32::from(lane.acts.output()[row] == q_min[row] && first_min)
            }));
        }
        let (nets, input) = (&self.nets, &*input);
        for_each_at_once(lanes, |k, lane| {
            if lane.output_grad.iter().any(|&g| g != 0.0) {
                lane.input_grad.resize(batch * (o + a), 0.0);
                let Lane {
                    acts,
                    output_grad,
                    input_grad,
                    ..
                } = lane;
                nets[k].input_grad(input, acts, output_grad, input_grad);
            }
        });
        action_grad.clear();
        action_grad.resize(batch * a, 0.0);
        for lane in lanes
            .iter()
            .filter(|l| l.output_grad.iter().any(|&g| g != 0.0))
        {
            for row in 0..batch {
                let from = &lane.input_grad[row * (o + a) + o..(row + 1) * (o + a)];
                action_grad[row * a..(row + 1) * a]
                    .iter_mut()
                    .zip(from)
                    .for_each(|(g, d)| *g += d);
            }
        }
    }

    /// One Adam step on each critic for J_Q = Σ_k ½ mean_b (Q_k(s_b, a_b) - y_b)²; returns J_Q.
    pub fn regress(&mut self, obs: &[f32], actions: &[f32], y: &[f32], batch: usize) -> f32 {
        self.pack(obs, actions, batch);
        self.forward_all(batch, Params::Online);
        let Work { input, lanes } = &mut self.work;
        let input = &*input;
        let mut pairs: Vec<_> = self.nets.iter_mut().zip(lanes.iter_mut()).collect();
        for_each_at_once(&mut pairs, |_, (net, lane)| {
            let Lane {
                acts,
                output_grad,
                loss,
                ..
            } = lane;
            // ∂J/∂Q_k(s_b, a_b) = (Q_k - y_b) / B
            output_grad.clear();
            output_grad.extend(
                acts.output()
                    .iter()
                    .zip(y)
                    .map(|(q, y)| (q - y) / batch as f32),
            );
            let squares = acts
                .output()
                .iter()
                .zip(y)
                .map(|(q, y)| 0.5 * (q - y) * (q - y));
            *loss = squares.sum::<f32>() / batch as f32;
            net.backward_and_step(input, acts, output_grad);
        });
        lanes.iter().fold(0.0, |sum, lane| sum + lane.loss)
    }

    /// Q̄_k ← τ Q_k + (1 - τ) Q̄_k for each critic.
    pub fn update_targets(&mut self, tau: f32) {
        for (target, net) in self.targets.iter_mut().zip(&self.nets) {
            polyak(target, &net.params, tau);
        }
    }
}
