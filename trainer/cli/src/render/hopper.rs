//! The Hopper's own drawing (modelIdentifier `hopper`): the episode as an animated GIF drawn from
//! its position outputs ([`POSITION_OUTPUTS`]), the camera following the torso.

mod pose;

use super::episode::Recording;
use crate::plot::register_font;
use anyhow::Context;
use plotters::prelude::*;
pub use pose::POSITION_OUTPUTS;
use pose::{Capsule, Pose};
use std::collections::HashMap;
use std::path::Path;

/// The Hopper FMU's modelIdentifier.
pub const MODEL_IDENTIFIER: &str = "hopper";

/// Frame size in pixels.
const WIDTH: u32 = 480;
const HEIGHT: u32 = 270;
/// Metres shown left and right of the torso, and the height range (the floor is z = 0).
const HALF_VIEW: f64 = 2.0;
const Z_RANGE: (f64, f64) = (-0.25, 2.0);
/// Spacing of the floor marks that show the camera moving [m].
const MARK_SPACING: f64 = 0.5;

/// The GIF palette; every pixel is mapped to its nearest entry.
const BACKGROUND: RGBColor = RGBColor(255, 255, 255);
const FLOOR: RGBColor = RGBColor(215, 215, 215);
const MARK: RGBColor = RGBColor(110, 110, 110);
const PARTS: [RGBColor; 4] = [
    RGBColor(200, 60, 50),
    RGBColor(60, 110, 200),
    RGBColor(50, 150, 80),
    RGBColor(230, 150, 40),
];
const TEXT: RGBColor = RGBColor(0, 0, 0);

/// One frame to draw.
struct Frame {
    pose: Pose,
    time: f64,
    ret: f64,
}

/// Writes every `frame_every`-th moment of `recording` (its extra outputs are
/// [`POSITION_OUTPUTS`]) as a looping GIF at `out` that plays in real time; returns the frames.
pub fn write_gif(out: &Path, recording: &Recording, frame_every: usize) -> anyhow::Result<usize> {
    let frames: Vec<Frame> = (0..recording.observations.len())
        .step_by(frame_every)
        .map(|t| Frame {
            pose: Pose::from_outputs(recording.extra_outputs(t)),
            time: recording.time(t),
            ret: recording.returns[t],
        })
        .collect();
    let delay = (frame_every as f64 * recording.step_size * 100.0)
        .round()
        .max(2.0) as u16;
    encode(out, &frames, delay).with_context(|| format!("write {}", out.display()))?;
    Ok(frames.len())
}

/// Encodes the frames as a looping GIF with `delay` hundredths of a second per frame.
fn encode(out: &Path, frames: &[Frame], delay: u16) -> anyhow::Result<()> {
    let palette: Vec<RGBColor> = [BACKGROUND, FLOOR, MARK, TEXT]
        .into_iter()
        .chain(PARTS)
        .collect();
    let flat: Vec<u8> = palette.iter().flat_map(|c| [c.0, c.1, c.2]).collect();
    let file = std::fs::File::create(out)?;
    let (width, height) = (WIDTH as u16, HEIGHT as u16);
    let mut encoder = gif::Encoder::new(std::io::BufWriter::new(file), width, height, &flat)?;
    encoder.set_repeat(gif::Repeat::Infinite)?;
    let with_text = register_font();
    let mut rgb = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    let mut nearest: HashMap<[u8; 3], u8> = HashMap::new();
    for frame in frames {
        draw(&mut rgb, frame, with_text)?;
        let indices: Vec<u8> = rgb
            .chunks_exact(3)
            .map(|p| {
                *nearest
                    .entry([p[0], p[1], p[2]])
                    .or_insert_with(|| nearest_entry(&palette, p))
            })
            .collect();
        let mut gif_frame = gif::Frame::from_indexed_pixels(width, height, indices, None);
        gif_frame.delay = delay;
        encoder.write_frame(&gif_frame)?;
    }
    Ok(())
}

/// Index of the palette colour nearest to the pixel `p` (squared RGB distance).
fn nearest_entry(palette: &[RGBColor], p: &[u8]) -> u8 {
    let distance = |c: &RGBColor| {
        [c.0, c.1, c.2]
            .iter()
            .zip(p)
            .map(|(&a, &b)| (i32::from(a) - i32::from(b)).pow(2))
            .sum::<i32>()
    };
    palette
        .iter()
        .enumerate()
        .min_by_key(|(_, c)| distance(c))
        .map_or(0, |(i, _)| i as u8)
}

