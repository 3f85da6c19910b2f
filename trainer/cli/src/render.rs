//! `trainer render POLICY FMU`: one episode of the policy, run as `trainer eval` runs it (through
//! policy-runtime), drawn as time-series charts of its observations, FMU inputs and rewards (PNG,
//! any FMU), with the charted series beside it as CSV. A model with a drawing of its own, known by
//! its modelIdentifier, gets it too: the Hopper an animated GIF ([`hopper`]).
//!
//! fmu-env reads only bound variables, so for a drawing the FMU is loaded a second time with its
//! binding's observations followed by the outputs the drawing reads; the policy reads the first
//! ones, exactly the observation it was trained on, and the drawing the rest.

mod charts;
mod episode;
mod hopper;

use crate::eval::{load_env, policy_binding, read_policy_file, Controller};
use anyhow::{bail, Context};
use clap::Args;
use episode::Recording;
use fmu_env::FmuEnv;
use std::path::{Path, PathBuf};

/// Options of `trainer render`.
#[derive(Args)]
pub struct RenderArgs {
    /// The policy file (written by `trainer export`).
    pub policy: PathBuf,
    /// The FMU to run it on.
    pub fmu: PathBuf,
    /// Seed of the episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The charts to write (PNG); the series go beside it as .csv, a model's drawing as .gif.
    #[arg(long, short, default_value = "episode.png")]
    pub out: PathBuf,
    /// Width of the charts in pixels.
    #[arg(long, default_value_t = 960, value_parser = clap::value_parser!(u32).range(400..=8192))]
    pub width: u32,
    /// Height of the charts in pixels (default: 240 a panel; a panel shows at most five
    /// observations, then the FMU inputs and the rewards have one each).
    #[arg(long, value_parser = clap::value_parser!(u32).range(480..=8192))]
    pub height: Option<u32>,
    /// Steps after which the episode is cut (the FMU's own time limit may cut it earlier).
    #[arg(long, default_value_t = crate::eval::MAX_STEPS)]
    pub max_steps: usize,
    /// Draw every n-th step in a model's animation (it plays in real time).
    #[arg(long, default_value_t = 2)]
    pub frame_every: usize,
    /// fmu-env binding TOML (default: as `trainer eval` finds it).
    #[arg(long)]
    pub binding: Option<PathBuf>,
}

/// A model with a drawing of its own, chosen by the FMU's modelIdentifier.
enum Drawing {
    /// [`hopper`]: an animated GIF following the torso.
    Hopper,
}

impl Drawing {
    /// The drawing of the model with this modelIdentifier, if it has one.
    fn of(model_identifier: &str) -> Option<Drawing> {
        match model_identifier {
            hopper::MODEL_IDENTIFIER => Some(Drawing::Hopper),
            _ => None,
        }
    }

    /// The outputs it reads besides the policy's observations.
    fn outputs(&self) -> &'static [&'static str] {
        match self {
            Drawing::Hopper => &hopper::POSITION_OUTPUTS,
        }
    }

    /// Draws `recording` beside the charts `out`; returns the line to print.
    fn draw(
        &self,
        out: &Path,
        recording: &Recording,
        frame_every: usize,
    ) -> anyhow::Result<String> {
        match self {
            Drawing::Hopper => {
                let gif = out.with_extension("gif");
                let frames = hopper::write_gif(&gif, recording, frame_every)?;
                Ok(format!("{}: {frames} frames", gif.display()))
            }
        }
    }
}

/// Runs `trainer render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    if args.max_steps == 0 || args.frame_every == 0 {
        bail!("--max-steps and --frame-every must be at least 1");
    }
    if args.out.extension().is_none_or(|e| e != "png") {
        bail!("--out {} must name a .png file", args.out.display());
    }
    let bytes = read_policy_file(&args.policy)?;
    let base = load_env(
        &args.fmu,
        policy_binding(&args.policy, args.binding.as_deref()).as_deref(),
    )?;
    let spec = base.spec().clone();
    let drawing = Drawing::of(&base.interface().model_identifier);
    let extra = drawing.as_ref().map_or(&[][..], Drawing::outputs);
    let mut env = observing(base, extra, &args.fmu)?;
    let mut controller = Controller::new(&bytes, &spec)?;
    let recording = Recording::run(&mut env, &mut controller, &spec, args.seed, args.max_steps)?;
    let csv = args.out.with_extension("csv");
    recording.write_csv(&csv)?;
    let episode = &recording.episode;
    let title = format!(
        "{}, seed {}: {} steps, return {:.3}",
        spec.model_name, episode.seed, episode.length, episode.ret
    );
    let panels = charts::panel_count(spec.observation_names.len()) as u32;
    let size = (
        args.width,
        args.height.unwrap_or(charts::PANEL_HEIGHT * panels),
    );
    charts::draw(&args.out, size, &recording, &title)
        .with_context(|| format!("draw {}", args.out.display()))?;
    println!(
        "{}: {title} (series in {})",
        args.out.display(),
        csv.display()
    );
    if let Some(drawing) = drawing {
        println!("{}", drawing.draw(&args.out, &recording, args.frame_every)?);
    }
    Ok(())
}

/// `base` observing its binding's observations followed by the outputs `extra` (loaded again
/// when there are any).
fn observing(base: FmuEnv, extra: &[&str], fmu: &Path) -> anyhow::Result<FmuEnv> {
    if extra.is_empty() {
        return Ok(base);
    }
    let model = base.model();
    if let Some(missing) = extra.iter().find(|name| model.variable(name).is_none()) {
        bail!(
            "{} (modelIdentifier `{}`) has no output `{missing}`: its drawing reads {}",
            fmu.display(),
            base.interface().model_identifier,
            extra.join(", ")
        );
    }
    let mut binding = base.binding().clone();
    let observed = base.spec().observation_names.iter().cloned();
    binding.observations = Some(
        observed
            .chain(extra.iter().map(|s| s.to_string()))
            .collect(),
    );
    drop(base);
    FmuEnv::load(fmu, Some(&binding)).with_context(|| format!("load {}", fmu.display()))
}
