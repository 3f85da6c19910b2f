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

use super::grid::DEFAULTS;
use crate::csv_log::read_columns;
use crate::run_dir::RunDir;
use crate::stats::{difference_interval, mean_interval, mean_std, Interval};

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

/// A point's final returns and AUCs, one per finished run.
struct Measured {
    finals: Vec<(f64, bool)>,
    aucs: Vec<f64>,
}

impl Measured {
    fn of(point: &PointRuns) -> Measured {
        let curves = point.curves.iter().map(|(_, c)| c);
        Measured {
            finals: curves.clone().map(RunCurve::final_return).collect(),
            aucs: curves.map(RunCurve::area_under_curve).collect(),
        }
    }

    fn final_values(&self) -> Vec<f64> {
        self.finals.iter().map(|f| f.0).collect()
    }
}

/// The Markdown table of a sweep: per point, mean ± std and 95% t-intervals over seeds, and where
/// the sweep has a `defaults` point (one at a time), each point's difference from it with Welch's
/// 95% interval.
pub fn table(title: &str, points: &[PointRuns]) -> String {
    let measured: Vec<Measured> = points.iter().map(Measured::of).collect();
    let baseline = points.iter().position(|p| p.label == DEFAULTS);
    let mut out = format!("# {title}\n\n| setting | runs | final return (mean ± std) | AUC (mean ± std) | final return, 95% CI | AUC, 95% CI |");
    let mut rule = "|---|---|---|---|---|---|".to_string();
    if baseline.is_some() {
        out += " final − defaults, 95% CI | AUC − defaults, 95% CI |";
        rule += "---|---|";
    }
    out += &format!("\n{rule}\n");
    for (i, (point, m)) in points.iter().zip(&measured).enumerate() {
        let runs = point.curves.len() + point.failures.len() + point.missing.len();
        let finals = m.final_values();
        let marker = if m.finals.iter().any(|f| !f.1) {
            "*"
        } else {
            ""
        };
        out += &format!(
            "| {} | {}/{runs} | {}{marker} | {} | {} | {} |",
            point.label,
            point.curves.len(),
            spread(&finals),
            spread(&m.aucs),
            interval(&finals),
            interval(&m.aucs),
        );
        if let Some(b) = baseline {
            let against = &measured[b];
            let (final_cell, auc_cell) = match i == b {
                true => ("baseline".to_string(), "baseline".to_string()),
                false => (
                    difference(&finals, &against.final_values()),
                    difference(&m.aucs, &against.aucs),
                ),
            };
            out += &format!(" {final_cell} | {auc_cell} |");
        }
        out += "\n";
    }
    out + &footnotes(points, &measured, baseline.is_some())
}

/// `mean ± std` (ddof = 0), or — for no values.
fn spread(values: &[f64]) -> String {
    match values.is_empty() {
        true => "—".to_string(),
        false => {
            let (mean, std) = mean_std(values);
            format!("{mean:.1} ± {std:.1}")
        }
    }
}

/// `[low, high]` of the mean of `values`, or what stands for an interval it has not.
fn interval(values: &[f64]) -> String {
    mean_interval(values).map_or_else(|| no_interval(values.len()), bounds)
}

/// `+d [low, high]` of mean(a) - mean(b), or what stands for an interval it has not.
fn difference(a: &[f64], b: &[f64]) -> String {
    difference_interval(a, b).map_or_else(
        || no_interval(a.len().min(b.len())),
        |d| format!("{:+.1} {}", d.centre, bounds(d)),
    )
}

/// — for no run, `1 run` for one (an interval needs two).
fn no_interval(runs: usize) -> String {
    match runs {
        0 => "—".to_string(),
        n => format!("{n} run"),
    }
}

/// `[low, high]`.
fn bounds(i: Interval) -> String {
    let (low, high) = (i.centre - i.half_width, i.centre + i.half_width);
    format!("[{low:.1}, {high:.1}]")
}

/// What the columns mean, and the failed and missing runs.
fn footnotes(points: &[PointRuns], measured: &[Measured], with_baseline: bool) -> String {
    let mut out =
        "\nFinal return: the mean return of each run's last deterministic evaluation".to_string();
    if measured.iter().any(|m| m.finals.iter().any(|f| !f.1)) {
        out += " (*: some runs made none; for those, the running mean of their last 30 training episodes)";
    }
    out += ". AUC: the area under the training-return curve over environment steps, divided by the step span \
            (the average return while learning). Mean and std (ddof = 0) over the runs that finished; \
            95% CI: the t-interval of the mean over them (sample std, n − 1 degrees of freedom; none for one run).";
    if with_baseline {
        out += " − defaults: the difference of the means from the defaults point's, with Welch's 95% interval \
                (an interval that excludes 0 is a difference at this scale; one that contains 0 decides nothing).";
    }
    out += "\n";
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
    fn table_gives_t_intervals_and_welch_differences_from_the_defaults() {
        let point = |label: &str, finals: [f64; 3]| PointRuns {
            label: label.into(),
            curves: (0..3)
                .map(|seed| {
                    (
                        seed,
                        curve(&[0.0, 1.0], &[0.0, 0.0], Some(finals[seed as usize])),
                    )
                })
                .collect(),
            failures: vec![],
            missing: vec![],
        };
        let points = [
            point(DEFAULTS, [1.0, 2.0, 3.0]),
            point("tau=1", [4.0, 5.0, 6.0]),
        ];
        let text = table("Sweep", &points);
        // mean 2, s = 1: ± 4.3027 / sqrt(3) = ± 2.484; the difference 3 ± 2.7764 sqrt(2/3) = ± 2.267
        assert!(
            text.contains("| defaults | 3/3 | 2.0 ± 0.8 | 0.0 ± 0.0 | [-0.5, 4.5] | [0.0, 0.0] | baseline | baseline |"),
            "{text}"
        );
        assert!(
            text.contains("| tau=1 | 3/3 | 5.0 ± 0.8 | 0.0 ± 0.0 | [2.5, 7.5] | [0.0, 0.0] | +3.0 [0.7, 5.3] | +0.0 [0.0, 0.0] |"),
            "{text}"
        );
        assert!(text.contains("final − defaults, 95% CI |"), "{text}");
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
            text.contains("| gamma=0.9 | 1/2 | 4.0 ± 0.0 | 2.0 ± 0.0 | 1 run | 1 run |\n"),
            "one run has no interval, and no defaults point no difference column: {text}"
        );
        assert!(
            text.contains("| gamma=0.99 | 0/1 | — | — | — | — |"),
            "{text}"
        );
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
