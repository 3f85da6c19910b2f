//! act() agrees with candle's CPU forward (gemm, FMA, its own summation order) and with an f64
//! forward pass, within a rounding-error bound computed for each output.
//!
//! The bound (Higham, *Accuracy and Stability of Numerical Algorithms*, eq. 3.5): a sum of `n`
//! products evaluated in binary32 in ANY order, with or without FMA, satisfies
//! `|fl(w·x + b) - (w·x + b)| <= γ(n+1) (|w|·|x| + |b|)`, `γ(k) = k u / (1 - k u)`, `u = 2^-24`.
//! Errors already in `x` pass through `|W|` (ReLU and tanh are 1-Lipschitz), so per layer
//! `E_l = |W_l| E_(l-1) + γ(n_l + 1) (|W_l| (|x_l| + E_(l-1)) + |b_l|) (+ 4 ulp of 1 after tanh, for
//! the tanh implementations)`. Each implementation is within `E` of the exact value, so two
//! implementations are within `2E` of each other. For these actors `E` is ~1e-5 relative.

mod support;

use policy_runtime::{ActionRange, Activation, LayerDef, Policy, PolicyDef};
use support::candle_actor::CandleActor;

const U: f64 = 1.0 / (1u64 << 24) as f64;

fn gamma(n: usize) -> f64 {
    n as f64 * U / (1.0 - n as f64 * U)
}

/// The exact (f64) action and the per-output bound on any binary32 evaluation's error.
fn reference_and_bound(def: &PolicyDef, observation: &[f32]) -> (Vec<f64>, Vec<f64>) {
    let mut x: Vec<f64> = observation.iter().map(|&v| f64::from(v)).collect();
    let mut error = vec![0.0; x.len()];
    if let Some(n) = &def.normalisation {
        for i in 0..x.len() {
            x[i] = (x[i] - f64::from(n.mean[i])) / f64::from(n.std[i]);
            error[i] = 2.0 * U * x[i].abs() * (1.0 + 2.0 * U);
        }
    }
    for layer in &def.layers {
        (x, error) = layer_and_bound(layer, &x, &error);
    }
    action_and_bound(def, &x, &error)
}

/// One layer's exact output and its error bound `E_l`, from its input `x` and that input's `E_(l-1)`.
fn layer_and_bound(layer: &LayerDef, x: &[f64], error: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let g = gamma(layer.inputs + 1);
    (0..layer.outputs)
        .map(|o| {
            let row = &layer.weights[o * layer.inputs..(o + 1) * layer.inputs];
            let b = f64::from(layer.bias[o]);
            let z: f64 = row
                .iter()
                .zip(x)
                .map(|(&w, x)| f64::from(w) * x)
                .sum::<f64>()
                + b;
            let propagated: f64 = row
                .iter()
                .zip(error)
                .map(|(&w, e)| f64::from(w).abs() * e)
                .sum();
            let magnitude: f64 = row
                .iter()
                .zip(x)
                .zip(error)
                .map(|((&w, x), e)| f64::from(w).abs() * (x.abs() + e))
                .sum::<f64>()
                + b.abs();
            let e = propagated + g * magnitude;
            match layer.activation {
                Activation::Identity => (z, e),
                Activation::Relu => (z.max(0.0), e),
                Activation::Tanh => (z.tanh(), e + 4.0 * U),
            }
        })
        .unzip()
}

/// The exact action on `[low, high]` (the action map in f64) and its bound, from the last
/// layer's `y`: the policy file's f32 map `mid + half y` adds 3 roundings to `half E`.
fn action_and_bound(def: &PolicyDef, y: &[f64], error: &[f64]) -> (Vec<f64>, Vec<f64>) {
    y.iter()
        .zip(error)
        .zip(def.action_low.iter().zip(&def.action_high))
        .map(|((&y, e), (&low, &high))| {
            let range = ActionRange {
                low: f64::from(low),
                high: f64::from(high),
            };
            let (mid, half) = (
                (range.high + range.low) / 2.0,
                (range.high - range.low) / 2.0,
            );
            let bound = half.abs() * e + 3.0 * U * (mid.abs() + (half * y).abs());
            (range.to_input(y), bound)
        })
        .unzip()
}

fn check(def: &PolicyDef, cases: &[Vec<f32>]) {
    let bytes = def.encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let candle = CandleActor::new(def);
    let (mut worst_diff, mut worst_ratio) = (0.0f64, 0.0f64);
    for observation in cases {
        let mut ours = vec![0.0f32; policy.action_size()];
        policy.act(observation, &mut ours).unwrap();
        let theirs = candle.act(observation);
        let (exact, bound) = reference_and_bound(def, observation);
        for i in 0..ours.len() {
            let (a, c) = (f64::from(ours[i]), f64::from(theirs[i]));
            assert!(
                (a - exact[i]).abs() <= bound[i],
                "runtime {a} vs exact {} > bound {}",
                exact[i],
                bound[i]
            );
            assert!(
                (c - exact[i]).abs() <= bound[i],
                "candle {c} vs exact {} > bound {}",
                exact[i],
                bound[i]
            );
            assert!(
                (a - c).abs() <= 2.0 * bound[i],
                "runtime {a} vs candle {c} > 2 * bound {}",
                bound[i]
            );
            worst_diff = worst_diff.max((a - c).abs());
            worst_ratio = worst_ratio.max((a - c).abs() / (2.0 * bound[i]));
        }
    }
    println!(
        "max |runtime - candle| = {worst_diff:.3e}, at most {:.1}% of its bound",
        100.0 * worst_ratio
    );
}

#[test]
fn hopper_actor_matches_candle_within_the_rounding_bound() {
    check(&support::hopper_def(), &support::observations(15, 64, 21));
}

#[test]
fn golden_actor_with_normalisation_matches_candle_within_the_rounding_bound() {
    check(&support::golden_def(), &support::observations(7, 64, 22));
}
