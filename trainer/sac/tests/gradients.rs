//! One update's gradients against finite differences. The update's losses are written again
//! here in f64 (the networks, the squashed Gaussian, the soft Bellman targets), differentiated
//! numerically, and compared with the gradients our backward passes fed to Adam: the critics',
//! the actor's (which reaches the actions through the critic attaining the minimum in each
//! row), the value network's (SAC 2018); and `Critics::min_and_action_grad` on its own.
//! No environment: a random minibatch. (`sac::gradient_check` compares with candle instead.)

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use sac::critics::{Critics, TargetCopies};
use sac::network::Network;
use sac::replay::Batch;
use sac::sac::Sac;
use sac::sac2018::Sac2018;
use sac::{Algorithm, Alpha, Config};
use std::f64::consts::PI;

const OBS: usize = 3;
const ACT: usize = 2;
const BATCH: usize = 24;
/// Central differences in f64: truncation O(H²), rounding O(1e-16 / H).
const H: f64 = 1e-6;
/// Normwise relative error allowed between our f32 gradients and the f64 finite differences:
/// f32 rounding gives about 1e-6 here, a gradient through the wrong critic or sample O(1).
const TOLERANCE: f64 = 1e-4;

/// A network in f64: its widths and parameters in the layout of `Network::params` (layer by
/// layer: weight `[out][in]` row-major, then bias).
#[derive(Clone)]
struct Net {
    sizes: Vec<usize>,
    params: Vec<f64>,
}

impl Net {
    fn of(net: &Network) -> Net {
        Net {
            sizes: net.mlp.sizes().to_vec(),
            params: f64s(&net.params),
        }
    }

    fn with(&self, params: &[f64]) -> Net {
        Net {
            sizes: self.sizes.clone(),
            params: params.to_vec(),
        }
    }

    /// Linear + ReLU hidden layers and a linear output, on each row of `x`.
    fn forward(&self, x: &[f64]) -> Vec<f64> {
        let layers = self.sizes.len() - 1;
        let (mut x, mut offset) = (x.to_vec(), 0);
        for l in 0..layers {
            let (inputs, outputs) = (self.sizes[l], self.sizes[l + 1]);
            let (w, rest) = self.params[offset..].split_at(inputs * outputs);
            let b = &rest[..outputs];
            offset += inputs * outputs + outputs;
            let hidden = l + 1 < layers;
            let neuron = |row: &[f64], j: usize| {
                let z = b[j] + (0..inputs).map(|i| w[j * inputs + i] * row[i]).sum::<f64>();
                if hidden {
                    z.max(0.0)
                } else {
                    z
                }
            };
            x = x
                .chunks(inputs)
                .flat_map(|row| (0..outputs).map(move |j| neuron(row, j)))
                .collect();
        }
        x
    }
}

fn f64s(values: &[f32]) -> Vec<f64> {
    values.iter().map(|&v| v as f64).collect()
}

/// ã = tanh(μ + σ ε) and log π(ã|s) for each row of `obs`, from the actor's head [μ ‖ log σ]
/// (log σ clamped to [-20, 2]): log π = Σ_i log N(u_i; μ_i, σ_i) - log(1 - tanh² u_i).
fn policy(actor: &Net, obs: &[f64], noise: &[f32]) -> (Vec<f64>, Vec<f64>) {
    let head = actor.forward(obs);
    let (mut actions, mut log_probs) = (vec![], vec![]);
    for (row, eps) in head.chunks(2 * ACT).zip(noise.chunks(ACT)) {
        let mut log_prob = 0.0;
        for i in 0..ACT {
            let (log_std, e) = (row[ACT + i].clamp(-20.0, 2.0), eps[i] as f64);
            let u = row[i] + log_std.exp() * e;
            let normal = -0.5 * e * e - log_std - 0.5 * (2.0 * PI).ln();
            log_prob += normal - (1.0 - u.tanh().powi(2)).ln();
            actions.push(u.tanh());
        }
        log_probs.push(log_prob);
    }
    (actions, log_probs)
}

/// The critics' input rows [s ‖ a].
fn rows(obs: &[f64], actions: &[f64]) -> Vec<f64> {
    obs.chunks(OBS)
        .zip(actions.chunks(ACT))
        .flat_map(|(o, a)| o.iter().chain(a).copied())
        .collect()
}

