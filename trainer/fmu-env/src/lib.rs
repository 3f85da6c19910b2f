//! fmu-env: any FMI 2.0 / 3.0 FMU, co-simulation or model exchange, as a reinforcement-learning
//! environment.
//!
//! [`FmuEnv`] is one instance in the gymnasium shape; [`VecEnv`] runs several on worker threads;
//! [`Binding`] (TOML) says which variables are actions, observations, reward and termination;
//! [`inspect`] describes an FMU and the binding that will be used. See the crate README for the
//! binding format, the defaults and the failure policy.

mod archive;
pub mod binding;
mod env;
mod error;
mod inspect;
mod instance;
pub mod model;
mod model_exchange;
mod roles;
mod solver;
mod vec_env;

pub use archive::{MAX_ENTRIES, MAX_UNCOMPRESSED_BYTES};
pub use binding::{ActionBinding, Binding, ParameterValue, ResetMode, SolverBinding};
pub use env::{BindingSource, EnvSpec, EnvStats, FmuEnv, Step, FMU_BINDING_PATH};
pub use error::{EnvError, FmiStatus};
pub use inspect::{inspect, Inspection, INSPECT_STEPS};
pub use model_exchange::SolverStats;
pub use roles::{DEFAULT_REWARD, DEFAULT_SEED_PARAMETER, DEFAULT_TERMINATED};
pub use solver::{Method, SolverSettings};
pub use vec_env::{Order, VecEnv};
