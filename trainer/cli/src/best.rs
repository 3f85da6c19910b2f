//! The run's best checkpoint, chosen on validation episodes only: after each evaluation of
//! `trainer fit` (deterministic episodes with seeds `EVAL_SEED_BASE + i`, `eval_episodes` of
//! them) whose mean beats the kept one, the actor is written to `best.bin` (temporary file +
//! rename) with its step, validation score and config. The file holds no replay buffer or
//! critics: it is what `trainer export --checkpoint best` needs, 0.86 MB for the Hopper's
//! 256 x 256 actor (its parameters and their Adam state) against 143 MB for a full checkpoint at
//! 1M steps. The kept score is read back from the file, so a resumed run keeps it.

use crate::run_dir::RunDir;
use anyhow::{bail, Context};
use sac::actor::Actor;
use sac::{Config, Trainer};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

const MAGIC: &[u8; 8] = b"SACBEST1";

/// The validation score of one evaluation: mean and spread of its deterministic returns.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// Environment step of the evaluation.
    pub step: u64,
    /// Validation episodes (seeds `EVAL_SEED_BASE + 0 ..`).
    pub episodes: usize,
    /// Mean return.
    pub mean: f64,
    /// Standard deviation of the returns (ddof = 0).
    pub std: f64,
}

/// An actor to export, the config it was trained with, its step, and its score when it is the best.
pub struct Snapshot {
    /// The policy network.
    pub actor: Actor,
    /// The run's configuration at that step.
    pub config: Config,
    /// Environment steps trained.
    pub steps: u64,
    /// Its validation score (the best's; none for the latest checkpoint).
    pub validation: Option<Validation>,
}

/// best.bin's contents after the magic.
#[derive(Serialize, Deserialize)]
struct BestFile {
    validation: Validation,
    config: String,
    actor: Actor,
}

fn bincode_config() -> impl bincode::config::Config {
    bincode::config::standard().with_fixed_int_encoding()
}

impl Snapshot {
    /// checkpoint.bin's actor: the run's last step.
    pub fn latest(run_dir: &RunDir) -> anyhow::Result<Snapshot> {
        let trainer = Trainer::load(&run_dir.checkpoint())?;
        Ok(Snapshot {
            actor: trainer.agent().actor().clone(),
            steps: trainer.steps(),
            config: trainer.config,
            validation: None,
        })
    }
}

/// Reads a best.bin or an actors/STEP.bin.
pub fn read(path: &Path) -> anyhow::Result<Snapshot> {
    let bytes = std::fs::read(path).with_context(|| match path.exists() {
        true => format!("read {}", path.display()),
        false => format!(
            "{} not found: the run has no evaluation yet (eval_interval > 0 writes it)",
            path.display()
        ),
    })?;
    let body = bytes
        .strip_prefix(MAGIC)
        .with_context(|| format!("{}: not a best checkpoint (bad magic)", path.display()))?;
    let (file, read): (BestFile, usize) = bincode::serde::decode_from_slice(body, bincode_config())
        .with_context(|| format!("{}: damaged", path.display()))?;
    if read != body.len() {
        bail!("{}: {} trailing bytes", path.display(), body.len() - read);
    }
    Ok(Snapshot {
        actor: file.actor,
        config: Config::from_toml(&file.config).with_context(|| path.display().to_string())?,
        steps: file.validation.step,
        validation: Some(file.validation),
    })
}

/// A run's kept best: its score, read from best.bin once per session and updated by every
/// evaluation that replaces it (only this process writes the file).
#[derive(Debug)]
pub struct KeptBest {
    score: Option<Validation>,
}

impl KeptBest {
    /// The score of the run's best.bin, if it has one (a damaged or foreign file is refused).
    pub fn read(run_dir: &RunDir) -> anyhow::Result<KeptBest> {
        let path = run_dir.best();
        let score = match path.exists() {
            true => read(&path)?.validation,
            false => None,
        };
        Ok(KeptBest { score })
    }

    /// The kept best's score.
    pub fn score(&self) -> Option<&Validation> {
        self.score.as_ref()
    }

