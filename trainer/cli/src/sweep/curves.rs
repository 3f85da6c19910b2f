//! The sweep's PNG: per grid point, the mean over seeds of the running-mean-of-30 training return,
//! with a band of ± one standard deviation, on a common grid of steps.

use super::summary::{PointRuns, RunCurve};
use crate::plot::returns_chart;
use crate::stats::mean_std;
use plotters::prelude::*;
use std::path::Path;

/// Points of the common step grid.
const SAMPLES: usize = 100;

/// `curve`'s running mean at `step`, linearly interpolated; NaN outside its episodes.
fn value_at(curve: &RunCurve, step: f64) -> f64 {
    let (steps, values) = (&curve.steps, &curve.running_mean);
    match steps.iter().position(|&s| s >= step) {
        Some(0) if steps[0] == step => values[0],
        Some(0) | None => f64::NAN,
        Some(k) => {
            let t = (step - steps[k - 1]) / (steps[k] - steps[k - 1]);
            values[k - 1] + t * (values[k] - values[k - 1])
        }
    }
}

/// (step, mean, std) where every run of the point has a value.
fn band(point: &PointRuns, max_step: f64) -> Vec<(f64, f64, f64)> {
    (0..=SAMPLES)
        .filter_map(|i| {
            let step = max_step * i as f64 / SAMPLES as f64;
            let values: Vec<f64> = point
                .curves
                .iter()
                .map(|(_, c)| value_at(c, step))
                .collect();
            (!values.is_empty() && values.iter().all(|v| v.is_finite())).then(|| {
                let (mean, std) = mean_std(&values);
                (step, mean, std)
            })
        })
        .collect()
}

/// Draws `out`: one line and band per point.
pub fn draw(out: &Path, title: &str, points: &[PointRuns]) -> anyhow::Result<()> {
    let max_step = points
        .iter()
        .flat_map(|p| p.curves.iter().filter_map(|(_, c)| c.steps.last()))
        .fold(1.0f64, |m, &s| m.max(s));
    let bands: Vec<Vec<(f64, f64, f64)>> = points.iter().map(|p| band(p, max_step)).collect();
    let ys = bands.iter().flatten().flat_map(|&(_, m, s)| [m - s, m + s]);
    let y_desc = "return (running mean of 30 episodes)";
    let legend = SeriesLabelPosition::LowerRight;
    returns_chart(out, title, max_step, ys, y_desc, legend, |chart| {
        for (i, (point, band)) in points.iter().zip(&bands).enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let upper = band.iter().map(|&(s, m, d)| (s, m + d));
            let lower = band.iter().rev().map(|&(s, m, d)| (s, m - d));
            chart.draw_series([Polygon::new(
                upper.chain(lower).collect::<Vec<_>>(),
                colour.mix(0.2).filled(),
            )])?;
            let line = chart.draw_series(LineSeries::new(
                band.iter().map(|&(s, m, _)| (s, m)),
                colour.stroke_width(2),
            ))?;
            let label = format!("{} ({} seeds)", point.label, point.curves.len());
            line.label(label).legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        }
        Ok(())
    })
}
