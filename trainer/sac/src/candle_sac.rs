//! The same SAC update written with candle-nn, as a candle user would (tensors, autograd,
//! `AdamW` with no weight decay, i.e. Adam): the independent oracle of the gradient check
//! (in f64, on this crate's parameters) and the anchor of `trainer bench` and
//! `cargo bench -p sac --features candle` (in f32, Table 1 settings).

use crate::bench::process_cpu_seconds;
use crate::replay::{Batch, ReplayBuffer};
use crate::squashed_gaussian::{LOG_STD_MAX, LOG_STD_MIN};
use candle_core::{DType, Device, Result, Tensor, Var};
use candle_nn::{Linear, Module, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// An MLP of `Linear` layers with ReLU between them.
pub struct Mlp(pub Vec<Linear>);

impl Mlp {
    /// Layers `sizes[0] -> … -> sizes[last]` created in `vb` (PyTorch's init, as candle-nn does).
    pub fn new(sizes: &[usize], vb: VarBuilder) -> Result<Mlp> {
        let layers = sizes.windows(2).enumerate();
        let layers = layers.map(|(l, p)| candle_nn::linear(p[0], p[1], vb.pp(l.to_string())));
        Ok(Mlp(layers.collect::<Result<_>>()?))
    }

    /// relu(… relu(x W₀ᵀ + b₀) …) W_Lᵀ + b_L.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = x.clone();
        for (l, layer) in self.0.iter().enumerate() {
            h = layer.forward(&h)?;
            if l + 1 < self.0.len() {
                h = h.relu()?;
            }
        }
        Ok(h)
    }
}

/// (ã, log π(ã|s)) of the tanh-squashed Gaussian head `[μ, log σ]` for noise ε (`batch x A`).
pub fn squashed(head: &Tensor, noise: &Tensor) -> Result<(Tensor, Tensor)> {
    let action_dim = noise.dim(1)?;
    let mean = head.narrow(1, 0, action_dim)?;
    let log_std = head
        .narrow(1, action_dim, action_dim)?
        .clamp(LOG_STD_MIN as f64, LOG_STD_MAX as f64)?;
    let u = (mean + log_std.exp()?.mul(noise)?)?;
    // log N(u; μ, σ) - log(1 - tanh²u), the latter as 2 (log 2 - u - softplus(-2u))
    let softplus = u.affine(-2.0, 0.0)?.exp()?.affine(1.0, 1.0)?.log()?;
    let log_one_minus_tanh2 = ((u.affine(-1.0, std::f64::consts::LN_2)? - softplus)? * 2.0)?;
    let half_log_2pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
    let gaussian = (noise.sqr()?.affine(-0.5, -half_log_2pi)? - log_std)?;
    let log_prob = (gaussian - log_one_minus_tanh2)?.sum_keepdim(1)?;
    Ok((u.tanh()?, log_prob))
}

/// Row-wise min over the critics of Q(s, a).
pub fn min_q(critics: &[Mlp], obs: &Tensor, actions: &Tensor) -> Result<Tensor> {
    let input = Tensor::cat(&[obs, actions], 1)?;
    let mut q = critics[0].forward(&input)?;
    for c in &critics[1..] {
        q = q.minimum(&c.forward(&input)?)?;
    }
    Ok(q)
}

/// A minibatch as tensors of `dtype`: (s, a, r, s', d), the last three `batch x 1`.
pub struct Tensors {
    /// s, `batch x obs`.
    pub obs: Tensor,
    /// a, `batch x A`.
    pub actions: Tensor,
    /// r.
    pub rewards: Tensor,
    /// s', `batch x obs`.
    pub next_obs: Tensor,
    /// d: 1 where s' is terminal.
    pub terminated: Tensor,
}

