//! Which actor of a run `trainer export` writes, chosen on the validation episodes of `trainer
//! fit` only (seeds 1e9 + i, never the test seeds): the last checkpoint, the highest validation
//! mean (best.bin), the highest mean − k · std over every evaluated actor (actors/), or the
//! evaluated actor of a named step (chosen elsewhere, e.g. on more validation episodes); any of
//! them optionally replaced by the weight average of the N evaluated actors that end at it.

use crate::best::{self, Snapshot};
use crate::run_dir::RunDir;
use anyhow::{bail, Context};
use clap::Args;
use sac::actor::Actor;
use serde::Serialize;
use std::path::PathBuf;

/// The k of the robust score when `--spread` is not given.
const DEFAULT_SPREAD: f64 = 1.0;

/// Which of a run's checkpoints `trainer export` reads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Checkpoint {
    /// checkpoint.bin: the run's last step.
    #[default]
    Latest,
    /// best.bin: the step with the highest validation mean.
    Best,
    /// actors/STEP.bin with the highest validation mean − k · std (k: `--spread`, default 1).
    Robust,
    /// actors/STEP.bin of the step `--step` names.
    Step,
}

/// How `trainer export` chooses the actor.
#[derive(Args, Clone, Debug)]
pub struct Selection {
    /// latest: checkpoint.bin, the last step; best: best.bin, the step with the highest mean on
    /// the validation episodes of `trainer fit`; robust: the evaluated actor (actors/) with the
    /// highest validation mean − k · std; step: the evaluated actor of `--step`.
    #[arg(long, value_enum, default_value_t = Checkpoint::Latest)]
    pub checkpoint: Checkpoint,
    /// The k of `--checkpoint robust` (default 1).
    #[arg(long, value_name = "K")]
    pub spread: Option<f64>,
    /// The step of `--checkpoint step` (an evaluation's step: actors/STEP.bin).
    #[arg(long, value_name = "STEP")]
    pub step: Option<u64>,
    /// Export the weight average of the N evaluated actors (actors/) that end at the chosen step.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub average: u64,
}

/// What was chosen, as the sidecar records it.
#[derive(Clone, Debug, Serialize)]
pub struct Chosen {
    /// The checkpoint the choice started from.
    pub checkpoint: Checkpoint,
    /// The k of the robust score (robust only).
    pub spread: Option<f64>,
    /// The steps of the evaluated actors averaged (empty when none were).
    pub averaged_steps: Vec<u64>,
}

/// The run's actor that `selection` names, and the record of the choice.
pub fn choose(run_dir: &RunDir, selection: &Selection) -> anyhow::Result<(Snapshot, Chosen)> {
    let spread = match (selection.checkpoint, selection.spread) {
        (Checkpoint::Robust, k) => Some(k.unwrap_or(DEFAULT_SPREAD)),
        (_, Some(_)) => bail!("--spread is the k of --checkpoint robust; it means nothing here"),
        (_, None) => None,
    };
    if let Some(k) = spread.filter(|k| !k.is_finite() || *k < 0.0) {
        bail!("--spread {k}: must be a finite number >= 0");
    }
    let snapshot = match (selection.checkpoint, selection.step) {
        (Checkpoint::Step, Some(step)) => evaluated_at(run_dir, step)?,
        (Checkpoint::Step, None) => bail!("--checkpoint step needs --step STEP"),
        (_, Some(_)) => bail!("--step is the step of --checkpoint step; it means nothing here"),
        (Checkpoint::Latest, None) => Snapshot::latest(run_dir)?,
        (Checkpoint::Best, None) => best::read(&run_dir.best())?,
        (Checkpoint::Robust, None) => robust(run_dir, spread.unwrap_or(DEFAULT_SPREAD))?,
    };
    let (snapshot, averaged_steps) = match selection.average {
        1 => (snapshot, vec![]),
        n => average_ending_at(run_dir, snapshot, n as usize)?,
    };
    let chosen = Chosen {
        checkpoint: selection.checkpoint,
        spread,
        averaged_steps,
    };
    Ok((snapshot, chosen))
}

