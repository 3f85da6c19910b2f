//! `trainer export`: the deterministic policy tanh(μ(s)) of a run, mapped onto the FMU input
//! ranges by policy-runtime's `ActionRange`, written as a policy file with policy-runtime's
//! encoder, then loaded back and checked against the trainer's own forward pass; a JSON sidecar
//! records where it came from.

use crate::eval::Evaluation;
use crate::run_dir::RunDir;
use crate::selection::{self, Selection};
use crate::sidecar::Sidecar;
use anyhow::{bail, Context};
use clap::Args;
use policy_runtime::{ActionRange, Activation, LayerDef, NamesDef, Policy, PolicyDef};
use rand::{Rng, SeedableRng};
use sac::actor::Actor;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a run folder records about its environment (environment.toml), for export.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EnvironmentRecord {
    /// The FMU trained on.
    pub fmu: PathBuf,
    /// Observation variable names, in order.
    pub observation_names: Vec<String>,
    /// Action (input) variable names, in order.
    pub action_names: Vec<String>,
    /// FMU input value of action -1.
    pub action_low: Vec<f64>,
    /// FMU input value of action +1.
    pub action_high: Vec<f64>,
}

/// Options of `trainer export`.
#[derive(Args)]
pub struct ExportArgs {
    /// The run folder (written by `trainer fit`).
    pub run_dir: PathBuf,
    #[command(flatten)]
    pub selection: Selection,
    /// The policy file to write (default: <run_dir>/policy.bin).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Leave the observation and action names out of the file.
    #[arg(long)]
    pub no_names: bool,
    /// Also evaluate the written file on this FMU through policy-runtime (as `trainer eval` does,
    /// seeds 0 ..) and record the episodes in the sidecar.
    #[arg(long, value_name = "FMU")]
    pub eval_fmu: Option<PathBuf>,
    /// Episodes of that evaluation.
    #[arg(long, default_value_t = 10)]
    pub eval_episodes: u64,
    /// Also package the policy as this controller FMU (FMI 2.0 co-simulation; see `export-fmu`;
    /// the plant defaults to the run's FMU and binding).
    #[arg(long, value_name = "FILE")]
    pub fmu: Option<PathBuf>,
    #[command(flatten)]
    pub fmu_options: crate::export_fmu::FmuOptions,
}

/// The policy of a trained actor: its hidden layers, its mean rows under tanh, the record's
/// ranges and names.
pub fn policy_def(actor: &Actor, env: &EnvironmentRecord) -> PolicyDef {
    let network = actor.network();
    let sizes = network.mlp.sizes();
    let last = sizes.len() - 2;
    let layers = (0..=last)
        .map(|l| {
            let (w, b) = network.mlp.layer(&network.params, l);
            let inputs = sizes[l];
            // the head's first |A| rows are μ (the rest, log σ, is not exported)
            let outputs = if l == last {
                actor.action_dim()
            } else {
                sizes[l + 1]
            };
            LayerDef {
                inputs,
                outputs,
                weights: w[..outputs * inputs].to_vec(),
                bias: b[..outputs].to_vec(),
                activation: Activation::of_actor_layer(l, last),
            }
        })
        .collect();
    PolicyDef {
        layers,
        action_low: env.action_low.iter().map(|&v| v as f32).collect(),
        action_high: env.action_high.iter().map(|&v| v as f32).collect(),
        normalisation: None,
        names: Some(NamesDef {
            observations: env.observation_names.clone(),
            actions: env.action_names.clone(),
        }),
    }
}

