//! `trainer eval POLICY FMU`: the exported policy file, run through policy-runtime (the artifact
//! users embed, not the trainer's networks), over fixed-seed episodes of the FMU.
//!
//! Episode i is `reset(seed + i)`, then `a_t = act(o_t)` until the FMU terminates, the binding's time
//! limit truncates, or `max_steps` steps were done; its return is `sum_t r_t` (f64, in step order).
//! Same file, FMU and seeds give the same bits: nothing else enters.

use anyhow::{bail, Context};
use clap::Args;
use fmu_env::{Binding, EnvSpec, FmuEnv};
use policy_runtime::Policy;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Options of `trainer eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// The policy file (written by `trainer export`).
    pub policy: PathBuf,
    /// The FMU to run it on.
    pub fmu: PathBuf,
    /// Episodes to run.
    #[arg(long, default_value_t = 10)]
    pub episodes: u64,
    /// Seed of the first episode; episode i uses seed + i.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Steps after which an episode is cut (the FMU's own time limit may cut it earlier).
    #[arg(long, default_value_t = MAX_STEPS)]
    pub max_steps: usize,
    /// fmu-env binding TOML (default: the binding.toml of the run folder the policy file is in,
    /// else the FMU's resources/rl_binding.toml or the default rules).
    #[arg(long)]
    pub binding: Option<PathBuf>,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Steps after which an evaluation episode is cut unless told otherwise (HopperBulletEnv-v0's limit).
pub const MAX_STEPS: usize = 1000;

/// One evaluation episode.
#[derive(Clone, Debug, Serialize)]
pub struct Episode {
    /// The seed given to `reset`.
    pub seed: u64,
    /// Sum of the rewards.
    #[serde(rename = "return")]
    pub ret: f64,
    /// Steps done.
    pub length: usize,
}

/// Episodes and their statistics, as `--json` prints them.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// The episodes, in seed order.
    pub episodes: Vec<Episode>,
    /// Mean return.
    pub mean: f64,
    /// Population standard deviation of the returns (numpy's default, ddof = 0).
    pub std: f64,
}

impl Evaluation {
    /// The statistics of `episodes` (`stats::mean_std`; 0 and 0 for no episodes, where
    /// `trainer fit`'s evals.csv has NaN).
    pub fn of(episodes: Vec<Episode>) -> Evaluation {
        let returns: Vec<f64> = episodes.iter().map(|e| e.ret).collect();
        let (mean, std) = match returns.is_empty() {
            true => (0.0, 0.0),
            false => crate::stats::mean_std(&returns),
        };
        Evaluation {
            episodes,
            mean,
            std,
        }
    }

    /// The table `trainer eval` prints.
    pub fn table(&self) -> String {
        let mut out = format!("{:>10}  {:>14}  {:>7}\n", "seed", "return", "length");
        for e in &self.episodes {
            out += &format!("{:>10}  {:>14.3}  {:>7}\n", e.seed, e.ret, e.length);
        }
        out += &format!(
            "mean {:.3}  std {:.3}  over {} episodes\n",
            self.mean,
            self.std,
            self.episodes.len()
        );
        out
    }
}

/// Reads a policy file (the bytes that [`Policy::parse`] borrows).
pub fn read_policy_file(path: &Path) -> anyhow::Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("read policy file {}", path.display()))
}

/// Loads the FMU with the binding file, or with the FMU's own / the default rules.
pub fn load_env(fmu: &Path, binding: Option<&Path>) -> anyhow::Result<FmuEnv> {
    if !fmu.is_file() {
        bail!("FMU {} not found", fmu.display());
    }
    let bound = binding.map(Binding::from_toml_file).transpose()?;
    FmuEnv::load(fmu, bound.as_ref()).with_context(|| loading(fmu, binding))
}

/// The binding file a policy runs with: `binding` (--binding), else the one recorded in the run
/// folder the policy file is in (`trainer eval` and `trainer render` see the same episodes).
pub fn policy_binding(policy: &Path, binding: Option<&Path>) -> Option<PathBuf> {
    let run_dir = policy.parent().unwrap_or(Path::new("."));
    binding
        .map(Path::to_path_buf)
        .or_else(|| crate::run_dir::RunDir::new(run_dir).recorded_binding())
}

/// "load FMU" or "load FMU with binding FILE": the context of an error loading `fmu`.
pub fn loading(fmu: &Path, binding: Option<&Path>) -> String {
    match binding {
        Some(file) => format!("load {} with binding {}", fmu.display(), file.display()),
        None => format!("load {}", fmu.display()),
    }
}

/// A policy checked against an environment's spec, turning observations into FMU input values.
pub struct Controller<'a> {
    policy: Policy<'a>,
    action: Vec<f32>,
}

impl<'a> Controller<'a> {
    /// Parses `bytes` and checks that the policy fits `spec`: the same observation and action
    /// counts, the same names (when the file has them) and the same action ranges.
    pub fn new(bytes: &'a [u8], spec: &EnvSpec) -> anyhow::Result<Controller<'a>> {
        let policy = Policy::parse(bytes).context("not a valid policy file")?;
        let (observations, actions) = (spec.observation_names.len(), spec.action_names.len());
        if policy.observation_size() != observations || policy.action_size() != actions {
            bail!(
                "the policy takes {} observations and gives {} actions, but the FMU has {observations} observations ({}) and {actions} actions ({})",
                policy.observation_size(),
                policy.action_size(),
                spec.observation_names.join(", "),
                spec.action_names.join(", ")
            );
        }
        let named = policy.observation_names().zip(policy.action_names());
        if let Some((policy_observations, policy_actions)) = named {
            for (kind, theirs, ours) in [
                (
                    "observation",
                    policy_observations.collect::<Vec<_>>(),
                    &spec.observation_names,
                ),
                ("action", policy_actions.collect(), &spec.action_names),
            ] {
                if let Some(i) = (0..ours.len()).find(|&i| theirs[i] != ours[i]) {
                    bail!(
                        "{kind} {i} of the policy is `{}`, of the FMU `{}`",
                        theirs[i],
                        ours[i]
                    );
                }
            }
        }
        for (i, (low, high)) in policy.action_ranges().enumerate() {
            let (fmu_low, fmu_high) = (spec.action_low[i] as f32, spec.action_high[i] as f32);
            if (low, high) != (fmu_low, fmu_high) {
                bail!(
                    "action {i} (`{}`): the policy scales to [{low}, {high}], the FMU's range is [{fmu_low}, {fmu_high}]",
                    spec.action_names[i]
                );
            }
        }
        Ok(Controller {
            policy,
            action: vec![0.0; actions],
        })
    }

    /// Observations the policy reads (the first ones of an env observation).
    pub fn observation_size(&self) -> usize {
        self.policy.observation_size()
    }

    /// The FMU input values for `observation`: `Policy::act`'s u in [low, high] (the ranges
    /// checked equal to the FMU's in `new`), for [`FmuEnv::step_inputs`], so the FMU receives
    /// the runtime's u bit for bit.
    pub fn act(&mut self, observation: &[f32]) -> anyhow::Result<Vec<f64>> {
        self.policy.act(observation, &mut self.action)?;
        Ok(self.action.iter().map(|&u| f64::from(u)).collect())
    }
}

/// What [`run_episode`] shows its observer after the reset and after every step.
pub struct Moment<'a> {
    /// The full env observation (the policy reads its first `observation_size()` values).
    pub observation: &'a [f32],
    /// The step that led here: the FMU input values set and the reward; None after the reset.
    pub step: Option<(&'a [f64], f64)>,
    /// The return so far.
    pub ret: f64,
}

/// Runs one episode from `reset(seed)`; `observe` sees every [`Moment`] of it in order.
pub fn run_episode(
    env: &mut FmuEnv,
    controller: &mut Controller,
    seed: u64,
    max_steps: usize,
    mut observe: impl FnMut(Moment<'_>),
) -> anyhow::Result<Episode> {
    let mut observation = env
        .reset(seed)
        .with_context(|| format!("reset with seed {seed}"))?;
    observe(Moment {
        observation: &observation,
        step: None,
        ret: 0.0,
    });
    let (mut ret, mut length) = (0.0, 0);
    while length < max_steps {
        let action = controller.act(&observation[..controller.observation_size()])?;
        let step = env
            .step_inputs(&action)
            .with_context(|| format!("seed {seed}, step {length}"))?;
        ret += step.reward;
        length += 1;
        observation = step.observation;
        observe(Moment {
            observation: &observation,
            step: Some((&action, step.reward)),
            ret,
        });
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(Episode { seed, ret, length })
}

/// Evaluates the policy in `bytes` on `env` over the seeds `seed .. seed + episodes`.
pub fn evaluate(
    env: &mut FmuEnv,
    bytes: &[u8],
    seed: u64,
    episodes: u64,
    max_steps: usize,
) -> anyhow::Result<Evaluation> {
    let mut controller = Controller::new(bytes, env.spec())?;
    let episodes = (seed..seed + episodes)
        .map(|s| run_episode(env, &mut controller, s, max_steps, |_| {}))
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(Evaluation::of(episodes))
}

/// Runs `trainer eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    if args.episodes == 0 || args.max_steps == 0 {
        bail!("--episodes and --max-steps must be at least 1");
    }
    let bytes = read_policy_file(&args.policy)?;
    let binding = policy_binding(&args.policy, args.binding.as_deref());
    let mut env = load_env(&args.fmu, binding.as_deref())?;
    let evaluation = evaluate(&mut env, &bytes, args.seed, args.episodes, args.max_steps)
        .with_context(|| {
            format!(
                "evaluate {} on {}",
                args.policy.display(),
                args.fmu.display()
            )
        })?;
    if args.json {
        println!("{}", serde_json::to_string(&evaluation)?);
    } else {
        print!("{}", evaluation.table());
    }
    Ok(())
}
