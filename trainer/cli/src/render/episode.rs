//! One episode as `render` shows it: what [`run_episode`] reports at every moment, and the charted
//! series as CSV.

use crate::eval::{run_episode, Controller, Episode};
use anyhow::Context;
use fmu_env::{EnvSpec, FmuEnv};
use std::path::Path;

/// One episode of a policy. Step t goes from moment t to t + 1: the policy reads observation o_t
/// and sends the FMU input values u_t, the step gives reward r_t.
pub struct Recording {
    /// Names of the observations the policy reads (the first ones of each env observation).
    pub observation_names: Vec<String>,
    /// Names of the FMU inputs.
    pub action_names: Vec<String>,
    /// Seconds per step.
    pub step_size: f64,
    /// The env observation at every moment: after the reset and after each step.
    pub observations: Vec<Vec<f32>>,
    /// The FMU input values u_t of every step.
    pub actions: Vec<Vec<f64>>,
    /// The reward r_t of every step.
    pub rewards: Vec<f64>,
    /// The return at every moment (0 after the reset), summed as `trainer eval` sums it.
    pub returns: Vec<f64>,
    /// Seed, return and length, as `trainer eval` reports them.
    pub episode: Episode,
}

impl Recording {
    /// Runs the episode of `seed` as `trainer eval` does (`spec` is the policy's view of the FMU:
    /// `env` may observe more) and records it.
    pub fn run(
        env: &mut FmuEnv,
        controller: &mut Controller,
        spec: &EnvSpec,
        seed: u64,
        max_steps: usize,
    ) -> anyhow::Result<Recording> {
        let (mut observations, mut actions, mut rewards, mut returns) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let episode = run_episode(env, controller, seed, max_steps, |moment| {
            observations.push(moment.observation.to_vec());
            returns.push(moment.ret);
            if let Some((action, reward)) = moment.step {
                actions.push(action.to_vec());
                rewards.push(reward);
            }
        })?;
        Ok(Recording {
            observation_names: spec.observation_names.clone(),
            action_names: spec.action_names.clone(),
            step_size: spec.step_size,
            observations,
            actions,
            rewards,
            returns,
            episode,
        })
    }

    /// Time of moment `t` since the reset [s].
    pub fn time(&self, t: usize) -> f64 {
        t as f64 * self.step_size
    }

    /// The observations the policy reads at moment `t`.
    pub fn policy_observation(&self, t: usize) -> &[f32] {
        &self.observations[t][..self.observation_names.len()]
    }

    /// The values the env observes at moment `t` beyond the policy's (a drawing's outputs).
    pub fn extra_outputs(&self, t: usize) -> &[f32] {
        &self.observations[t][self.observation_names.len()..]
    }

    /// Writes the charted series, one row per moment t: `step,time`, the policy's observations
    /// o_t, the FMU inputs u_t, `reward` r_t and `return` after it (the last row has no step, so
    /// those are empty). Numbers are written so that they read back bit for bit.
    pub fn write_csv(&self, path: &Path) -> anyhow::Result<()> {
        let context = || format!("write {}", path.display());
        let mut writer = csv::Writer::from_path(path).with_context(context)?;
        let names = self.observation_names.iter().chain(&self.action_names);
        let header = ["step", "time"]
            .into_iter()
            .chain(names.map(String::as_str))
            .chain(["reward", "return"]);
        writer.write_record(header).with_context(context)?;
        for t in 0..self.observations.len() {
            writer.write_record(self.row(t)).with_context(context)?;
        }
        writer.flush().with_context(context)
    }

    /// Row `t` of the CSV.
    fn row(&self, t: usize) -> Vec<String> {
        let mut row = vec![t.to_string(), self.time(t).to_string()];
        row.extend(self.policy_observation(t).iter().map(f32::to_string));
        match (self.actions.get(t), self.rewards.get(t)) {
            (Some(action), Some(reward)) => {
                row.extend(action.iter().map(f64::to_string));
                row.extend([reward.to_string(), self.returns[t + 1].to_string()]);
            }
            _ => row.resize(row.len() + self.action_names.len() + 2, String::new()),
        }
        row
    }
}