/// Draws one frame into the RGB buffer: floor with marks, the four capsules, the time and return
/// (when a font is available).
fn draw(rgb: &mut [u8], frame: &Frame, with_text: bool) -> anyhow::Result<()> {
    let root = BitMapBackend::with_buffer(rgb, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&BACKGROUND)?;
    let centre = frame.pose.torso.0;
    let (left, right) = (centre - HALF_VIEW, centre + HALF_VIEW);
    let mut chart =
        ChartBuilder::on(&root).build_cartesian_2d(left..right, Z_RANGE.0..Z_RANGE.1)?;
    chart.draw_series([Rectangle::new(
        [(left, Z_RANGE.0), (right, 0.0)],
        FLOOR.filled(),
    )])?;
    let first_mark = (left / MARK_SPACING).ceil() as i64;
    let marks = (first_mark..)
        .map(|k| k as f64 * MARK_SPACING)
        .take_while(|&x| x <= right);
    chart.draw_series(
        marks.map(|x| PathElement::new([(x, 0.0), (x, -0.08)], MARK.stroke_width(2))),
    )?;
    let pixels_per_metre = f64::from(WIDTH) / (2.0 * HALF_VIEW);
    for (capsule, colour) in frame.pose.capsules().iter().zip(PARTS) {
        let Capsule { from, to, radius } = *capsule;
        let width = (2.0 * radius * pixels_per_metre).round() as u32;
        chart.draw_series([PathElement::new([from, to], colour.stroke_width(width))])?;
        let cap = (radius * pixels_per_metre).round() as i32;
        chart.draw_series([from, to].map(|end| Circle::new(end, cap, colour.filled())))?;
    }
    if with_text {
        let label = format!(
            "t {:.2} s   x {:.2} m   return {:.1}",
            frame.time, centre, frame.ret
        );
        let font = ("sans-serif", 15).into_font().color(&TEXT);
        root.draw(&Text::new(label, (8, 8), font))?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmu_env::{Binding, FmuEnv, ParameterValue};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Bent starting poses: the FMU's initial thigh, leg and foot angles [rad].
    const STARTS: [[f64; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [-0.4, -0.8, 0.4],
        [-0.8, -0.3, -0.5],
        [-0.2, -1.2, 0.6],
    ];

    /// The Hopper from the joint angles `start`, observing its foot contact and then the
    /// position outputs.
    fn hopper_from(start: &[f64; 3]) -> FmuEnv {
        let fmu = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu/hopper.fmu");
        assert!(
            fmu.is_file(),
            "{} is missing: run `cargo xtask fmu`",
            fmu.display()
        );
        let observed = ["obs.foot_contact"].into_iter().chain(POSITION_OUTPUTS);
        let names = [
            "initial.thigh_angle",
            "initial.leg_angle",
            "initial.foot_angle",
        ];
        let parameters = names.iter().zip(start);
        let binding = Binding {
            observations: Some(observed.map(String::from).collect()),
            parameters: (parameters.map(|(n, &q)| (n.to_string(), ParameterValue::Float(q))))
                .collect(),
            ..Binding::default()
        };
        FmuEnv::load(&fmu, Some(&binding)).unwrap()
    }

    /// (foot contact, height of the lowest drawn point) at every moment of the episode of `seed`
    /// under small pseudo-random torques.
    fn lowest_points(env: &mut FmuEnv, seed: u64, rng: &mut ChaCha8Rng) -> Vec<(bool, f64)> {
        let mut observation = env.reset(seed).unwrap();
        let mut points = Vec::new();
        loop {
            let lowest = Pose::from_outputs(&observation[1..])
                .capsules()
                .iter()
                .map(|c| c.from.1.min(c.to.1) - c.radius)
                .fold(f64::INFINITY, f64::min);
            points.push((observation[0] == 1.0, lowest));
            let action: Vec<f32> = (0..3).map(|_| rng.random_range(-0.3..0.3)).collect();
            let step = env.step(&action).unwrap();
            observation = step.observation;
            if step.terminated || step.truncated {
                return points;
            }
        }
    }

    /// The drawing follows the physics: from bent starting poses (the FMU's initial-angle
    /// parameters) under small pseudo-random torques, no drawn capsule sinks into the floor, and
    /// the lowest drawn point is on the floor whenever the FMU reports foot contact (Bullet's contact
    /// margin allows a few cm). A sign error in the pitch or any joint breaks one or the other.
    #[test]
    fn the_drawn_hopper_stands_on_the_floor_where_the_fmu_says_it_does() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let points: Vec<(bool, f64)> = (STARTS.iter().enumerate())
            .flat_map(|(seed, start)| lowest_points(&mut hopper_from(start), seed as u64, &mut rng))
            .collect();
        let deepest = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let in_contact: Vec<f64> = points.iter().filter(|p| p.0).map(|p| p.1).collect();
        let highest_contact = in_contact.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let contacts = in_contact.len();
        assert!(contacts > 10, "the foot touched the floor {contacts} times");
        assert!(
            deepest > -0.01,
            "a drawn capsule sinks {deepest} m into the floor"
        );
        assert!(
            highest_contact < 0.05,
            "in contact, the drawn hopper floats {highest_contact} m above the floor"
        );
    }
}