/// The evaluated actors of the run, (step, path) in step order.
fn evaluated_actors(run_dir: &RunDir) -> anyhow::Result<Vec<(u64, PathBuf)>> {
    let folder = run_dir.actors();
    let entries = std::fs::read_dir(&folder).with_context(|| {
        format!(
            "{}: no evaluated actors (runs from this version on keep one per evaluation)",
            folder.display()
        )
    })?;
    let mut actors = vec![];
    for entry in entries {
        let path = entry?.path();
        let step = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_suffix(".bin"))
            .and_then(|n| n.parse::<u64>().ok());
        if let Some(step) = step {
            actors.push((step, path));
        }
    }
    actors.sort();
    if actors.is_empty() {
        bail!("{}: no evaluated actors in it", folder.display());
    }
    Ok(actors)
}

/// The evaluated actor of `step`, refused by name when no evaluation was at that step.
fn evaluated_at(run_dir: &RunDir, step: u64) -> anyhow::Result<Snapshot> {
    let actors = evaluated_actors(run_dir)?;
    match actors.iter().find(|(s, _)| *s == step) {
        Some((_, path)) => best::read(path),
        None => bail!(
            "--step {step}: no evaluated actor at that step in {} (evaluated steps {}..={})",
            run_dir.actors().display(),
            actors[0].0,
            actors[actors.len() - 1].0
        ),
    }
}

/// The evaluated actor with the highest validation mean − k · std (the earliest of a tie).
fn robust(run_dir: &RunDir, k: f64) -> anyhow::Result<Snapshot> {
    let mut kept: Option<(f64, Snapshot)> = None;
    for (_, path) in evaluated_actors(run_dir)? {
        let snapshot = best::read(&path)?;
        let v = snapshot
            .validation
            .with_context(|| format!("{}: no validation score", path.display()))?;
        let score = v.mean - k * v.std;
        if kept.as_ref().is_none_or(|(s, _)| score > *s) {
            kept = Some((score, snapshot));
        }
    }
    Ok(kept.expect("evaluated_actors is never empty").1)
}

