//! Charts (PNG) with one font and one way of labelling axes: the learning curve (episode returns,
//! their running mean and the deterministic evaluations), the sweep's curves and `render`'s series.

use crate::csv_log::read_columns;
use crate::run_dir::RunDir;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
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

/// Draws the run's learning_curve.png from its episodes.csv and evals.csv.
pub fn learning_curve(run_dir: &RunDir, title: &str) -> anyhow::Result<()> {
    let out = &run_dir.learning_curve();
    let episodes = read_columns(&run_dir.episodes(), &["step", "return", "running_mean_30"])?;
    let evals = read_columns(&run_dir.evals(), &["step", "mean_return"]).unwrap_or_default();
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
    returns_chart(out, title, x_max, all_y, "return", legend, |chart| {
        let episode_series = steps.iter().copied().zip(returns.iter().copied());
        let mean_series = steps.iter().copied().zip(means.iter().copied());
        let raw_color = RGBColor(170, 190, 230);
        chart
            .draw_series(LineSeries::new(episode_series, raw_color))?
            .label("episode return")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], raw_color));
        chart
            .draw_series(LineSeries::new(mean_series, BLUE.stroke_width(2)))?
            .label("running mean of 30")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
        chart
            .draw_series(eval_points.iter().map(|&p| Circle::new(p, 4, RED.filled())))?
            .label("deterministic evaluation")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
        Ok(())
    })
}

/// A 960x600 PNG at `out` of returns over environment steps: axes from 0 to `x_max` and over the
/// finite `y_values`, with a legend at `legend`; `draw` adds the labelled series.
pub fn returns_chart(
    out: &Path,
    title: &str,
    x_max: f64,
    y_values: impl Iterator<Item = f64>,
    y_desc: &str,
    legend: SeriesLabelPosition,
    draw: impl FnOnce(&mut Chart<'_, '_>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let root = BitMapBackend::new(out, (960, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let axes = Axes {
        title,
        x: 0.0..x_max,
        y: span(y_values),
        x_desc: "environment step",
        y_desc,
        legend,
    };
    chart_on(&root, &axes, draw)?;
    root.present()?;
    Ok(())
}

/// What a chart shows around its series.
pub struct Axes<'a> {
    /// The caption.
    pub title: &'a str,
    /// The x range.
    pub x: Range<f64>,
    /// The y range (see [`span`]).
    pub y: Range<f64>,
    /// What x is.
    pub x_desc: &'a str,
    /// What y is.
    pub y_desc: &'a str,
    /// Where the legend goes.
    pub legend: SeriesLabelPosition,
}

/// One labelled line of a [`lines_chart`].
pub struct Line {
    /// The legend's text.
    pub label: String,
    /// The points, in x order.
    pub points: Vec<(f64, f64)>,
}

/// A chart of `lines` on `area`, the i-th in colour i of [`Palette99`], with a legend.
pub fn lines_chart(area: &Area<'_>, axes: &Axes, lines: &[Line]) -> anyhow::Result<()> {
    chart_on(area, axes, |chart| {
        for (i, line) in lines.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(line.points.iter().copied(), colour))?
                .label(line.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        Ok(())
    })
}

/// A chart on `area`: `draw` adds the series; caption, axis labels and legend are drawn when a
/// font is available (series labels are kept but not shown without one).
pub fn chart_on(
    area: &Area<'_>,
    axes: &Axes,
    draw: impl FnOnce(&mut Chart<'_, '_>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let with_text = register_font();
    let mut builder = ChartBuilder::on(area);
    builder.margin(20);
    if with_text {
        builder
            .caption(axes.title, ("sans-serif", 24))
            .x_label_area_size(40)
            .y_label_area_size(70);
    }
    let mut chart = builder.build_cartesian_2d(axes.x.clone(), axes.y.clone())?;
    if with_text {
        let x_span = axes.x.end - axes.x.start;
        let y_span = axes.y.end - axes.y.start;
        chart
            .configure_mesh()
            .x_desc(axes.x_desc)
            .y_desc(axes.y_desc)
            .x_label_formatter(&|x| tick(*x, x_span))
            .y_label_formatter(&|y| tick(*y, y_span))
            .draw()?;
    }
    draw(&mut chart)?;
    if with_text {
        chart
            .configure_series_labels()
            .position(axes.legend.clone())
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

/// The range a chart shows for `values`: from the least to the greatest finite one, widened by one
/// either side when they are all equal, 0 to 1 when none is finite.
pub fn span(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo < hi {
        lo..hi
    } else if lo.is_finite() {
        lo - 1.0..lo + 1.0
    } else {
        0.0..1.0
    }
}

/// A drawing area of a bitmap.
pub type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;

/// The chart [`chart_on`] hands to its `draw`.
pub type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// An axis label with as many decimals as an axis spanning `span` needs for its ten or so ticks:
/// 150000 and -200 without decimals, 0.25 on an axis from -1 to 1.
fn tick(value: f64, span: f64) -> String {
    let decimals = (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{value:.decimals$}")
}
