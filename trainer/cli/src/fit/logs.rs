//! The run's CSV logs as `trainer fit` writes them: episodes.csv (one row per training episode),
//! losses.csv (every `--log-interval` updates) and evals.csv (one row per evaluation, with the
//! training seconds so far, over all sessions of the run).

use crate::csv_log::{self, CsvLog};
use crate::run_dir::RunDir;
use crate::stats;
use sac::StepReport;
use std::time::Instant;

/// Statistics of one deterministic evaluation.
pub struct EvalSummary {
    /// Mean return.
    pub mean: f64,
    /// Population standard deviation of the returns (`stats::mean_std`).
    pub std: f64,
    /// Lowest return.
    pub min: f64,
    /// Highest return.
    pub max: f64,
}

impl EvalSummary {
    fn of(returns: &[f64]) -> EvalSummary {
        let (mean, std) = stats::mean_std(returns);
        EvalSummary {
            mean,
            std,
            min: returns.iter().copied().fold(f64::INFINITY, f64::min),
            max: returns.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// The evals.csv row.
    fn row(&self, step: u64, wall_clock_s: f64) -> Vec<String> {
        [
            step as f64,
            self.mean,
            self.std,
            self.min,
            self.max,
            wall_clock_s,
        ]
        .iter()
        .map(|v| v.to_string())
        .collect()
    }
}

/// A loss that may be absent, as a CSV field (empty when absent).
fn fmt_opt(v: Option<f32>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// The run's logs, open for appending.
pub struct RunLogs {
    episodes: CsvLog,
    losses: CsvLog,
    evals: CsvLog,
    /// When this `trainer fit` started, and the training seconds of the sessions before it (the
    /// last kept evals.csv row's wall_clock_s on resume).
    clock: (Instant, f64),
}

impl RunLogs {
    /// Opens the logs of `dir`, on resume cut back to `resume_step` (see [`CsvLog::open`]).
    pub fn open(dir: &RunDir, resume_step: Option<u64>) -> anyhow::Result<RunLogs> {
        let evals_path = dir.evals();
        let evals = CsvLog::open(
            &evals_path,
            &[
                "step",
                "mean_return",
                "std_return",
                "min_return",
                "max_return",
                "wall_clock_s",
            ],
            resume_step,
        )?;
        let before = resume_step
            .and_then(|_| csv_log::last_value(&evals_path, "wall_clock_s"))
            .unwrap_or(0.0);
        Ok(RunLogs {
            episodes: CsvLog::open(
                &dir.episodes(),
                &["step", "episode", "return", "length", "running_mean_30"],
                resume_step,
            )?,
            losses: CsvLog::open(
                &dir.losses(),
                &[
                    "step",
                    "critic_loss",
                    "actor_loss",
                    "value_loss",
                    "temperature_loss",
                    "alpha",
                    "entropy",
                ],
                resume_step,
            )?,
            evals,
            clock: (Instant::now(), before),
        })
    }

    /// Seconds of training so far, over all sessions of the run.
    fn wall_clock_s(&self) -> f64 {
        self.clock.1 + self.clock.0.elapsed().as_secs_f64()
    }

    /// Writes the evals.csv row of an evaluation at `step` (to disk at once); returns its summary.
    pub fn evaluation(&mut self, step: u64, returns: &[f64]) -> anyhow::Result<EvalSummary> {
        let summary = EvalSummary::of(returns);
        let wall_clock_s = self.wall_clock_s();
        self.evals.row(&summary.row(step, wall_clock_s))?;
        self.evals.flush()?;
        Ok(summary)
    }

    /// Flushes every log to disk.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.episodes.flush()?;
        self.losses.flush()?;
        self.evals.flush()
    }

    /// Logs a step: its episode's row if one ended, its losses every `log_interval` steps.
    pub fn record(&mut self, report: &StepReport, log_interval: u64) -> anyhow::Result<()> {
        if let Some(e) = report.episode {
            self.episodes.row(&[
                report.step.to_string(),
                e.index.to_string(),
                e.ret.to_string(),
                e.length.to_string(),
                e.running_mean.to_string(),
            ])?;
        }
        let log_step = report.step.is_multiple_of(log_interval.max(1));
        if let (Some(l), true) = (report.losses, log_step) {
            self.losses.row(&[
                report.step.to_string(),
                l.critic.to_string(),
                l.actor.to_string(),
                fmt_opt(l.value),
                fmt_opt(l.temperature),
                l.alpha.to_string(),
                l.entropy.to_string(),
            ])?;
        }
        // on disk at least every --log-interval steps (episodes of the warm-up included)
        if log_step {
            self.flush()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_logs_reach_the_disk_every_log_interval_steps() {
        let (_guard, run) = crate::run_dir::scratch();
        let mut logs = RunLogs::open(&run, None).unwrap();
        let episode = |step| StepReport {
            step,
            losses: None,
            episode: Some(sac::EpisodeEnd {
                index: step / 100,
                ret: -1.0,
                length: 100,
                running_mean: -1.0,
            }),
        };
        let lines = || {
            std::fs::read_to_string(run.episodes())
                .unwrap()
                .lines()
                .count()
        };
        logs.record(&episode(150), 100).unwrap();
        assert!(lines() <= 1, "written before step 200");
        // a warm-up step (no losses row) at a multiple of --log-interval: both rows on disk
        logs.record(&episode(200), 100).unwrap();
        assert_eq!(lines(), 3);
    }
}
