//! policy-runtime: the policy file format and `act()` for a trained SAC actor's mean action.
//!
//! `#![no_std]`; parsing borrows the file's bytes and allocates nothing, `act()` allocates
//! nothing and cannot panic, and the arithmetic is bit-identical on every target (see [`dense`]).
//! The `alloc` feature adds the encoder (`PolicyDef`) that `trainer export` uses.
//!
//! ```
//! # let bytes = policy_runtime::PolicyDef {
//! #     layers: vec![policy_runtime::LayerDef { inputs: 1, outputs: 1, weights: vec![2.0], bias: vec![0.0],
//! #         activation: policy_runtime::Activation::Tanh }],
//! #     action_low: vec![-2.0], action_high: vec![2.0], normalisation: None, names: None,
//! # }.encode().unwrap();
//! let policy = policy_runtime::Policy::parse(&bytes)?;
//! let mut action = [0.0f32; 1];
//! policy.act(&[0.25], &mut action)?;
//! assert_eq!(action[0], 2.0 * libm::tanhf(0.5));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![no_std]
// Unsafe code lives only in `simd` and `simd512` (the AVX and AVX-512 kernels, their CPU
// detection), in `across`'s register trait, in `columns` (its use of that trait and its
// unchecked reads of packed weights) and in `no-panic`'s link-time probe (verification builds).
#![deny(unsafe_code)]

#[cfg(feature = "alloc")]
extern crate alloc;

mod across;
mod action_range;
mod batch;
mod columns;
pub mod dense;
#[cfg(feature = "alloc")]
mod encode;
mod error;
pub mod format;
mod header;
mod kernel;
mod names;
mod policy;
mod reader;
#[cfg(target_arch = "x86_64")]
mod simd;
#[cfg(target_arch = "x86_64")]
mod simd512;

pub use action_range::ActionRange;
pub use batch::{Batch, BatchError, BATCH_BLOCK};
pub use columns::Packed;
#[cfg(feature = "alloc")]
pub use encode::{EncodeError, LayerDef, NamesDef, NormalisationDef, PolicyDef};
pub use error::{ActError, LoadError};
pub use format::Activation;
pub use kernel::Kernel;
pub use policy::{Normalisation, Policy};
pub use reader::LeF32;
