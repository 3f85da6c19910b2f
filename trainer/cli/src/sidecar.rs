//! The JSON record `trainer export` writes beside a policy file: where the policy came from (the
//! effective config, seed, steps, training wall-clock) and how it scored.

use crate::best::{Snapshot, Validation};
use crate::csv_log::read_columns;
use crate::eval::Evaluation;
use crate::export::EnvironmentRecord;
use crate::run_dir::RunDir;
use crate::selection::{Checkpoint, Chosen};
use anyhow::Context;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One row of the run's evals.csv: the trainer's own deterministic evaluation at a step.
#[derive(Clone, Debug, Serialize)]
pub struct TrainingEvaluation {
    /// Environment step of the evaluation.
    pub step: u64,
    /// Mean return.
    pub mean: f64,
    /// Standard deviation of the returns.
    pub std: f64,
    /// Lowest return.
    pub min: f64,
    /// Highest return.
    pub max: f64,
    /// Training seconds up to this evaluation (absent in runs logged before the column existed).
    pub wall_clock_s: Option<f64>,
}

/// The sidecar's contents.
#[derive(Clone, Debug, Serialize)]
pub struct Sidecar {
    /// The policy file's name (the sidecar sits in the same folder).
    pub policy: String,
    /// The policy file's size in bytes.
    pub policy_bytes: usize,
    /// `trainer` version that exported it.
    pub trainer_version: &'static str,
    /// The run's effective configuration (config.toml).
    pub config: sac::Config,
    /// The run's seed.
    pub seed: u64,
    /// Environment steps the policy was trained for.
    pub steps: u64,
    /// The run's checkpoint it was exported from: latest, best or robust (on the validation episodes).
    pub checkpoint: Checkpoint,
    /// The k of the robust score, validation mean − k · std (robust only).
    pub spread: Option<f64>,
    /// The steps of the evaluated actors whose weight average it is (empty: no average).
    pub averaged_steps: Vec<u64>,
    /// The chosen actor's validation score (seeds 1_000_000_000 + i); null for the latest
    /// checkpoint and for an average.
    pub validation: Option<Validation>,
    /// Training seconds up to the exported step, when evals.csv recorded them at that step.
    pub wall_clock_s: Option<f64>,
    /// The FMU and the variables the policy reads and drives.
    pub environment: EnvironmentRecord,
    /// The trainer's evaluations up to the exported step (its networks, seeds of the eval stream).
    pub training_evaluations: Vec<TrainingEvaluation>,
    /// `trainer eval` of the exported file through policy-runtime, when export was asked for it.
    pub evaluation: Option<Evaluation>,
}

impl Sidecar {
    /// The record of `snapshot`'s policy written as `policy_file` (`bytes` long) from `run_dir`.
    pub fn new(
        snapshot: &Snapshot,
        chosen: Chosen,
        run_dir: &RunDir,
        environment: &EnvironmentRecord,
        policy_file: &Path,
        bytes: usize,
        evaluation: Option<Evaluation>,
    ) -> anyhow::Result<Sidecar> {
        let steps = snapshot.steps;
        let training_evaluations: Vec<TrainingEvaluation> = training_evaluations(&run_dir.evals())?
            .into_iter()
            .filter(|e| e.step <= steps)
            .collect();
        let wall_clock_s = training_evaluations
            .iter()
            .find(|e| e.step == steps)
            .and_then(|e| e.wall_clock_s);
        Ok(Sidecar {
            policy: policy_file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            policy_bytes: bytes,
            trainer_version: env!("CARGO_PKG_VERSION"),
            config: snapshot.config.clone(),
            seed: snapshot.config.seed,
            steps,
            checkpoint: chosen.checkpoint,
            spread: chosen.spread,
            averaged_steps: chosen.averaged_steps,
            validation: snapshot.validation,
            wall_clock_s,
            environment: environment.clone(),
            training_evaluations,
            evaluation,
        })
    }

    /// `<policy>.json`: the policy file's path with its extension replaced.
    pub fn path_for(policy_file: &Path) -> PathBuf {
        policy_file.with_extension("json")
    }

    /// Writes the record as pretty JSON, through a temporary file and a rename.
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let text = serde_json::to_string_pretty(self)? + "\n";
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, text).with_context(|| format!("write {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("write {}", path.display()))
    }
}

/// The rows of an evals.csv (none when the run never evaluated).
fn training_evaluations(path: &Path) -> anyhow::Result<Vec<TrainingEvaluation>> {
    if !path.exists() {
        return Ok(vec![]);
    }
    let columns = [
        "step",
        "mean_return",
        "std_return",
        "min_return",
        "max_return",
    ];
    let c = read_columns(path, &columns)?;
    let wall = read_columns(path, &["wall_clock_s"]).ok();
    Ok((0..c[0].len())
        .map(|i| TrainingEvaluation {
            step: c[0][i] as u64,
            mean: c[1][i],
            std: c[2][i],
            min: c[3][i],
            max: c[4][i],
            wall_clock_s: wall.as_ref().map(|w| w[0][i]).filter(|v| v.is_finite()),
        })
        .collect())
}