impl Tensors {
    /// The tensors of `batch`.
    pub fn of(batch: &Batch, dtype: DType) -> Result<Tensors> {
        let b = batch.size;
        let t = |v: &[f32]| Tensor::from_slice(v, (b, v.len() / b), &Device::Cpu)?.to_dtype(dtype);
        Ok(Tensors {
            obs: t(&batch.obs)?,
            actions: t(&batch.actions)?,
            rewards: t(&batch.rewards)?,
            next_obs: t(&batch.next_obs)?,
            terminated: t(&batch.terminated)?,
        })
    }
}

/// J_Q = Σ_k ½ mean (Q_k(s, a) - y)², y = r + γ (1 - d)(min_k Q̄_k(s', ã') - α log π(ã'|s'))
/// with ã' drawn with `noise` and y held constant.
pub fn critic_loss(
    actor: &Mlp,
    critics: &[Mlp],
    targets: &[Mlp],
    alpha: f64,
    gamma: f64,
    b: &Tensors,
    noise: &Tensor,
) -> Result<Tensor> {
    let (next_actions, next_log_prob) = squashed(&actor.forward(&b.next_obs)?, noise)?;
    let soft_value =
        (min_q(targets, &b.next_obs, &next_actions)? - next_log_prob.affine(alpha, 0.0)?)?;
    let bootstrap = b.terminated.affine(-gamma, gamma)?;
    let y = (&b.rewards + (bootstrap * soft_value)?)?.detach();
    let input = Tensor::cat(&[&b.obs, &b.actions], 1)?;
    let mut loss = Tensor::zeros((), b.obs.dtype(), &Device::Cpu)?;
    for c in critics {
        loss = (loss
            + (c.forward(&input)? - &y)?
                .sqr()?
                .mean_all()?
                .affine(0.5, 0.0)?)?;
    }
    Ok(loss)
}

/// (J_π = mean(α log π(ã|s) - min_k Q_k(s, ã)), log π(ã|s)) with ã drawn with `noise`.
pub fn actor_loss(
    actor: &Mlp,
    critics: &[Mlp],
    alpha: f64,
    obs: &Tensor,
    noise: &Tensor,
) -> Result<(Tensor, Tensor)> {
    let (actions, log_prob) = squashed(&actor.forward(obs)?, noise)?;
    let loss = (log_prob.affine(alpha, 0.0)? - min_q(critics, obs, &actions)?)?.mean_all()?;
    Ok((loss, log_prob))
}

/// J(α) = mean(-log α (log π + H̄)), log π held constant.
pub fn temperature_loss(
    log_alpha: &Tensor,
    log_prob: &Tensor,
    target_entropy: f64,
) -> Result<Tensor> {
    let gap = log_prob.detach().affine(1.0, target_entropy)?.mean_all()?;
    (log_alpha * gap)?.neg()
}

/// SAC in candle-nn (f32): actor, twin critics and their targets, learned α, one Adam each.
pub struct CandleSac {
    actor: Mlp,
    critics: Vec<Mlp>,
    targets: Vec<Mlp>,
    log_alpha: Var,
    optimizers: [candle_nn::AdamW; 3],
    critic_vars: Vec<Var>,
    target_vars: Vec<Var>,
    action_dim: usize,
}

