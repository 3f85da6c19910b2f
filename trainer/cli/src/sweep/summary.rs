//! What a sweep measured: per run, the final return and the area under its learning curve; per grid
//! point, their mean and standard deviation over seeds; all of it as a Markdown table.
//!
//! ```text
//! final return  = mean_return of the run's last deterministic evaluation (evals.csv), or, for a
//!                 run without evaluations, the running mean of its last 30 training episodes
//! AUC           = (1 / (s_n - s_1)) sum_k (s_(k+1) - s_k) (R_k + R_(k+1)) / 2
//!                 trapezoid over the training episodes (s_k: step at the end of episode k, R_k its
//!                 return), normalised by the span: the run's average return while it learned
//! mean, std     = over the point's runs that finished (std with ddof = 0, as numpy's default)
//! ```

use crate::csv_log::read_columns;
use crate::run_dir::RunDir;
use crate::stats::mean_std;

/// One finished run's learning curve and final evaluation.
#[derive(Clone, Debug)]
pub struct RunCurve {
    /// Environment step at the end of each training episode.
    pub steps: Vec<f64>,
    /// Return of each training episode.
    pub returns: Vec<f64>,
    /// Running mean of the last 30 training returns, per episode.
    pub running_mean: Vec<f64>,
    /// Mean return of the last deterministic evaluation, if the run made any.
    pub final_evaluation: Option<f64>,
}

impl RunCurve {
    /// Reads episodes.csv and evals.csv of a `trainer fit` run folder.
    pub fn read(run_dir: &RunDir) -> anyhow::Result<RunCurve> {
        let episodes = run_dir.episodes();
        let columns = read_columns(&episodes, &["step", "return", "running_mean_30"])?;
        let [steps, returns, running_mean]: [Vec<f64>; 3] =
            columns.try_into().expect("three columns asked");
        if steps.is_empty() {
            anyhow::bail!("{}: no episode finished", episodes.display());
        }
        let evals_path = run_dir.evals();
        let final_evaluation = if evals_path.exists() {
            read_columns(&evals_path, &["mean_return"])?[0]
                .last()
                .copied()
        } else {
            None
        };
        Ok(RunCurve {
            steps,
            returns,
            running_mean,
            final_evaluation,
        })
    }

    /// The final return (see the module's definition) and whether it came from an evaluation.
    pub fn final_return(&self) -> (f64, bool) {
        match self.final_evaluation {
            Some(value) => (value, true),
            None => (self.running_mean.last().copied().unwrap_or(f64::NAN), false),
        }
    }

    /// The area under the curve of training returns over steps, divided by the step span.
    pub fn area_under_curve(&self) -> f64 {
        let span = self.steps.last().unwrap_or(&0.0) - self.steps.first().unwrap_or(&0.0);
        if span <= 0.0 {
            return self.returns.first().copied().unwrap_or(f64::NAN);
        }
        let pairs = self.steps.windows(2).zip(self.returns.windows(2));
        pairs
            .map(|(s, r)| (s[1] - s[0]) * (r[0] + r[1]) / 2.0)
            .sum::<f64>()
            / span
    }
}

/// A grid point's runs: the ones that finished, and why the others did not.
pub struct PointRuns {
    /// The point's label.
    pub label: String,
    /// Runs that finished, with their seed.
    pub curves: Vec<(u64, RunCurve)>,
    /// Runs that failed: seed and reason.
    pub failures: Vec<(u64, String)>,
    /// Runs that have not finished yet (not started, running, interrupted): seed and state.
    pub missing: Vec<(u64, String)>,
}

