//! The FMU as the learner's environment: glue between `fmu_env::VecEnv` and `sac::Environment`.

use fmu_env::{Binding, EnvError, EnvSpec, VecEnv};
use sac::{Environment, Outcome};
use std::path::Path;

/// Why a step gave no transition.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// The FMU step failed; fmu-env has already re-created the instance. The episode is lost,
    /// training can go on.
    #[error("FMU step failed (instance re-created): {0}")]
    Failed(String),
    /// Anything else: loading, a fatal FMI status, a dead worker.
    #[error(transparent)]
    Env(#[from] EnvError),
}

/// One FMU instance on its own worker thread, so that it steps while the learner updates.
pub struct FmuEnvironment {
    env: VecEnv,
}

impl FmuEnvironment {
    /// Loads the FMU (with `binding`, or the FMU's own / the default rules).
    pub fn load(fmu: &Path, binding: Option<&Binding>) -> Result<FmuEnvironment, EnvError> {
        Ok(FmuEnvironment {
            env: VecEnv::new(fmu, binding, 1)?,
        })
    }

    /// Observation and action names, ranges, step size, time limit.
    pub fn spec(&self) -> &EnvSpec {
        self.env.spec()
    }
}

impl Environment for FmuEnvironment {
    type Error = StepError;

    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, StepError> {
        Ok(self.env.reset_at(0, seed)?)
    }

    fn start_step(&mut self, action: &[f32]) -> Result<(), StepError> {
        Ok(self.env.step_async(&[action.to_vec()])?)
    }

    fn finish_step(&mut self) -> Result<Outcome, StepError> {
        let step = self.env.step_wait()?.pop().expect("one instance, one step");
        if let Some(reason) = step.failure {
            return Err(StepError::Failed(reason));
        }
        Ok(Outcome {
            observation: step.observation,
            reward: step.reward,
            terminated: step.terminated,
            truncated: step.truncated,
        })
    }
}