/// Q_k(s, a) for each row, critic by critic.
fn q_values(critics: &[Net], obs: &[f64], actions: &[f64]) -> Vec<Vec<f64>> {
    let x = rows(obs, actions);
    critics.iter().map(|c| c.forward(&x)).collect()
}

/// min_k Q_k(s, a) for each row.
fn min_q(critics: &[Net], obs: &[f64], actions: &[f64]) -> Vec<f64> {
    let q = q_values(critics, obs, actions);
    (0..q[0].len())
        .map(|b| q.iter().map(|qk| qk[b]).fold(f64::INFINITY, f64::min))
        .collect()
}

/// ½ mean_b (f(x_b) - y_b)².
fn regression_loss(net: &Net, x: &[f64], y: &[f64]) -> f64 {
    let f = net.forward(x);
    f.iter()
        .zip(y)
        .map(|(f, y)| 0.5 * (f - y).powi(2))
        .sum::<f64>()
        / y.len() as f64
}

/// J_π = mean_b [α log π(ã_b|s_b) - min_k Q_k(s_b, ã_b)], ã = tanh(μ + σ ε).
fn policy_loss(actor: &Net, critics: &[Net], obs: &[f64], noise: &[f32], alpha: f64) -> f64 {
    let (actions, log_probs) = policy(actor, obs, noise);
    let q = min_q(critics, obs, &actions);
    (0..q.len())
        .map(|b| alpha * log_probs[b] - q[b])
        .sum::<f64>()
        / q.len() as f64
}

/// ∂loss/∂θ at `params` by central differences.
fn numeric_gradient(params: &[f64], loss: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let mut p = params.to_vec();
    (0..params.len())
        .map(|i| {
            p[i] = params[i] + H;
            let plus = loss(&p);
            p[i] = params[i] - H;
            let minus = loss(&p);
            p[i] = params[i];
            (plus - minus) / (2.0 * H)
        })
        .collect()
}

/// Asserts |ours - reference| ≤ TOLERANCE |reference| (Euclidean norms).
fn assert_close(what: &str, ours: &[f32], reference: &[f64]) {
    assert_eq!(ours.len(), reference.len(), "{what}: lengths");
    let diff: f64 = ours
        .iter()
        .zip(reference)
        .map(|(&a, b)| (a as f64 - b).powi(2))
        .sum();
    let norm: f64 = reference.iter().map(|b| b * b).sum();
    let error = (diff / norm).sqrt();
    eprintln!("{what}: relative error {error:.1e}");
    assert!(
        error <= TOLERANCE,
        "{what}: relative error {error:.2e} against finite differences"
    );
}

/// Asserts that a loss our update reported is the one computed here.
fn assert_loss(what: &str, ours: f32, reference: f64) {
    let error = (ours as f64 - reference).abs() / reference.abs().max(1.0);
    assert!(error <= TOLERANCE, "{what}: {ours} against {reference}");
}

/// Both critics must each be the smaller one in some rows, or the checks could not tell which
/// critic a gradient went through. (Freshly initialised critics differ mostly by their output
/// bias, so for many seeds one is the smaller everywhere: the tests' seeds are ones where they cross.)
fn assert_each_critic_is_the_minimum_somewhere(critics: &[Net], obs: &[f64], actions: &[f64]) {
    let q = q_values(critics, obs, actions);
    let first = (0..BATCH).filter(|&b| q[0][b] < q[1][b]).count();
    assert!(
        (3..=BATCH - 3).contains(&first),
        "critic 0 is the minimum in {first} of {BATCH} rows: too few or too many to check the routing"
    );
}

