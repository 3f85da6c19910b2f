//! One full SAC update checked against candle's autograd: the same losses written as candle
//! tensor expressions in f64, differentiated by candle, compared with the gradients our
//! hand-written backward passes fed to Adam (critics, actor) and with ∂J(α)/∂log α, for every
//! product mode this machine runs, on small random networks.

use super::Sac;
use crate::candle_sac::{self, actor_loss, critic_loss, temperature_loss, Tensors};
use crate::config::{Config, Matmul};
use crate::matmul::use_kernel;
use crate::mlp::Mlp;
use crate::network::Network;
use crate::replay::Batch;
use crate::temperature::Temperature;
use candle_core::{DType, Device, Result, Tensor, Var};
use candle_nn::Linear;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const OBS: usize = 5;
const ACT: usize = 2;
const BATCH: usize = 32;
const HIDDEN: usize = 64;

/// This crate's MLP parameters as candle variables (W `[out][in]`, b per layer) and the candle
/// network made of them.
struct Layers {
    vars: Vec<Var>,
    net: candle_sac::Mlp,
}

impl Layers {
    fn new(mlp: &Mlp, params: &[f32]) -> Result<Layers> {
        let sizes = mlp.sizes();
        let (mut vars, mut linears) = (vec![], vec![]);
        for l in 0..mlp.layers() {
            let (w, b) = mlp.layer(params, l);
            let w = Var::from_tensor(&f64_tensor(w, (sizes[l + 1], sizes[l]))?)?;
            let b = Var::from_tensor(&f64_tensor(b, sizes[l + 1])?)?;
            linears.push(Linear::new(
                w.as_tensor().clone(),
                Some(b.as_tensor().clone()),
            ));
            vars.extend([w, b]);
        }
        Ok(Layers {
            vars,
            net: candle_sac::Mlp(linears),
        })
    }

    /// dL/dθ in our flat layout.
    fn gradient(&self, grads: &candle_core::backprop::GradStore) -> Result<Vec<f64>> {
        let mut flat = vec![];
        for v in &self.vars {
            let g = grads.get(v.as_tensor()).expect("parameter in the graph");
            flat.extend(g.flatten_all()?.to_vec1::<f64>()?);
        }
        Ok(flat)
    }
}

fn f64_tensor<S: Into<candle_core::Shape>>(values: &[f32], shape: S) -> Result<Tensor> {
    Tensor::from_slice(values, shape, &Device::Cpu)?.to_dtype(DType::F64)
}

/// A random minibatch and the noise the update will draw from `rng` (in its order).
fn batch(rng: &mut ChaCha8Rng) -> Batch {
    let mut v = |n: usize| {
        (0..n)
            .map(|_| rng.random_range(-1.0f32..1.0))
            .collect::<Vec<_>>()
    };
    Batch {
        size: BATCH,
        obs: v(BATCH * OBS),
        actions: v(BATCH * ACT),
        rewards: v(BATCH),
        next_obs: v(BATCH * OBS),
        terminated: (0..BATCH).map(|i| f32::from(i % 5 == 0)).collect(),
    }
}

/// |g - reference| / |reference| (Euclidean norms).
fn relative_error(g: &[f32], reference: &[f64]) -> f64 {
    assert_eq!(g.len(), reference.len());
    let diff: f64 = g
        .iter()
        .zip(reference)
        .map(|(&a, &b)| (a as f64 - b).powi(2))
        .sum();
    let norm: f64 = reference.iter().map(|b| b * b).sum();
    (diff / norm).sqrt()
}

/// Candle copies of the critics `nets` with the parameters `params` (theirs, or their targets').
fn critic_layers<'p>(
    nets: &[Network],
    params: impl IntoIterator<Item = &'p [f32]>,
) -> Result<Vec<Layers>> {
    nets.iter()
        .zip(params)
        .map(|(n, p)| Layers::new(&n.mlp, p))
        .collect()
}

fn online_critics(sac: &Sac) -> Result<Vec<Layers>> {
    let nets = sac.critics.networks();
    critic_layers(nets, nets.iter().map(|n| n.params.as_slice()))
}

fn target_critics(sac: &Sac) -> Result<Vec<Layers>> {
    let targets = sac.critics.target_params().iter().map(Vec::as_slice);
    critic_layers(sac.critics.networks(), targets)
}

fn mlps(layers: &[Layers]) -> Vec<candle_sac::Mlp> {
    layers
        .iter()
        .map(|l| candle_sac::Mlp(l.net.0.clone()))
        .collect()
}

/// dJ_Q/dθ_k for each critic of `before`, from candle's J_Q with targets from `actor` on s'.
fn critic_gradients(
    before: &Sac,
    actor: &Layers,
    gamma: f64,
    tensors: &Tensors,
    next_noise: &Tensor,
) -> Result<Vec<Vec<f64>>> {
    let critics = online_critics(before)?;
    let targets = mlps(&target_critics(before)?);
    let alpha = before.temperature.alpha() as f64;
    let loss = critic_loss(
        &actor.net,
        &mlps(&critics),
        &targets,
        alpha,
        gamma,
        tensors,
        next_noise,
    )?;
    let grads = loss.backward()?;
    critics.iter().map(|c| c.gradient(&grads)).collect()
}

