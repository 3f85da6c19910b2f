//! The charts of any FMU's episode over time: its observations (at most [`LINES_PER_PANEL`] a
//! panel), FMU inputs and rewards, the panels stacked in one PNG.

use super::episode::Recording;
use crate::plot::{lines_chart, span, Axes, Line};
use plotters::prelude::*;
use std::path::Path;

/// Observations drawn in one panel, so that each line stays readable and its legend fits.
pub const LINES_PER_PANEL: usize = 5;
/// Default height of a panel in pixels.
pub const PANEL_HEIGHT: u32 = 240;

/// One panel: its caption, what y is, its lines.
struct Panel {
    caption: String,
    y_desc: &'static str,
    lines: Vec<Line>,
}

/// Panels the charts of an episode with `observations` observations have.
pub fn panel_count(observations: usize) -> usize {
    observations.div_ceil(LINES_PER_PANEL) + 2
}

/// Draws `recording` into the PNG `out` of `size` pixels, `title` above the first panel.
pub fn draw(
    out: &Path,
    size: (u32, u32),
    recording: &Recording,
    title: &str,
) -> anyhow::Result<()> {
    let mut panels = observation_panels(recording, title);
    panels.extend(step_panels(recording));
    let root = BitMapBackend::new(out, size).into_drawing_area();
    root.fill(&WHITE)?;
    let last_moment = recording.observations.len().saturating_sub(1);
    let x = 0.0..recording.time(last_moment).max(recording.step_size);
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let axes = Axes {
            title: &panel.caption,
            x: x.clone(),
            y: span(
                panel
                    .lines
                    .iter()
                    .flat_map(|l| l.points.iter().map(|p| p.1)),
            ),
            x_desc: "time since the reset [s]",
            y_desc: panel.y_desc,
            legend: SeriesLabelPosition::UpperRight,
        };
        lines_chart(area, &axes, &panel.lines)?;
    }
    root.present()?;
    Ok(())
}

/// The observations o_t at every moment, [`LINES_PER_PANEL`] a panel.
fn observation_panels(recording: &Recording, title: &str) -> Vec<Panel> {
    let names = &recording.observation_names;
    let chunks = names.chunks(LINES_PER_PANEL).enumerate();
    let panel = |(k, chunk): (usize, &[String])| {
        let first = k * LINES_PER_PANEL;
        let which = match names.len() > LINES_PER_PANEL {
            true => format!(
                "observations {}-{} of {}",
                first + 1,
                first + chunk.len(),
                names.len()
            ),
            false => "observations".to_string(),
        };
        let lines = columns(chunk, |i| {
            (0..recording.observations.len())
                .map(|t| {
                    (
                        recording.time(t),
                        f64::from(recording.policy_observation(t)[first + i]),
                    )
                })
                .collect()
        });
        Panel {
            caption: if k == 0 {
                format!("{title}: {which}")
            } else {
                which
            },
            y_desc: "observation",
            lines,
        }
    };
    chunks.map(panel).collect()
}

/// The FMU inputs u_t and the rewards r_t of every step, at the step's start.
fn step_panels(recording: &Recording) -> [Panel; 2] {
    let actions = columns(&recording.action_names, |j| {
        let values = recording.actions.iter().map(|u| u[j]);
        values
            .enumerate()
            .map(|(t, u)| (recording.time(t), u))
            .collect()
    });
    let rewards = recording.rewards.iter().enumerate();
    let reward = Line {
        label: "reward".into(),
        points: rewards.map(|(t, &r)| (recording.time(t), r)).collect(),
    };
    [
        Panel {
            caption: "FMU inputs (actions)".into(),
            y_desc: "input value",
            lines: actions,
        },
        Panel {
            caption: "reward of each step".into(),
            y_desc: "reward",
            lines: vec![reward],
        },
    ]
}

/// One line per name, the i-th with the points `points(i)`.
fn columns(names: &[String], points: impl Fn(usize) -> Vec<(f64, f64)>) -> Vec<Line> {
    let line = |(i, name): (usize, &String)| Line {
        label: name.clone(),
        points: points(i),
    };
    names.iter().enumerate().map(line).collect()
}
