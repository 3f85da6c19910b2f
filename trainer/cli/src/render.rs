//! `trainer render POLICY FMU`: one episode of the policy (through policy-runtime, as `trainer eval`
//! runs it) drawn from the Hopper's position outputs into an animated GIF, the camera following the
//! torso.
//!
//! fmu-env reads only bound variables, so the FMU is loaded a second time with its binding's
//! observations followed by the position outputs ([`hopper::POSITION_OUTPUTS`]); the policy reads
//! the first ones, exactly the observation it was trained on, and the drawing the rest.

mod hopper;

use crate::eval::{load_env, read_policy_file, run_episode, Controller};
use crate::plot::register_font;
use anyhow::{bail, Context};
use clap::Args;
use fmu_env::FmuEnv;
use hopper::{Capsule, Pose, POSITION_OUTPUTS};
use plotters::prelude::*;
use std::collections::HashMap;
use std::path::PathBuf;

/// Options of `trainer render`.
#[derive(Args)]
pub struct RenderArgs {
    /// The policy file (written by `trainer export`).
    pub policy: PathBuf,
    /// The FMU (it must have the Hopper's position outputs).
    pub fmu: PathBuf,
    /// Seed of the episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The GIF to write.
    #[arg(long, short, default_value = "episode.gif")]
    pub out: PathBuf,
    /// Steps after which the episode is cut.
    #[arg(long, default_value_t = crate::eval::MAX_STEPS)]
    pub max_steps: usize,
    /// Draw every n-th step (the GIF plays in real time).
    #[arg(long, default_value_t = 2)]
    pub frame_every: usize,
    /// fmu-env binding TOML (default: the FMU's resources/rl_binding.toml or the default rules).
    #[arg(long)]
    pub binding: Option<PathBuf>,
}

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

/// Runs `trainer render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let bytes = read_policy_file(&args.policy)?;
    let base = load_env(&args.fmu, args.binding.as_deref())?;
    if let Some(missing) = POSITION_OUTPUTS
        .iter()
        .find(|name| base.model().variable(name).is_none())
    {
        bail!(
            "{} has no output `{missing}`: render draws the Hopper from its position outputs ({})",
            args.fmu.display(),
            POSITION_OUTPUTS.join(", ")
        );
    }
    if args.frame_every == 0 {
        bail!("--frame-every must be at least 1");
    }
    let spec = base.spec().clone();
    let mut binding = base.binding().clone();
    let observed = spec
        .observation_names
        .iter()
        .cloned()
        .chain(POSITION_OUTPUTS.map(String::from));
    binding.observations = Some(observed.collect());
    drop(base);
    let mut env = FmuEnv::load(&args.fmu, Some(&binding))
        .with_context(|| format!("load {}", args.fmu.display()))?;
    let mut controller = Controller::new(&bytes, &spec)?;

    let policy_observations = spec.observation_names.len();
    let mut frames = Vec::new();
    let mut step = 0usize;
    let episode = run_episode(
        &mut env,
        &mut controller,
        args.seed,
        args.max_steps,
        |moment| {
            if step.is_multiple_of(args.frame_every) {
                let pose = Pose::from_outputs(&moment.observation[policy_observations..]);
                frames.push(Frame {
                    pose,
                    time: step as f64 * spec.step_size,
                    ret: moment.ret,
                });
            }
            step += 1;
        },
    )?;
    let delay = (args.frame_every as f64 * spec.step_size * 100.0)
        .round()
        .max(2.0) as u16;
    write_gif(&args.out, &frames, delay)?;
    println!(
        "{}: {} frames of seed {}'s episode, {} steps, return {:.3}",
        args.out.display(),
        frames.len(),
        args.seed,
        episode.length,
        episode.ret
    );
    Ok(())
}

/// Writes the frames as a looping GIF with `delay` hundredths of a second per frame.
fn write_gif(out: &std::path::Path, frames: &[Frame], delay: u16) -> anyhow::Result<()> {
    let palette: Vec<RGBColor> = [BACKGROUND, FLOOR, MARK, TEXT]
        .into_iter()
        .chain(PARTS)
        .collect();
    let flat: Vec<u8> = palette.iter().flat_map(|c| [c.0, c.1, c.2]).collect();
    let file = std::fs::File::create(out).with_context(|| format!("create {}", out.display()))?;
    let mut encoder = gif::Encoder::new(
        std::io::BufWriter::new(file),
        WIDTH as u16,
        HEIGHT as u16,
        &flat,
    )?;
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
        let mut gif_frame =
            gif::Frame::from_indexed_pixels(WIDTH as u16, HEIGHT as u16, indices, None);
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

/// Draws one frame into the RGB buffer: floor with marks, the four capsules, the time and return.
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
        root.draw(&Text::new(
            label,
            (8, 8),
            ("sans-serif", 15).into_font().color(&TEXT),
        ))?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmu_env::Binding;
    use rand::{Rng, SeedableRng};

    /// The drawing follows the physics: from bent starting poses (the FMU's initial-angle
    /// parameters) under small pseudo-random torques, no drawn capsule sinks into the floor, and
    /// the lowest drawn point is on the floor whenever the FMU reports foot contact (Bullet's contact
    /// margin allows a few cm). A sign error in the pitch or any joint breaks one or the other.
    #[test]
    fn the_drawn_hopper_stands_on_the_floor_where_the_fmu_says_it_does() {
        let fmu =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu/hopper.fmu");
        assert!(
            fmu.is_file(),
            "{} is missing: run `cargo xtask fmu`",
            fmu.display()
        );
        let observed: Vec<String> = ["obs.foot_contact"]
            .into_iter()
            .chain(POSITION_OUTPUTS)
            .map(String::from)
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let (mut deepest, mut highest_contact, mut contacts) =
            (f64::INFINITY, f64::NEG_INFINITY, 0);
        let starts = [
            [0.0, 0.0, 0.0],
            [-0.4, -0.8, 0.4],
            [-0.8, -0.3, -0.5],
            [-0.2, -1.2, 0.6],
        ];
        for (seed, start) in starts.iter().enumerate() {
            let names = [
                "initial.thigh_angle",
                "initial.leg_angle",
                "initial.foot_angle",
            ];
            let parameters = names
                .iter()
                .zip(start)
                .map(|(n, &q)| (n.to_string(), fmu_env::ParameterValue::Float(q)))
                .collect();
            let binding = Binding {
                observations: Some(observed.clone()),
                parameters,
                ..Binding::default()
            };
            let mut env = FmuEnv::load(&fmu, Some(&binding)).unwrap();
            let mut observation = env.reset(seed as u64).unwrap();
            loop {
                let lowest = Pose::from_outputs(&observation[1..])
                    .capsules()
                    .iter()
                    .map(|c| c.from.1.min(c.to.1) - c.radius)
                    .fold(f64::INFINITY, f64::min);
                deepest = deepest.min(lowest);
                if observation[0] == 1.0 {
                    highest_contact = highest_contact.max(lowest);
                    contacts += 1;
                }
                let action: Vec<f32> = (0..3).map(|_| rng.random_range(-0.3..0.3)).collect();
                let step = env.step(&action).unwrap();
                observation = step.observation;
                if step.terminated || step.truncated {
                    break;
                }
            }
        }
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
