//! Hyperparameters: the report's Table 1 as defaults, plus the run's own settings. Read from
//! TOML, overridable field by field, written back into the run folder as the effective config.

use crate::matmul::{bf16_kernel, f32_kernel, Kernel, Precision};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Which SAC.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Haarnoja et al. 2018b: learned temperature, twin target Q-networks (the default).
    Sac,
    /// Haarnoja et al. 2018a, as in the report: a value network V and its Polyak-averaged
    /// target, twin Q with the minimum, fixed temperature.
    Sac2018,
}

/// The temperature α: learned (`"auto"`, target entropy -|A|) or fixed (a number; a reward
/// scale c is the same as α = 1/c, so the 2018 paper's scale 5 is α = 0.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Alpha {
    /// A fixed α.
    Fixed(f32),
    /// `"auto"`: learned.
    Auto(AutoWord),
}

/// The word `auto`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    /// `auto`
    Auto,
}

impl std::str::FromStr for Alpha {
    type Err = String;
    fn from_str(s: &str) -> Result<Alpha, String> {
        match s {
            "auto" => Ok(Alpha::Auto(AutoWord::Auto)),
            _ => s
                .parse()
                .map(Alpha::Fixed)
                .map_err(|_| format!("alpha must be \"auto\" or a number, got {s:?}")),
        }
    }
}

impl fmt::Display for Alpha {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Alpha::Fixed(a) => write!(f, "{a}"),
            Alpha::Auto(_) => write!(f, "auto"),
        }
    }
}

/// The learner's threads: a count, or `"auto"`, the faster of one thread and every core this
/// process may use, measured once per session, when `trainer fit` starts or else at the first
/// update ([`crate::bench::fastest_threads`]). The count never changes a run's bits, only its speed, so
/// a run resumed on another machine measures again there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged, expecting = "\"auto\" or a thread count")]
pub enum Threads {
    /// This many.
    Count(usize),
    /// `"auto"`: measured.
    Auto(AutoWord),
}

impl Threads {
    /// `"auto"`.
    pub const AUTO: Threads = Threads::Auto(AutoWord::Auto);
}

impl std::str::FromStr for Threads {
    type Err = String;
    fn from_str(s: &str) -> Result<Threads, String> {
        match s {
            "auto" => Ok(Threads::AUTO),
            _ => s
                .parse()
                .map(Threads::Count)
                .map_err(|_| format!("threads must be \"auto\" or a count, got {s:?}")),
        }
    }
}

impl fmt::Display for Threads {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Threads::Count(n) => write!(f, "{n}"),
            Threads::Auto(_) => write!(f, "auto"),
        }
    }
}

/// How the learner's matrix products are computed (acting and evaluation are always f32).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Matmul {
    /// The default: bf16 (its curves lie inside f32's seed-to-seed spread, and it is the faster
    /// mode on both CPU kinds of this project's machines: AMX and AVX-512 BF16).
    #[default]
    Auto,
    /// f32: the AVX-512 kernel where the CPU has it, else the FMA kernel (the same bits).
    F32,
    /// bf16 operands, one product per term (PyTorch autocast's numerics; `bf16` defines the sums).
    Bf16,
    /// hi·hi + hi·lo + lo·hi of the bf16 split x = hi + lo (about 16 significant bits).
    Bf16x3,
}

impl Matmul {
    /// The mode `auto` stands for; other modes are themselves.
    pub fn resolved(self) -> Matmul {
        match self {
            Matmul::Auto => Matmul::Bf16,
            mode => mode,
        }
    }

    /// The product kernel of this mode on this machine, or why the machine cannot run it.
    pub fn kernel(self) -> Result<Kernel, ConfigError> {
        let bf16 = |precision| {
            bf16_kernel(precision).map_err(|e| {
                ConfigError::Invalid(format!("matmul = \"{self}\": {e}; use matmul = \"f32\""))
            })
        };
        match self.resolved() {
            Matmul::Bf16 => bf16(Precision::Bf16),
            Matmul::Bf16x3 => bf16(Precision::Bf16x3),
            _ => Ok(f32_kernel()),
        }
    }
}

