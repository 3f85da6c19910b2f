//! Soft Actor-Critic on the CPU, knowing nothing of FMI.
//!
//! The networks are hand-written MLPs (`mlp`) whose forward and backward passes are explicit
//! matrix products (`matmul`: f32 on AVX-512, 256-bit FMA or the `gemm` crate, or the bf16
//! arithmetic of `bf16` on AMX tiles or FMA, as `Config::matmul` says), trained by Adam (`adam`). The SAC variants
//! (`sac`: learned temperature, twin target Q, the default; `sac2018`: value network, fixed
//! temperature) each show their equations top to bottom. `training` runs the loop against any
//! [`Environment`]; `checkpoint` saves and restores all of it bit-exactly.

pub mod actor;
pub mod adam;
pub mod agent;
pub mod amx;
pub mod avx512;
pub mod avx512_bf16;
pub mod bench;
pub mod bf16;
pub mod bootstrap;
#[cfg(any(test, feature = "candle"))]
pub mod candle_sac;
pub mod checkpoint;
pub mod config;
pub mod critics;
pub mod denormals;
pub mod fma;
pub mod matmul;
pub mod mlp;
pub mod network;
pub mod policy_loss;
pub mod replay;
pub mod sac;
pub mod sac2018;
pub mod squashed_gaussian;
pub mod temperature;
pub mod training;

pub use agent::{Acting, Agent, Losses};
pub use checkpoint::CheckpointError;
pub use config::{Algorithm, Alpha, Config, ConfigError, Matmul, Threads};
pub use training::{Environment, EpisodeEnd, Outcome, StepReport, Trainer};
