//! The learning curve PNG: episode returns, their running mean and the deterministic evaluations.

use crate::csv_log::read_columns;
use plotters::prelude::*;
use std::path::Path;

/// Fonts tried for the labels (Debian's fonts-dejavu-core); without one the chart has no text.
const FONT_FILES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers the first font found as "sans-serif"; false if none (charts are drawn without text).
pub fn register_font() -> bool {
    static FONT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FONT.get_or_init(|| {
        let Some(bytes) = FONT_FILES.iter().find_map(|p| std::fs::read(p).ok()) else {
            return false;
        };
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            Box::leak(bytes.into_boxed_slice()),
        )
        .is_ok()
    })
}

/// Draws `out` (PNG) from the run's episodes.csv and evals.csv.
pub fn learning_curve(run_dir: &Path, out: &Path, title: &str) -> anyhow::Result<()> {
    let episodes = read_columns(
        &run_dir.join("episodes.csv"),
        &["step", "return", "running_mean_30"],
    )?;
    let evals =
        read_columns(&run_dir.join("evals.csv"), &["step", "mean_return"]).unwrap_or_default();
    let (steps, returns, means) = (&episodes[0], &episodes[1], &episodes[2]);
    let eval_points: Vec<(f64, f64)> = match evals.as_slice() {
        [s, r] => s.iter().copied().zip(r.iter().copied()).collect(),
        _ => vec![],
    };
    let x_max = steps
        .iter()
        .chain(eval_points.iter().map(|p| &p.0))
        .fold(1.0f64, |m, &v| m.max(v));
    let all_y = returns
        .iter()
        .copied()
        .chain(eval_points.iter().map(|p| p.1));
    let legend = SeriesLabelPosition::MiddleRight;
    returns_chart(
        out,
        title,
        x_max,
        all_y,
        "return",
        legend,
        |chart, with_text| {
            let episode_series = steps.iter().copied().zip(returns.iter().copied());
            let mean_series = steps.iter().copied().zip(means.iter().copied());
            let raw_color = RGBColor(170, 190, 230);
            let raw = chart.draw_series(LineSeries::new(episode_series, raw_color))?;
            if with_text {
                raw.label("episode return")
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], raw_color));
            }
            let mean = chart.draw_series(LineSeries::new(mean_series, BLUE.stroke_width(2)))?;
            if with_text {
                mean.label("running mean of 30")
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
            }
            let eval =
                chart.draw_series(eval_points.iter().map(|&p| Circle::new(p, 4, RED.filled())))?;
            if with_text {
                eval.label("deterministic evaluation")
                    .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
            }
            Ok(())
        },
    )
}

/// A 960x600 PNG at `out` of returns over environment steps: axes from 0 to `x_max` and over the
/// finite `y_values`, a title, labels and a legend at `legend` when a font is available; `draw`
/// adds the series and is told whether text can be drawn.
pub fn returns_chart(
    out: &Path,
    title: &str,
    x_max: f64,
    y_values: impl Iterator<Item = f64>,
    y_desc: &str,
    legend: SeriesLabelPosition,
    draw: impl FnOnce(&mut ReturnsChart<'_, '_>, bool) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let (lo, hi) = y_values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let (lo, hi) = if lo < hi {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 1.0, lo + 1.0)
    } else {
        (0.0, 1.0)
    };
    let with_text = register_font();
    let root = BitMapBackend::new(out, (960, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(20);
    if with_text {
        builder
            .caption(title, ("sans-serif", 24))
            .x_label_area_size(40)
            .y_label_area_size(70);
    }
    let mut chart = builder.build_cartesian_2d(0.0..x_max, lo..hi)?;
    if with_text {
        chart
            .configure_mesh()
            .x_desc("environment step")
            .y_desc(y_desc)
            .x_label_formatter(&|step| whole(*step))
            .y_label_formatter(&|value| whole(*value))
            .draw()?;
    }
    draw(&mut chart, with_text)?;
    if with_text {
        chart
            .configure_series_labels()
            .position(legend)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// The chart [`returns_chart`] hands to its `draw`.
pub type ReturnsChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// An axis label without the float's decimals: 150000, -200.
fn whole(value: f64) -> String {
    format!("{value:.0}")
}