impl std::str::FromStr for Matmul {
    type Err = String;
    fn from_str(s: &str) -> Result<Matmul, String> {
        [Matmul::Auto, Matmul::F32, Matmul::Bf16, Matmul::Bf16x3]
            .into_iter()
            .find(|m| m.to_string() == s)
            .ok_or_else(|| format!("matmul must be auto, f32, bf16 or bf16x3, got {s:?}"))
    }
}

impl fmt::Display for Matmul {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Matmul::Auto => "auto",
            Matmul::F32 => "f32",
            Matmul::Bf16 => "bf16",
            Matmul::Bf16x3 => "bf16x3",
        };
        f.write_str(name)
    }
}

/// Everything a run depends on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Which SAC.
    pub algorithm: Algorithm,
    /// Seeds network initialisation, exploration, minibatches and episode seeds.
    pub seed: u64,
    /// Environment steps to train for.
    pub total_steps: u64,
    /// Steps with uniformly random actions before learning starts.
    pub warmup_steps: u64,
    /// Adam learning rate, all networks (Table 1: 3e-4).
    pub learning_rate: f32,
    /// Discount γ (Table 1: 0.99).
    pub gamma: f32,
    /// Replay buffer capacity (Table 1: 1e6).
    pub buffer_size: usize,
    /// Hidden layer widths of every network (Table 1: 2 x 256, ReLU).
    pub hidden: Vec<usize>,
    /// Minibatch size (Table 1: 256).
    pub batch_size: usize,
    /// Target smoothing coefficient τ (Table 1: 0.005).
    pub tau: f32,
    /// Gradient steps between target updates (Table 1: 1).
    pub target_update_interval: u64,
    /// Gradient steps per environment step (Table 1: 1).
    pub gradient_steps: u64,
    /// Temperature α: "auto" or a number.
    pub alpha: Alpha,
    /// Initial α when learned.
    pub initial_alpha: f32,
    /// Q-networks: 2 (clipped double-Q) or 1 (the single-critic ablation).
    pub critics: usize,
    /// Sample actions while acting (false: the non-stochastic ablation, acting with tanh(μ)).
    pub stochastic_acting: bool,
    /// Environment steps between deterministic evaluations (0: none).
    pub eval_interval: u64,
    /// Episodes per evaluation: the validation episodes, seeds `EVAL_SEED_BASE + i`.
    pub eval_episodes: usize,
    /// Environment steps between checkpoints (taken at the next episode end; 0: only at the end).
    pub checkpoint_interval: u64,
    /// The learner's threads: a count, or "auto" (measured once per session).
    pub threads: Threads,
    /// The learner's product precision: "auto", "f32", "bf16" or "bf16x3" (a run records the
    /// mode `auto` stood for).
    pub matmul: Matmul,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            algorithm: Algorithm::Sac,
            seed: 0,
            total_steps: 1_000_000,
            warmup_steps: 5_000,
            learning_rate: 3e-4,
            gamma: 0.99,
            buffer_size: 1_000_000,
            hidden: vec![256, 256],
            batch_size: 256,
            tau: 0.005,
            target_update_interval: 1,
            gradient_steps: 1,
            alpha: Alpha::Auto(AutoWord::Auto),
            initial_alpha: 1.0,
            critics: 2,
            stochastic_acting: true,
            eval_interval: 10_000,
            eval_episodes: 10,
            checkpoint_interval: 50_000,
            threads: Threads::AUTO,
            matmul: Matmul::Auto,
        }
    }
}

/// A configuration that cannot run, with the reason.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// TOML syntax or an unknown/mistyped field.
    #[error("config: {0}")]
    Toml(#[from] toml::de::Error),
    /// A value out of range.
    #[error("config: {0}")]
    Invalid(String),
}