/// The Markdown table of a sweep.
pub fn table(title: &str, points: &[PointRuns]) -> String {
    let mut out = format!("# {title}\n\n| setting | runs | final return (mean ± std) | AUC (mean ± std) |\n|---|---|---|---|\n");
    let mut any_training_fallback = false;
    for point in points {
        let runs = point.curves.len() + point.failures.len() + point.missing.len();
        let finals: Vec<(f64, bool)> = point.curves.iter().map(|(_, c)| c.final_return()).collect();
        let aucs: Vec<f64> = point
            .curves
            .iter()
            .map(|(_, c)| c.area_under_curve())
            .collect();
        let (final_mean, final_std) = mean_std(&finals.iter().map(|f| f.0).collect::<Vec<_>>());
        let (auc_mean, auc_std) = mean_std(&aucs);
        let marker = if finals.iter().any(|f| !f.1) { "*" } else { "" };
        any_training_fallback |= !marker.is_empty();
        let cell = |n: usize, mean: f64, std: f64| {
            if n == 0 {
                "—".to_string()
            } else {
                format!("{mean:.1} ± {std:.1}")
            }
        };
        out += &format!(
            "| {} | {}/{runs} | {}{marker} | {} |\n",
            point.label,
            point.curves.len(),
            cell(finals.len(), final_mean, final_std),
            cell(aucs.len(), auc_mean, auc_std)
        );
    }
    out += "\nFinal return: the mean return of each run's last deterministic evaluation";
    if any_training_fallback {
        out += " (*: some runs made none; for those, the running mean of their last 30 training episodes)";
    }
    out += ". AUC: the area under the training-return curve over environment steps, divided by the step span \
            (the average return while learning). Mean and std (ddof = 0) over the runs that finished.\n";
    type Runs = fn(&PointRuns) -> &Vec<(u64, String)>;
    let listed: [(&str, Runs); 2] = [
        ("Failed runs", |p| &p.failures),
        ("Missing runs", |p| &p.missing),
    ];
    for (heading, runs) in listed {
        let lines: Vec<String> = points
            .iter()
            .flat_map(|p| {
                runs(p)
                    .iter()
                    .map(move |(seed, why)| format!("- {} seed {seed}: {why}", p.label))
            })
            .collect();
        if !lines.is_empty() {
            out += &format!("\n{heading}:\n\n{}\n", lines.join("\n"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(steps: &[f64], returns: &[f64], evaluation: Option<f64>) -> RunCurve {
        RunCurve {
            steps: steps.to_vec(),
            returns: returns.to_vec(),
            running_mean: returns.to_vec(),
            final_evaluation: evaluation,
        }
    }

    #[test]
    fn area_under_curve_is_the_trapezoid_over_the_span() {
        // (100 - 0)(0 + 10)/2 + (300 - 100)(10 + 10)/2 = 500 + 2000, over a span of 300
        assert_eq!(
            curve(&[0.0, 100.0, 300.0], &[0.0, 10.0, 10.0], None).area_under_curve(),
            2500.0 / 300.0
        );
        assert_eq!(curve(&[200.0], &[-7.0], None).area_under_curve(), -7.0);
    }

    #[test]
    fn final_return_prefers_the_evaluation() {
        assert_eq!(
            curve(&[1.0, 2.0], &[1.0, 3.0], Some(5.0)).final_return(),
            (5.0, true)
        );
        assert_eq!(
            curve(&[1.0, 2.0], &[1.0, 3.0], None).final_return(),
            (3.0, false)
        );
    }

    #[test]
    fn table_lists_points_and_failures() {
        let points = [
            PointRuns {
                label: "gamma=0.9".into(),
                curves: vec![(0, curve(&[1.0, 2.0], &[1.0, 3.0], Some(4.0)))],
                failures: vec![],
                missing: vec![(1, "not started".into())],
            },
            PointRuns {
                label: "gamma=0.99".into(),
                curves: vec![],
                failures: vec![(0, "exit status 1".into())],
                missing: vec![],
            },
        ];
        let text = table("Sweep", &points);
        assert!(
            text.contains("| gamma=0.9 | 1/2 | 4.0 ± 0.0 | 2.0 ± 0.0 |"),
            "{text}"
        );
        assert!(text.contains("| gamma=0.99 | 0/1 | — | — |"), "{text}");
        assert!(
            text.contains("- gamma=0.99 seed 0: exit status 1"),
            "{text}"
        );
        assert!(
            text.contains("Missing runs:\n\n- gamma=0.9 seed 1: not started"),
            "{text}"
        );
    }
}
