//! `trainer curves`: several run folders side by side, from their evals.csv and episodes.csv (no
//! checkpoint needed, so folders copied from elsewhere compare too): a markdown table of the
//! validation evaluation and the running mean of 30 training episodes at chosen steps, and a PNG
//! of both curves per run.

use crate::csv_log::read_columns;
use crate::plot::{lines_chart, span, Area, Axes, Line};
use crate::run_dir::RunDir;
use anyhow::Context;
use clap::Args;
use plotters::prelude::*;
use std::path::PathBuf;

/// Options of `trainer curves`.
#[derive(Args)]
pub struct CurvesArgs {
    /// Run folders (each with evals.csv and episodes.csv), labelled by their folder name.
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Steps to tabulate: each run's evaluation at that step and its running mean at the last
    /// episode ending at or before it.
    #[arg(long, value_delimiter = ',', default_value = "100000,200000,300000")]
    at: Vec<u64>,
    /// Where to draw the PNG (two panels: evaluations, running means).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// One run's curves.
struct RunCurves {
    label: String,
    /// (step, mean, std) of each evaluation.
    evals: Vec<(f64, f64, f64)>,
    /// (step, running mean of 30) after each training episode.
    running_mean: Vec<(f64, f64)>,
}

impl RunCurves {
    fn read(path: &PathBuf) -> anyhow::Result<RunCurves> {
        let dir = RunDir::new(path);
        let evals = read_columns(&dir.evals(), &["step", "mean_return", "std_return"])?;
        let episodes = read_columns(&dir.episodes(), &["step", "running_mean_30"])?;
        let label = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        Ok(RunCurves {
            label,
            evals: (0..evals[0].len())
                .map(|i| (evals[0][i], evals[1][i], evals[2][i]))
                .collect(),
            running_mean: episodes[0]
                .iter()
                .copied()
                .zip(episodes[1].iter().copied())
                .collect(),
        })
    }

    /// "mean ± std / running mean" at `step` (blank where the run has not got there).
    fn cell(&self, step: u64) -> String {
        let step = step as f64;
        let last_eval = self.evals.last().map_or(0.0, |e| e.0);
        let last_episode = self.running_mean.last().map_or(0.0, |m| m.0);
        if last_eval.max(last_episode) < step {
            return String::new();
        }
        let eval = self.evals.iter().find(|e| e.0 == step);
        let mean = self.running_mean.iter().rev().find(|m| m.0 <= step);
        let show = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
        let eval = eval.map_or("-".to_string(), |&(_, m, s)| format!("{m:.1} ± {s:.1}"));
        format!("{eval} / {}", show(mean.map(|m| m.1)))
    }
}

/// Prints the table and draws the PNG.
pub fn run(args: &CurvesArgs) -> anyhow::Result<()> {
    let runs: Vec<RunCurves> = args
        .runs
        .iter()
        .map(|p| RunCurves::read(p).with_context(|| format!("run folder {}", p.display())))
        .collect::<anyhow::Result<_>>()?;
    let steps: Vec<String> = args.at.iter().map(|s| format!("{}k", s / 1000)).collect();
    println!("Each cell: validation evaluation mean ± std / running mean of 30 training episodes.");
    println!();
    println!("| run | {} |", steps.join(" | "));
    println!("|---|{}", "---|".repeat(steps.len()));
    for run in &runs {
        let cells: Vec<String> = args.at.iter().map(|&s| run.cell(s)).collect();
        println!("| {} | {} |", run.label, cells.join(" | "));
    }
    if let Some(out) = &args.out {
        draw(out, &runs)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// Two panels, one line per run in each: evaluations above, running means below.
fn draw(out: &PathBuf, runs: &[RunCurves]) -> anyhow::Result<()> {
    let root = BitMapBackend::new(out, (960, 1000)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(500);
    let x_max = runs
        .iter()
        .flat_map(|r| r.running_mean.last().map(|m| m.0))
        .fold(1.0f64, f64::max);
    let eval_lines: Vec<Line> = runs
        .iter()
        .map(|r| Line {
            label: r.label.clone(),
            points: r.evals.iter().map(|e| (e.0, e.1)).collect(),
        })
        .collect();
    let mean_lines: Vec<Line> = runs
        .iter()
        .map(|r| Line {
            label: r.label.clone(),
            points: r.running_mean.clone(),
        })
        .collect();
    panel(
        &top,
        "validation evaluation (mean of the episodes)",
        x_max,
        &eval_lines,
    )?;
    panel(
        &bottom,
        "running mean of 30 training episodes",
        x_max,
        &mean_lines,
    )?;
    root.present()?;
    Ok(())
}

fn panel(area: &Area<'_>, title: &str, x_max: f64, lines: &[Line]) -> anyhow::Result<()> {
    let axes = Axes {
        title,
        x: 0.0..x_max,
        y: span(lines.iter().flat_map(|l| l.points.iter().map(|p| p.1))),
        x_desc: "environment step",
        y_desc: "return",
        legend: SeriesLabelPosition::LowerRight,
    };
    lines_chart(area, &axes, lines)
}