impl Config {
    /// Parses a TOML document; missing fields keep their defaults.
    pub fn from_toml(text: &str) -> Result<Config, ConfigError> {
        let config: Config = toml::from_str(text)?;
        config.validate()?;
        Ok(config)
    }

    /// The effective configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("config serialises")
    }

    /// Checks ranges and combinations (`threads` at most [`MAX_THREADS`]: the learner starts its pool
    /// when it first updates, and a refused thread start there would end the run).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let fail = |m: &str| Err(ConfigError::Invalid(m.to_string()));
        if !(self.critics == 1 || self.critics == 2) {
            return fail("critics must be 1 or 2");
        }
        if self.batch_size == 0
            || self.buffer_size == 0
            || self.hidden.is_empty()
            || self.hidden.contains(&0)
        {
            return fail("batch_size, buffer_size and every hidden width must be positive");
        }
        if !(0.0..=1.0).contains(&self.tau) || !(0.0..=1.0).contains(&self.gamma) {
            return fail("tau and gamma must lie in [0, 1]");
        }
        if self.learning_rate <= 0.0 || self.target_update_interval == 0 {
            return fail("learning_rate and target_update_interval must be positive");
        }
        if let Threads::Count(n) = self.threads {
            if !(1..=MAX_THREADS).contains(&n) {
                return fail(&format!(
                    "threads must be \"auto\" or a count from 1 to {MAX_THREADS}, got {n}"
                ));
            }
        }
        if self.algorithm == Algorithm::Sac2018 && matches!(self.alpha, Alpha::Auto(_)) {
            return fail("sac2018 uses a fixed temperature: set alpha to a number (reward scale 5 is alpha = 0.2)");
        }
        if let Alpha::Fixed(a) = self.alpha {
            if !(a >= 0.0 && a.is_finite()) {
                return fail("alpha must be a non-negative number or \"auto\"");
            }
        }
        if self.initial_alpha <= 0.0 {
            return fail("initial_alpha must be positive");
        }
        Ok(())
    }
}

/// The most threads a config may ask the learner for.
pub const MAX_THREADS: usize = 256;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_are_auto_or_a_count_within_the_pool_limit() {
        let c = Config::from_toml("threads = 256").unwrap();
        assert_eq!(c.threads, Threads::Count(MAX_THREADS));
        for wrong in ["threads = 257", "threads = 0"] {
            let e = Config::from_toml(wrong).unwrap_err().to_string();
            assert!(
                e.contains("threads must be \"auto\" or a count from 1 to 256"),
                "{e}"
            );
        }
        let auto = Config::from_toml("threads = \"auto\"").unwrap();
        assert_eq!(auto.threads, Threads::AUTO);
        assert_eq!(
            Config::default().threads,
            Threads::AUTO,
            "auto is the default"
        );
        assert!(
            auto.to_toml().contains("threads = \"auto\""),
            "recorded as auto"
        );
        let e = Config::from_toml("threads = \"many\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("threads"), "{e}");
    }

    #[test]
    fn defaults_round_trip_through_toml() {
        let config = Config::default();
        assert_eq!(Config::from_toml(&config.to_toml()).unwrap(), config);
    }

    #[test]
    fn fields_override_and_mistakes_are_named() {
        let c = Config::from_toml("alpha = 0.2\nalgorithm = \"sac2018\"\nseed = 7").unwrap();
        assert_eq!(
            (c.alpha, c.algorithm, c.seed, c.batch_size),
            (Alpha::Fixed(0.2), Algorithm::Sac2018, 7, 256)
        );
        let c = Config::from_toml("matmul = \"bf16x3\"").unwrap();
        assert_eq!(c.matmul, Matmul::Bf16x3);
        let e = Config::from_toml("matmul = \"fp16\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fp16") && e.contains("bf16x3"), "{e}");
        let e = Config::from_toml("batch_sise = 3").unwrap_err().to_string();
        assert!(e.contains("batch_sise"), "{e}");
        let e = Config::from_toml("algorithm = \"sac2018\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fixed temperature"), "{e}");
    }
}