/// ∂J(α)/∂log α at `temperature`'s log α for the sample's log-probabilities `log_prob`.
fn log_alpha_gradient(temperature: &Temperature, log_prob: &Tensor) -> Result<f64> {
    let Temperature::Learned {
        log_alpha,
        target_entropy,
        ..
    } = temperature
    else {
        panic!("the check runs with a learned temperature");
    };
    let log_alpha = Var::new(log_alpha[0] as f64, &Device::Cpu)?;
    let loss = temperature_loss(log_alpha.as_tensor(), log_prob, *target_entropy as f64)?;
    let grads = loss.backward()?;
    grads
        .get(log_alpha.as_tensor())
        .expect("log α in the graph")
        .to_scalar::<f64>()
}

/// The gradients candle finds for (critics, actor, log α), from the states before the update
/// (`before`) and the critics after their step (`after`, which the actor loss sees).
fn candle_gradients(
    before: &Sac,
    after: &Sac,
    batch: &Batch,
    gamma: f32,
    noise: [&[f32]; 2],
) -> Result<(Vec<Vec<f64>>, Vec<f64>, f64)> {
    let tensors = Tensors::of(batch, DType::F64)?;
    let (next_noise, noise) = (
        f64_tensor(noise[0], (BATCH, ACT))?,
        f64_tensor(noise[1], (BATCH, ACT))?,
    );
    let actor = Layers::new(&before.actor.network().mlp, &before.actor.network().params)?;
    let critic_grads = critic_gradients(before, &actor, gamma as f64, &tensors, &next_noise)?;
    let critics_after = mlps(&online_critics(after)?);
    let alpha = before.temperature.alpha() as f64;
    let (loss, log_prob) = actor_loss(&actor.net, &critics_after, alpha, &tensors.obs, &noise)?;
    let actor_grad = actor.gradient(&loss.backward()?)?;
    let log_alpha_grad = log_alpha_gradient(&before.temperature, &log_prob)?;
    Ok((critic_grads, actor_grad, log_alpha_grad))
}

/// Tolerance of a mode's normwise relative gradient error: a gradient here passes through at
/// most L = 12 products in sequence (actor forward 3, critic forward 3, critic input backward 3,
/// actor backward 3), each with a normwise relative error of at most its unit bound ε_p times
/// the conditioning of the product (|A||B| / |AB|, taken as κ = 10 for these random networks;
/// a margin, not fitted), so ≤ κ L ε_p: ε_p = γ_65 (f32, k ≤ 64 here), 4·2^-16 + γ_193
/// (bf16x3), 2^-7 + γ_65 (bf16).
fn tolerance(matmul: Matmul) -> f64 {
    let gamma = |n: f64| n * 2f64.powi(-24) / (1.0 - n * 2f64.powi(-24));
    let unit = match matmul {
        Matmul::Bf16 => 2f64.powi(-7) + gamma(65.0),
        Matmul::Bf16x3 => 4.0 * 2f64.powi(-16) + gamma(193.0),
        Matmul::F32 | Matmul::Auto => gamma(65.0),
    };
    10.0 * 12.0 * unit
}

#[test]
fn one_update_has_the_gradients_of_candles_autograd_in_every_mode() {
    let mut modes = vec![Matmul::F32];
    match Matmul::Bf16.kernel() {
        Ok(_) => modes.extend([Matmul::Bf16x3, Matmul::Bf16]),
        Err(e) => eprintln!("bf16 and bf16x3 not checked: {e}"),
    }
    for matmul in modes {
        let config = Config {
            hidden: vec![HIDDEN, HIDDEN],
            initial_alpha: 0.5, // log α ≠ 0, so ∂J/∂log α = J / log α can be read off J
            ..Config::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut sac = Sac::new(&config, OBS, ACT, &mut rng);
        let batch = batch(&mut rng);
        let before = sac.clone();
        // the update draws ε for s' first, then for s
        let mut noise_rng = rng.clone();
        let mut draw = || {
            (0..BATCH * ACT)
                .map(|_| noise_rng.sample::<f32, _>(StandardNormal))
                .collect::<Vec<_>>()
        };
        let noise = [draw(), draw()];
        let losses = {
            let _products = use_kernel(matmul.kernel().unwrap());
            sac.update(&batch, &mut rng)
        };
        let (critic_grads, actor_grad, log_alpha_grad) =
            candle_gradients(&before, &sac, &batch, config.gamma, [&noise[0], &noise[1]]).unwrap();
        let tolerance = tolerance(matmul);
        for (k, (net, reference)) in sac.critics.networks().iter().zip(&critic_grads).enumerate() {
            let e = relative_error(net.gradient(), reference);
            eprintln!(
                "{matmul}: critic {k} gradient relative error {e:.2e} (tolerance {tolerance:.1e})"
            );
            assert!(e <= tolerance, "{matmul}: critic {k}: {e:.2e}");
        }
        let e = relative_error(sac.actor.network().gradient(), &actor_grad);
        eprintln!("{matmul}: actor gradient relative error {e:.2e}");
        assert!(e <= tolerance, "{matmul}: actor: {e:.2e}");
        let Temperature::Learned { log_alpha, .. } = &before.temperature else {
            unreachable!("checked by candle_gradients")
        };
        let log_alpha = log_alpha[0] as f64;
        let ours = losses.temperature.unwrap() as f64 / log_alpha;
        let e = (ours - log_alpha_grad).abs() / log_alpha_grad.abs();
        eprintln!("{matmul}: ∂J(α)/∂log α relative error {e:.2e}");
        assert!(
            e <= tolerance,
            "{matmul}: temperature: {ours} vs {log_alpha_grad}"
        );
    }
}