/// φ̄ over the `n` evaluated actors whose last is `end`'s step, with `end`'s config and step.
fn average_ending_at(
    run_dir: &RunDir,
    end: Snapshot,
    n: usize,
) -> anyhow::Result<(Snapshot, Vec<u64>)> {
    let actors = evaluated_actors(run_dir)?;
    let upto = actors.partition_point(|(step, _)| *step <= end.steps);
    if upto == 0 || actors[upto - 1].0 != end.steps {
        bail!(
            "{}: no evaluated actor at step {}, where the average must end",
            run_dir.actors().display(),
            end.steps
        );
    }
    if upto < n {
        bail!(
            "--average {n}: only {upto} evaluated actors up to step {} in {}",
            end.steps,
            run_dir.actors().display()
        );
    }
    let window = &actors[upto - n..upto];
    let loaded = window
        .iter()
        .map(|(_, path)| best::read(path).map(|s| s.actor))
        .collect::<anyhow::Result<Vec<Actor>>>()?;
    let actor = Actor::averaged(&loaded).context("the evaluated actors differ in shape")?;
    let steps = window.iter().map(|(step, _)| *step).collect();
    let snapshot = Snapshot {
        actor,
        validation: None,
        ..end
    };
    Ok((snapshot, steps))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::best::{keep_evaluated, Validation};
    use sac::{Config, Trainer};

    /// A run folder with one evaluated actor per (step, mean, std), each from its own seed.
    fn run_with(scores: &[(u64, f64, f64)]) -> (tempfile::TempDir, RunDir, Vec<Trainer>) {
        let (guard, dir) = crate::run_dir::scratch();
        let trainers = scores
            .iter()
            .map(|&(step, mean, std)| {
                let config = Config {
                    buffer_size: 10,
                    seed: step,
                    ..Config::default()
                };
                let trainer = Trainer::new(config, 3, 1);
                let validation = Validation {
                    step,
                    episodes: 4,
                    mean,
                    std,
                };
                keep_evaluated(&dir, &trainer, validation).unwrap();
                trainer
            })
            .collect();
        (guard, dir, trainers)
    }

    fn selection(checkpoint: Checkpoint, spread: Option<f64>, average: u64) -> Selection {
        Selection {
            checkpoint,
            spread,
            step: None,
            average,
        }
    }

    fn step(step: Option<u64>) -> Selection {
        Selection {
            step,
            ..selection(Checkpoint::Step, None, 1)
        }
    }

    fn params(trainer: &Trainer) -> &[f32] {
        &trainer.agent().actor().network().params
    }

    #[test]
    fn robust_is_the_argmax_of_mean_minus_k_std() {
        let scores = [(10, 100.0, 1.0), (20, 150.0, 60.0), (30, 120.0, 5.0)];
        let (_guard, dir, trainers) = run_with(&scores);
        let (k1, chosen) = choose(&dir, &selection(Checkpoint::Robust, None, 1)).unwrap();
        assert_eq!((k1.steps, chosen.spread), (30, Some(1.0)));
        assert_eq!(k1.actor.network().params, params(&trainers[2]));
        let (k0, _) = choose(&dir, &selection(Checkpoint::Robust, Some(0.0), 1)).unwrap();
        assert_eq!(k0.steps, 20);
        let (k50, _) = choose(&dir, &selection(Checkpoint::Robust, Some(50.0), 1)).unwrap();
        assert_eq!(k50.steps, 10);
    }

    #[test]
    fn the_average_is_the_mean_of_the_window_ending_at_the_chosen_step() {
        let scores = [(10, 1.0, 0.0), (20, 3.0, 0.0), (30, 2.0, 0.0)];
        let (_guard, dir, trainers) = run_with(&scores);
        let (average, chosen) = choose(&dir, &selection(Checkpoint::Robust, None, 2)).unwrap();
        assert_eq!(chosen.averaged_steps, [10, 20]);
        assert_eq!((average.steps, average.validation), (20, None));
        let expected: Vec<f32> = params(&trainers[0])
            .iter()
            .zip(params(&trainers[1]))
            .map(|(&a, &b)| ((f64::from(a) + f64::from(b)) / 2.0) as f32)
            .collect();
        assert_eq!(average.actor.network().params, expected);
        let error = choose(&dir, &selection(Checkpoint::Robust, None, 3))
            .err()
            .unwrap();
        assert!(
            error
                .to_string()
                .contains("--average 3: only 2 evaluated actors up to step 20"),
            "{error}"
        );
    }

    #[test]
    fn step_is_the_evaluated_actor_of_that_step() {
        let scores = [(10, 1.0, 0.0), (20, 3.0, 0.0), (30, 2.0, 0.0)];
        let (_guard, dir, trainers) = run_with(&scores);
        let (chosen, record) = choose(&dir, &step(Some(10))).unwrap();
        assert_eq!((chosen.steps, record.checkpoint), (10, Checkpoint::Step));
        assert_eq!(chosen.actor.network().params, params(&trainers[0]));
        let error = choose(&dir, &step(Some(15))).err().unwrap().to_string();
        assert!(
            error.contains("--step 15: no evaluated actor at that step")
                && error.contains("(evaluated steps 10..=30)"),
            "{error}"
        );
        let error = choose(&dir, &step(None)).err().unwrap().to_string();
        assert!(
            error.contains("--checkpoint step needs --step STEP"),
            "{error}"
        );
        let best_with_step = Selection {
            step: Some(10),
            ..selection(Checkpoint::Best, None, 1)
        };
        let error = choose(&dir, &best_with_step).err().unwrap().to_string();
        assert!(
            error.contains("--step is the step of --checkpoint step"),
            "{error}"
        );
    }

    #[test]
    fn meaningless_or_impossible_choices_are_refused_by_name() {
        let (_guard, dir) = crate::run_dir::scratch();
        let error = choose(&dir, &selection(Checkpoint::Latest, Some(1.0), 1))
            .err()
            .unwrap();
        assert!(
            error
                .to_string()
                .contains("--spread is the k of --checkpoint robust"),
            "{error}"
        );
        let error = choose(&dir, &selection(Checkpoint::Robust, Some(-1.0), 1))
            .err()
            .unwrap();
        assert!(
            error
                .to_string()
                .contains("--spread -1: must be a finite number >= 0"),
            "{error}"
        );
        let error = choose(&dir, &selection(Checkpoint::Robust, None, 1))
            .err()
            .unwrap();
        assert!(
            format!("{error:#}").contains("actors: no evaluated actors"),
            "{error:#}"
        );
    }
}
