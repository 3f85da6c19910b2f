//! Deterministic policies and observations for the tests and benches (no RNG crate: SplitMix64).
#![allow(dead_code)] // each test binary uses its own part

pub mod candle_actor;

use std::path::PathBuf;

use policy_runtime::{Activation, LayerDef, NamesDef, NormalisationDef, PolicyDef};

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny seeded generator, stable forever.
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[-scale, scale)`, from the top 24 bits (exact in f32).
    pub fn symmetric(&mut self, scale: f32) -> f32 {
        let unit = (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        (2.0 * unit - 1.0) * scale
    }
}

/// An MLP `widths[0] -> .. -> widths[last]` with ReLU hidden layers and a tanh head, weights
/// uniform in `±1/sqrt(inputs)` (PyTorch's `Linear` init).
pub fn mlp(seed: u64, widths: &[usize], action_low: Vec<f32>, action_high: Vec<f32>) -> PolicyDef {
    let mut rng = SplitMix64(seed);
    let last = widths.len() - 2;
    let layers = widths
        .windows(2)
        .enumerate()
        .map(|(l, io)| {
            let (inputs, outputs) = (io[0], io[1]);
            let scale = 1.0 / (inputs as f32).sqrt();
            LayerDef {
                inputs,
                outputs,
                weights: (0..inputs * outputs)
                    .map(|_| rng.symmetric(scale))
                    .collect(),
                bias: (0..outputs).map(|_| rng.symmetric(scale)).collect(),
                activation: Activation::of_actor_layer(l, last),
            }
        })
        .collect();
    PolicyDef {
        layers,
        action_low,
        action_high,
        normalisation: None,
        names: None,
    }
}

/// The golden policy: 7 -> 33 -> 20 -> 3, normalised observations, names, asymmetric ranges.
/// Its widths exercise every kernel path (8-lane chunks and tails, 4-row blocks and leftovers).
pub fn golden_def() -> PolicyDef {
    let mut def = mlp(
        0x5eed_0001,
        &[7, 33, 20, 3],
        vec![-2.0, 0.0, -1.0],
        vec![2.0, 1.0, 0.5],
    );
    let mut rng = SplitMix64(0x5eed_0002);
    def.normalisation = Some(NormalisationDef {
        mean: (0..7).map(|_| rng.symmetric(1.0)).collect(),
        std: (0..7).map(|_| 0.5 + rng.symmetric(0.25)).collect(),
    });
    def.names = Some(NamesDef {
        observations: (0..7).map(|i| format!("obs_{i}")).collect(),
        actions: vec!["torque".into(), "thrust".into(), "brake".into()],
    });
    def
}

/// The Hopper-sized actor 15 -> 256 -> 256 -> 3 with ranges [-1, 1], as `trainer export` writes it.
pub fn hopper_def() -> PolicyDef {
    mlp(0x5eed_0003, &[15, 256, 256, 3], vec![-1.0; 3], vec![1.0; 3])
}

/// Deterministic observations: a few edge cases, then random ones of growing magnitude.
pub fn observations(size: usize, count: usize, seed: u64) -> Vec<Vec<f32>> {
    let mut rng = SplitMix64(seed);
    let mut cases = vec![
        vec![0.0; size],
        vec![1.0; size],
        vec![-1.0e4; size],
        vec![1.0e-30; size],
    ];
    let mut scale = 0.1;
    while cases.len() < count {
        cases.push((0..size).map(|_| rng.symmetric(scale)).collect());
        scale *= 1.5;
    }
    cases
}

/// Where the committed golden files live.
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// Lines of space-separated hex f32 bit patterns, one vector a line.
pub fn to_hex_lines(vectors: &[Vec<f32>]) -> String {
    vectors
        .iter()
        .map(|v| {
            v.iter()
                .map(|x| format!("{:08x}", x.to_bits()))
                .collect::<Vec<_>>()
                .join(" ")
                + "\n"
        })
        .collect()
}

/// Parses [`to_hex_lines`] output back into vectors.
pub fn from_hex_lines(text: &str) -> Vec<Vec<f32>> {
    text.lines()
        .map(|line| {
            line.split_whitespace()
                .map(|word| f32::from_bits(u32::from_str_radix(word, 16).expect("hex bit pattern")))
                .collect()
        })
        .collect()
}