impl CandleSac {
    /// Table 1 networks (hidden 2 x 256) for the given dimensions.
    pub fn new(obs_dim: usize, action_dim: usize, hidden: &[usize], lr: f64) -> Result<CandleSac> {
        let sizes = |input: usize, output: usize| [&[input][..], hidden, &[output]].concat();
        let (actor_map, critic_map, target_map) = (VarMap::new(), VarMap::new(), VarMap::new());
        let vb = |map: &VarMap| VarBuilder::from_varmap(map, DType::F32, &Device::Cpu);
        let actor = Mlp::new(&sizes(obs_dim, 2 * action_dim), vb(&actor_map))?;
        let critic_sizes = sizes(obs_dim + action_dim, 1);
        let critics = (0..2).map(|k| Mlp::new(&critic_sizes, vb(&critic_map).pp(k.to_string())));
        let critics = critics.collect::<Result<Vec<_>>>()?;
        let targets = (0..2).map(|k| Mlp::new(&critic_sizes, vb(&target_map).pp(k.to_string())));
        let targets = targets.collect::<Result<Vec<_>>>()?;
        let (critic_vars, target_vars) = (sorted(&critic_map), sorted(&target_map));
        for (t, c) in target_vars.iter().zip(&critic_vars) {
            t.set(c.as_tensor())?;
        }
        let log_alpha = Var::new(0f32, &Device::Cpu)?;
        let adam = |vars: Vec<Var>| {
            let params = ParamsAdamW {
                lr,
                weight_decay: 0.0,
                ..ParamsAdamW::default()
            };
            candle_nn::AdamW::new(vars, params)
        };
        let optimizers = [
            adam(actor_map.all_vars())?,
            adam(critic_vars.clone())?,
            adam(vec![log_alpha.clone()])?,
        ];
        Ok(CandleSac {
            actor,
            critics,
            targets,
            log_alpha,
            optimizers,
            critic_vars,
            target_vars,
            action_dim,
        })
    }

    /// One gradient step on every network (the order of `Sac::update`), then Polyak averaging.
    pub fn update(&mut self, batch: &Batch) -> Result<()> {
        let b = Tensors::of(batch, DType::F32)?;
        let alpha = self.log_alpha.as_tensor().exp()?.to_scalar::<f32>()? as f64;
        let noise = || Tensor::randn(0f32, 1.0, (batch.size, self.action_dim), &Device::Cpu);
        let loss = critic_loss(
            &self.actor,
            &self.critics,
            &self.targets,
            alpha,
            0.99,
            &b,
            &noise()?,
        )?;
        self.optimizers[1].backward_step(&loss)?;
        let (loss, log_prob) = actor_loss(&self.actor, &self.critics, alpha, &b.obs, &noise()?)?;
        self.optimizers[0].backward_step(&loss)?;
        let loss = temperature_loss(
            self.log_alpha.as_tensor(),
            &log_prob,
            -(self.action_dim as f64),
        )?;
        self.optimizers[2].backward_step(&loss)?;
        for (t, c) in self.target_vars.iter().zip(&self.critic_vars) {
            t.set(&((t.as_tensor() * 0.995)? + (c.as_tensor() * 0.005)?)?)?;
        }
        Ok(())
    }
}

/// A VarMap's variables in name order (the critic and target maps then pair up).
fn sorted(map: &VarMap) -> Vec<Var> {
    let data = map.data().lock().expect("varmap lock");
    let mut named: Vec<_> = data.iter().map(|(n, v)| (n.clone(), v.clone())).collect();
    named.sort_by(|a, b| a.0.cmp(&b.0));
    named.into_iter().map(|(_, v)| v).collect()
}

/// Updates per wall second and per CPU-second of `CandleSac` (Table 1 settings) on random
/// transitions, minibatch sampling and tensor creation included; candle picks its own threads.
pub fn update_throughput(obs_dim: usize, action_dim: usize, updates: usize) -> Result<(f64, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let buffer = ReplayBuffer::random(10_000, obs_dim, action_dim, &mut rng);
    let mut sac = CandleSac::new(obs_dim, action_dim, &[256, 256], 3e-4)?;
    let mut batch = Batch::default();
    let mut run = |n: usize, rng: &mut ChaCha8Rng| -> Result<()> {
        for _ in 0..n {
            buffer.sample(256, rng, &mut batch);
            sac.update(&batch)?;
        }
        Ok(())
    };
    run(updates.div_ceil(10), &mut rng)?;
    let (start, cpu) = (Instant::now(), process_cpu_seconds());
    run(updates, &mut rng)?;
    let n = updates as f64;
    Ok((
        n / start.elapsed().as_secs_f64(),
        n / (process_cpu_seconds() - cpu),
    ))
}