/// `n` values uniform in [-scale, scale].
fn uniform(n: usize, scale: f32, rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

/// Observations spread wide enough that the two random critics cross: each is the smaller one
/// in some rows.
const OBS_SCALE: f32 = 4.0;

fn random_batch(rng: &mut ChaCha8Rng) -> Batch {
    Batch {
        size: BATCH,
        obs: uniform(BATCH * OBS, OBS_SCALE, rng),
        actions: uniform(BATCH * ACT, 1.0, rng),
        rewards: uniform(BATCH, 1.0, rng),
        next_obs: uniform(BATCH * OBS, OBS_SCALE, rng),
        terminated: (0..BATCH).map(|i| f32::from(i % 5 == 0)).collect(),
    }
}

/// The ε of the update's `draws` samples (`BATCH x ACT` each, in the update's order), drawn
/// from a copy of the RNG the update is given.
fn noise(rng: &ChaCha8Rng, draws: usize) -> Vec<Vec<f32>> {
    let mut rng = rng.clone();
    let mut draw = || {
        (0..BATCH * ACT)
            .map(|_| rng.sample::<f32, _>(StandardNormal))
            .collect()
    };
    (0..draws).map(|_| draw()).collect()
}

/// y_b = r_b + γ (1 - d_b) v_b.
fn bellman(batch: &Batch, gamma: f32, next_value: &[f64]) -> Vec<f64> {
    (0..BATCH)
        .map(|b| {
            let (r, d) = (batch.rewards[b] as f64, batch.terminated[b] as f64);
            r + gamma as f64 * (1.0 - d) * next_value[b]
        })
        .collect()
}

/// Each critic's gradient against J_Q's in its parameters (`before` the update) with targets
/// `y`; returns J_Q.
fn check_critics(before: &[Network], after: &[Network], batch: &Batch, y: &[f64]) -> f64 {
    let x = rows(&f64s(&batch.obs), &f64s(&batch.actions));
    let mut loss = 0.0;
    for (k, (net, after)) in before.iter().zip(after).enumerate() {
        let net = Net::of(net);
        let reference = numeric_gradient(&net.params, |p| regression_loss(&net.with(p), &x, y));
        assert_close(&format!("critic {k}"), after.gradient(), &reference);
        loss += regression_loss(&net, &x, y);
    }
    loss
}

/// The actor's gradient against J_π's in its parameters (`before` the update) with the critics
/// that the update's policy loss saw; returns J_π.
fn check_actor(
    before: &Network,
    after: &Network,
    critics: &[Net],
    obs: &[f64],
    noise: &[f32],
    alpha: f64,
) -> f64 {
    let actor = Net::of(before);
    let (actions, _) = policy(&actor, obs, noise);
    assert_each_critic_is_the_minimum_somewhere(critics, obs, &actions);
    let loss = |p: &[f64]| policy_loss(&actor.with(p), critics, obs, noise, alpha);
    assert_close(
        "actor",
        after.gradient(),
        &numeric_gradient(&actor.params, loss),
    );
    loss(&actor.params)
}

#[test]
fn a_sac_update_has_the_gradients_of_its_losses() {
    let config = Config {
        hidden: vec![16, 16],
        initial_alpha: 0.5,
        ..Config::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut sac = Sac::new(&config, OBS, ACT, &mut rng);
    let batch = random_batch(&mut rng);
    let before = sac.clone();
    // the update draws ε' for s' first, then ε for s
    let noise = noise(&rng, 2);
    let losses = sac.update(&batch, &mut rng);

    let alpha = before.temperature().alpha() as f64;
    let (obs, next_obs) = (f64s(&batch.obs), f64s(&batch.next_obs));
    let actor = Net::of(before.actor.network());
    // y = r + γ (1 - d) (min_k Q̄_k(s', ã') - α log π(ã'|s')),  ã' ~ π(·|s')
    let critics = before.critics();
    let targets: Vec<Net> = critics
        .networks()
        .iter()
        .zip(critics.target_params())
        .map(|(n, p)| Net::of(n).with(&f64s(p)))
        .collect();
    let (next_actions, next_log_probs) = policy(&actor, &next_obs, &noise[0]);
    let next_q = min_q(&targets, &next_obs, &next_actions);
    let soft_value: Vec<f64> = (0..BATCH)
        .map(|b| next_q[b] - alpha * next_log_probs[b])
        .collect();
    let y = bellman(&batch, config.gamma, &soft_value);
    let critic_loss = check_critics(critics.networks(), sac.critics().networks(), &batch, &y);
    assert_loss("J_Q", losses.critic, critic_loss);

    // J_π with the critics after their step (the update takes it after theirs)
    let critics: Vec<Net> = sac.critics().networks().iter().map(Net::of).collect();
    let actor_loss = check_actor(
        before.actor.network(),
        sac.actor.network(),
        &critics,
        &obs,
        &noise[1],
        alpha,
    );
    assert_loss("J_π", losses.actor, actor_loss);

    // J(α) = -log α mean_b (log π(ã_b|s_b) + H̄), H̄ = -|A|, over the sample of s
    let (_, log_probs) = policy(&actor, &obs, &noise[1]);
    let mean_log_prob = log_probs.iter().sum::<f64>() / BATCH as f64;
    assert_loss("entropy", losses.entropy, -mean_log_prob);
    let j_alpha = -alpha.ln() * (mean_log_prob - ACT as f64);
    assert_loss("J(α)", losses.temperature.unwrap(), j_alpha);
}

#[test]
fn a_sac2018_update_has_the_gradients_of_its_losses() {
    let alpha = 0.2f32;
    let config = Config {
        algorithm: Algorithm::Sac2018,
        alpha: Alpha::Fixed(alpha),
        hidden: vec![16, 16],
        ..Config::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut sac = Sac2018::new(&config, OBS, ACT, &mut rng);
    let batch = random_batch(&mut rng);
    let before = sac.clone();
    // one sample: ε for s
    let noise = noise(&rng, 1);
    let losses = sac.update(&batch, &mut rng);

    let (alpha, obs) = (alpha as f64, f64s(&batch.obs));
    let actor = Net::of(before.actor.network());
    let critics: Vec<Net> = before.critics().networks().iter().map(Net::of).collect();
    // J_V = ½ mean_b (V(s_b) - (min_k Q_k(s_b, ã_b) - α log π(ã_b|s_b)))²
    let (actions, log_probs) = policy(&actor, &obs, &noise[0]);
    let q = min_q(&critics, &obs, &actions);
    let soft_q: Vec<f64> = (0..BATCH).map(|b| q[b] - alpha * log_probs[b]).collect();
    let value = Net::of(before.value());
    let loss = |p: &[f64]| regression_loss(&value.with(p), &obs, &soft_q);
    assert_close(
        "value",
        sac.value().gradient(),
        &numeric_gradient(&value.params, loss),
    );
    assert_loss("J_V", losses.value.unwrap(), loss(&value.params));

    // y = r + γ (1 - d) V̄(s'), V̄ the target copy: V's first parameters in a fresh run
    let y = bellman(&batch, config.gamma, &value.forward(&f64s(&batch.next_obs)));
    let critic_loss = check_critics(
        before.critics().networks(),
        sac.critics().networks(),
        &batch,
        &y,
    );
    assert_loss("J_Q", losses.critic, critic_loss);

    // J_π with the critics before their step (the update evaluates min_k Q_k first)
    let actor_loss = check_actor(
        before.actor.network(),
        sac.actor.network(),
        &critics,
        &obs,
        &noise[0],
        alpha,
    );
    assert_loss("J_π", losses.actor, actor_loss);
}

#[test]
fn the_action_gradient_flows_through_the_smaller_critic() {
    for count in [2, 1] {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let config = Config {
            critics: count,
            hidden: vec![16, 16],
            ..Config::default()
        };
        let mut critics = Critics::new(&config, OBS, ACT, TargetCopies::Averaged, &mut rng);
        let obs = uniform(BATCH * OBS, OBS_SCALE, &mut rng);
        let actions = uniform(BATCH * ACT, 1.0, &mut rng);
        let (mut q_min, mut grad) = (vec![], vec![]);
        critics.min_and_action_grad(&obs, &actions, BATCH, &mut q_min, &mut grad);
        let nets: Vec<Net> = critics.networks().iter().map(Net::of).collect();
        let (obs, actions) = (f64s(&obs), f64s(&actions));
        if count == 2 {
            assert_each_critic_is_the_minimum_somewhere(&nets, &obs, &actions);
        }
        assert_close("min_k Q_k", &q_min, &min_q(&nets, &obs, &actions));
        // of Σ_b min_k Q_k(s_b, a_b): row b's actions reach only its own term
        let sum = |a: &[f64]| min_q(&nets, &obs, a).iter().sum();
        let what = format!("{count} critics: ∂ min_k Q_k / ∂a");
        assert_close(&what, &grad, &numeric_gradient(&actions, sum));
    }
}