/// Runs `trainer export`.
pub fn run(args: &ExportArgs) -> anyhow::Result<()> {
    if let Some(fmu) = &args.fmu {
        crate::export_fmu::refuse_existing(fmu)?;
    }
    let run_dir = RunDir::new(&args.run_dir);
    let (snapshot, chosen) = selection::choose(&run_dir, &args.selection)?;
    let env = read_record(&run_dir)?;
    let mut def = policy_def(&snapshot.actor, &env);
    if args.no_names {
        def.names = None;
    }
    let bytes = def.encode()?;
    let worst = check_against_trainer(&snapshot.actor, &env, &bytes)?;
    let out = args.out.clone().unwrap_or_else(|| run_dir.policy());
    if Sidecar::path_for(&out) == out {
        bail!(
            "{}: a .json policy path would be overwritten by its own sidecar; choose another extension",
            out.display()
        );
    }
    let evaluation = match &args.eval_fmu {
        Some(fmu) => Some(evaluate_on(fmu, &run_dir, &bytes, args.eval_episodes)?),
        None => None,
    };
    let sidecar = Sidecar::new(
        &snapshot,
        chosen,
        &run_dir,
        &env,
        &out,
        bytes.len(),
        evaluation,
    )?;
    let tmp = out.with_extension("tmp");
    std::fs::write(&tmp, &bytes).with_context(|| format!("write {}", tmp.display()))?;
    std::fs::rename(&tmp, &out).with_context(|| format!("write {}", out.display()))?;
    let sidecar_path = Sidecar::path_for(&out);
    sidecar.write(&sidecar_path)?;
    println!(
        "{}: {} bytes, step {} policy{}; max |runtime - trainer| over 1000 observations {worst:.2e}; record in {}",
        out.display(),
        bytes.len(),
        snapshot.steps,
        snapshot.validation.map(|v| format!(" (the best: validation mean {:.2} over {} episodes)", v.mean, v.episodes)).unwrap_or_default(),
        sidecar_path.display()
    );
    if let Some(evaluation) = &sidecar.evaluation {
        print!("{}", evaluation.table());
    }
    if let Some(fmu) = &args.fmu {
        let mut options = args.fmu_options.clone();
        if options.plant.is_none() && options.sample_period.is_none() {
            options.plant = Some(env.fmu.clone());
            options.binding = run_dir.recorded_binding();
        }
        crate::export_fmu::write_controller_fmu(&bytes, &options, fmu)?;
    }
    Ok(())
}

/// The run folder's environment record.
fn read_record(run_dir: &RunDir) -> anyhow::Result<EnvironmentRecord> {
    let file = run_dir.environment();
    let text =
        std::fs::read_to_string(&file).with_context(|| format!("read {}", file.display()))?;
    toml::from_str(&text).with_context(|| format!("parse {}", file.display()))
}

/// `trainer eval`'s evaluation of the policy file `bytes` on `fmu` with the run's binding, seeds
/// 0 .. `episodes`.
fn evaluate_on(
    fmu: &Path,
    run_dir: &RunDir,
    bytes: &[u8],
    episodes: u64,
) -> anyhow::Result<Evaluation> {
    let binding = run_dir.recorded_binding();
    let mut env = crate::eval::load_env(fmu, binding.as_deref())?;
    crate::eval::evaluate(&mut env, bytes, 0, episodes, crate::eval::MAX_STEPS)
}

/// Loads the file with the runtime and compares its actions with the trainer's forward pass on
/// random observations; returns the largest difference (in FMU input units).
fn check_against_trainer(
    actor: &Actor,
    env: &EnvironmentRecord,
    bytes: &[u8],
) -> anyhow::Result<f32> {
    let policy = Policy::parse(bytes)?;
    let mut actor = actor.clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let (obs_dim, action_dim) = (env.observation_names.len(), env.action_names.len());
    let mut worst = 0.0f32;
    let mut action = vec![0.0; action_dim];
    for _ in 0..1000 {
        let obs: Vec<f32> = (0..obs_dim).map(|_| rng.random_range(-3.0..3.0)).collect();
        policy.act(&obs, &mut action)?;
        for (i, (&a, &m)) in action.iter().zip(&actor.mean(&obs, 1)).enumerate() {
            let (low, high) = (env.action_low[i] as f32, env.action_high[i] as f32);
            let expected = ActionRange { low, high }
                .to_input(m)
                .unwrap_or(f32::INFINITY);
            worst = worst.max((a - expected).abs());
        }
    }
    if worst > 1e-4 {
        bail!("the exported policy differs from the trained actor by {worst}");
    }
    Ok(worst)
}