    /// Keeps `trainer`'s actor as the run's best when `validation` has a higher mean than the
    /// kept one (a tie keeps the earlier); returns whether it did.
    pub fn keep_if_better(
        &mut self,
        run_dir: &RunDir,
        trainer: &Trainer,
        validation: Validation,
    ) -> anyhow::Result<bool> {
        if self.score.is_some_and(|best| best.mean >= validation.mean) {
            return Ok(false);
        }
        write(&run_dir.best(), trainer, validation)?;
        self.score = Some(validation);
        Ok(true)
    }
}

/// Keeps `trainer`'s actor as actors/STEP.bin of the run, with its `validation`.
pub fn keep_evaluated(
    run_dir: &RunDir,
    trainer: &Trainer,
    validation: Validation,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(run_dir.actors())
        .with_context(|| format!("create {}", run_dir.actors().display()))?;
    write(
        &run_dir.evaluated_actor(validation.step),
        trainer,
        validation,
    )
}

/// Writes `trainer`'s actor and `validation` to `path` in best.bin's format, atomically.
fn write(path: &Path, trainer: &Trainer, validation: Validation) -> anyhow::Result<()> {
    let file = BestFile {
        validation,
        config: trainer.config.to_toml(),
        actor: trainer.agent().actor().clone(),
    };
    let body = bincode::serde::encode_to_vec(&file, bincode_config())?;
    let tmp = path.with_extension("tmp");
    let write = || -> std::io::Result<()> {
        let mut out = std::fs::File::create(&tmp)?;
        out.write_all(MAGIC)?;
        out.write_all(&body)?;
        out.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().with_context(|| format!("write {}", path.display()))
}

/// Refuses a new run in a folder whose best.bin came from a run with another config (left by a
/// run stopped before its first checkpoint); the same learning (its schedule and thread count
/// may differ: [`crate::settings::same_learning`]) is the same run started again.
pub fn refuse_foreign(run_dir: &RunDir, config: &Config) -> anyhow::Result<()> {
    let path = run_dir.best();
    if path.exists() && !crate::settings::same_learning(&read(&path)?.config, config) {
        bail!(
            "{} is there without a checkpoint, from a run with another config: remove it, or use another --run-dir",
            path.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_higher_mean_replaces_the_kept_best() {
        let (_guard, dir) = crate::run_dir::scratch();
        let config = Config {
            buffer_size: 10,
            ..Config::default()
        };
        let trainer = Trainer::new(config, 3, 1);
        let score = |step, mean| Validation {
            step,
            episodes: 2,
            mean,
            std: 1.0,
        };
        let mut kept = KeptBest::read(&dir).unwrap();
        let mut keep = |v| kept.keep_if_better(&dir, &trainer, v).unwrap();
        assert!(keep(score(100, -5.0)));
        let bytes = std::fs::read(dir.best()).unwrap();
        assert!(!keep(score(200, -7.0)));
        assert!(!keep(score(300, -5.0)));
        assert_eq!(std::fs::read(dir.best()).unwrap(), bytes);
        // a later session reads the kept score from the file
        let mut kept = KeptBest::read(&dir).unwrap();
        assert_eq!(kept.score(), Some(&score(100, -5.0)));
        assert!(!kept
            .keep_if_better(&dir, &trainer, score(350, -6.0))
            .unwrap());
        assert!(kept
            .keep_if_better(&dir, &trainer, score(400, -3.0))
            .unwrap());
        let best = read(&dir.best()).unwrap();
        assert_eq!((best.steps, best.validation), (400, Some(score(400, -3.0))));
        assert_eq!(
            best.actor.network().params,
            trainer.agent().actor().network().params
        );
    }

    #[test]
    fn a_damaged_best_is_refused_by_name() {
        let (_guard, dir) = crate::run_dir::scratch();
        let path = dir.best();
        std::fs::write(&path, b"SACBEST1\x01\x02").unwrap();
        let error = format!("{:#}", KeptBest::read(&dir).unwrap_err());
        assert!(error.contains("best.bin: damaged"), "{error}");
        std::fs::write(&path, b"nonsense").unwrap();
        let error = format!("{:#}", KeptBest::read(&dir).unwrap_err());
        assert!(error.contains("not a best checkpoint"), "{error}");
    }
}
