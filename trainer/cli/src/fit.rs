//! `trainer fit model.fmu`: trains SAC on the FMU and keeps everything in a run folder:
//! config.toml (effective), episodes.csv, losses.csv, evals.csv, learning_curve.png and
//! checkpoint.bin (the whole training state, written atomically). `--resume` continues a run
//! bit-identically. Ctrl-C, SIGTERM and SIGHUP write a checkpoint and exit with 128 + the signal's
//! number (130, 143, 129); the logs are on disk at least every `--log-interval` steps.

use crate::best;
use crate::csv_log::{self, CsvLog};
use crate::environment::{FmuEnvironment, StepError};
use crate::export::{record_path, EnvironmentRecord};
use crate::plot::learning_curve;
use crate::stop_signal::{StopSignal, Stopped};
use anyhow::{bail, Context};
use clap::Args;
use fmu_env::Binding;
use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use sac::{Config, StepReport, Trainer};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of `trainer fit`.
#[derive(Args)]
pub struct FitArgs {
    /// The FMU (FMI 2.0 or 3.0 co-simulation).
    pub fmu: PathBuf,
    /// Run folder (default: runs/<fmu name>-seed<seed>).
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Continue the run in --run-dir from its checkpoint (only the schedule may change:
    /// --total-steps, --eval-interval, and --set of eval_episodes or checkpoint_interval).
    #[arg(long)]
    pub resume: bool,
    /// TOML file with hyperparameters (fields of the config.toml a run writes).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// fmu-env binding TOML (default: the FMU's resources/rl_binding.toml or the default rules).
    /// A run keeps a copy as binding.toml, which --resume, eval and export use; on --resume a
    /// different file is refused.
    #[arg(long)]
    pub binding: Option<PathBuf>,
    /// Seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Environment steps to train for.
    #[arg(long)]
    pub total_steps: Option<u64>,
    /// Steps of uniformly random actions before learning.
    #[arg(long)]
    pub warmup_steps: Option<u64>,
    /// sac (learned temperature, default) or sac2018 (value network, fixed temperature).
    #[arg(long)]
    pub algorithm: Option<String>,
    /// Temperature: "auto" or a number.
    #[arg(long)]
    pub alpha: Option<String>,
    /// Q-networks: 2, or 1 for the single-critic ablation.
    #[arg(long)]
    pub critics: Option<usize>,
    /// Act with tanh(μ) instead of sampling (the non-stochastic-actions ablation).
    #[arg(long)]
    pub mean_actions: bool,
    /// Steps between deterministic evaluations (0: none).
    #[arg(long)]
    pub eval_interval: Option<u64>,
    /// Threads for the matrix products.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Any config field, as key=value with a TOML value (e.g. --set batch_size=128).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Steps between rows of losses.csv.
    #[arg(long, default_value_t = 100)]
    pub log_interval: u64,
    /// Consecutive failed FMU steps after which the run stops (with a checkpoint).
    #[arg(long, default_value_t = 5)]
    pub max_failures: u32,
}

/// The effective configuration: defaults, then the TOML file, then the flags.
pub(crate) fn effective_config(args: &FitArgs) -> anyhow::Result<Config> {
    let mut table = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("config {}", path.display()))?;
            text.parse::<toml::Table>()
                .with_context(|| format!("config {}", path.display()))?
        }
        None => toml::Table::new(),
    };
    let mut put = |key: &str, value: toml::Value| table.insert(key.to_string(), value);
    if let Some(v) = args.seed {
        put("seed", toml::Value::Integer(v as i64));
    }
    if let Some(v) = args.total_steps {
        put("total_steps", toml::Value::Integer(v as i64));
    }
    if let Some(v) = args.warmup_steps {
        put("warmup_steps", toml::Value::Integer(v as i64));
    }
    if let Some(v) = &args.algorithm {
        put("algorithm", toml::Value::String(v.clone()));
    }
    if let Some(v) = &args.alpha {
        let value: sac::Alpha = v.parse().map_err(anyhow::Error::msg)?;
        put("alpha", toml::Value::try_from(value)?);
    }
    if let Some(v) = args.critics {
        put("critics", toml::Value::Integer(v as i64));
    }
    if args.mean_actions {
        put("stochastic_acting", toml::Value::Boolean(false));
    }
    if let Some(v) = args.eval_interval {
        put("eval_interval", toml::Value::Integer(v as i64));
    }
    if let Some(v) = args.threads {
        put("threads", toml::Value::Integer(v as i64));
    }
    for pair in &args.set {
        let (key, value) = pair
            .split_once('=')
            .with_context(|| format!("--set {pair:?}: expected KEY=VALUE"))?;
        let doc: toml::Table = format!("v = {value}").parse().unwrap_or_else(|_| {
            toml::Table::from_iter([("v".to_string(), toml::Value::String(value.to_string()))])
        });
        put(key.trim(), doc["v"].clone());
    }
    Ok(Config::from_toml(&toml::to_string(&table)?)?)
}

/// The config keys a resumed run may change: when to stop, evaluate and checkpoint. None of them
/// touches the learning, so the run stays bit-identical to an uninterrupted one.
const SCHEDULE_KEYS: [&str; 4] = [
    "total_steps",
    "eval_interval",
    "eval_episodes",
    "checkpoint_interval",
];

/// Applies --total-steps, --eval-interval and schedule `--set`s to a resumed run's config;
/// any other change is an error that names it.
fn resume_schedule(config: &mut Config, args: &FitArgs) -> anyhow::Result<()> {
    let learning_flags = [
        ("--config", args.config.is_some()),
        ("--seed", args.seed.is_some()),
        ("--warmup-steps", args.warmup_steps.is_some()),
        ("--algorithm", args.algorithm.is_some()),
        ("--alpha", args.alpha.is_some()),
        ("--critics", args.critics.is_some()),
        ("--mean-actions", args.mean_actions),
        ("--threads", args.threads.is_some()),
    ];
    if let Some((flag, _)) = learning_flags.iter().find(|(_, given)| *given) {
        bail!("--resume keeps the run's config: {flag} cannot change");
    }
    let mut table: toml::Table = config.to_toml().parse()?;
    if let Some(v) = args.total_steps {
        table.insert("total_steps".into(), toml::Value::Integer(v as i64));
    }
    if let Some(v) = args.eval_interval {
        table.insert("eval_interval".into(), toml::Value::Integer(v as i64));
    }
    for pair in &args.set {
        let (key, value) = pair
            .split_once('=')
            .with_context(|| format!("--set {pair:?}: expected KEY=VALUE"))?;
        let key = key.trim();
        if key == "matmul" {
            // the one learning setting a resumed run may change when asked: the product numerics
            table.insert(key.into(), toml::Value::String(value.trim().into()));
            continue;
        }
        if !SCHEDULE_KEYS.contains(&key) {
            bail!(
                "--resume keeps the run's config: `{key}` cannot change (only {}, or matmul explicitly)",
                SCHEDULE_KEYS.join(", ")
            );
        }
        let value: i64 = value
            .trim()
            .parse()
            .with_context(|| format!("--set {pair:?}: expected a whole number"))?;
        table.insert(key.into(), toml::Value::Integer(value));
    }
    *config = Config::from_toml(&toml::to_string(&table)?)?;
    config.matmul = config.matmul.resolved();
    Ok(())
}

/// Refuses to resume a run whose product mode this machine cannot run, instead of changing its
/// numerics silently; the message names the mode and the explicit way on.
fn check_resumed_matmul(config: &Config) -> anyhow::Result<()> {
    if let Err(e) = config.matmul.kernel() {
        bail!(
            "--resume: this run was trained with matmul = \"{}\", which this machine cannot run ({e}); to continue with other numerics, pass --set matmul=f32",
            config.matmul
        );
    }
    Ok(())
}

/// Statistics of one deterministic evaluation.
struct EvalSummary {
    mean: f64,
    std: f64,
    min: f64,
    max: f64,
}

impl EvalSummary {
    fn of(returns: &[f64]) -> EvalSummary {
        let n = returns.len() as f64;
        let mean = returns.iter().sum::<f64>() / n;
        EvalSummary {
            mean,
            std: (returns.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / n).sqrt(),
            min: returns.iter().copied().fold(f64::INFINITY, f64::min),
            max: returns.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// The evals.csv row.
    fn row(&self, step: u64, wall_clock_s: f64) -> Vec<String> {
        [
            step as f64,
            self.mean,
            self.std,
            self.min,
            self.max,
            wall_clock_s,
        ]
        .iter()
        .map(|v| v.to_string())
        .collect()
    }
}

fn fmt_opt(v: Option<f32>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// The run's files.
struct RunLogs {
    episodes: CsvLog,
    losses: CsvLog,
    evals: CsvLog,
    /// When this `trainer fit` started, and the training seconds of the sessions before it (the
    /// last kept evals.csv row's wall_clock_s on resume).
    clock: (Instant, f64),
}

impl RunLogs {
    fn open(dir: &Path, resume_step: Option<u64>) -> anyhow::Result<RunLogs> {
        let evals_path = dir.join("evals.csv");
        let evals = CsvLog::open(
            &evals_path,
            &[
                "step",
                "mean_return",
                "std_return",
                "min_return",
                "max_return",
                "wall_clock_s",
            ],
            resume_step,
        )?;
        let before = resume_step
            .and_then(|_| csv_log::last_value(&evals_path, "wall_clock_s"))
            .unwrap_or(0.0);
        Ok(RunLogs {
            episodes: CsvLog::open(
                &dir.join("episodes.csv"),
                &["step", "episode", "return", "length", "running_mean_30"],
                resume_step,
            )?,
            losses: CsvLog::open(
                &dir.join("losses.csv"),
                &[
                    "step",
                    "critic_loss",
                    "actor_loss",
                    "value_loss",
                    "temperature_loss",
                    "alpha",
                    "entropy",
                ],
                resume_step,
            )?,
            evals,
            clock: (Instant::now(), before),
        })
    }

    /// Seconds of training so far, over all sessions of the run.
    fn wall_clock_s(&self) -> f64 {
        self.clock.1 + self.clock.0.elapsed().as_secs_f64()
    }

    fn flush(&mut self) -> anyhow::Result<()> {
        self.episodes.flush()?;
        self.losses.flush()?;
        self.evals.flush()
    }

    fn record(&mut self, report: &StepReport, log_interval: u64) -> anyhow::Result<()> {
        if let Some(e) = report.episode {
            self.episodes.row(&[
                report.step.to_string(),
                e.index.to_string(),
                e.ret.to_string(),
                e.length.to_string(),
                e.running_mean.to_string(),
            ])?;
        }
        let log_step = report.step.is_multiple_of(log_interval.max(1));
        if let (Some(l), true) = (report.losses, log_step) {
            self.losses.row(&[
                report.step.to_string(),
                l.critic.to_string(),
                l.actor.to_string(),
                fmt_opt(l.value),
                fmt_opt(l.temperature),
                l.alpha.to_string(),
                l.entropy.to_string(),
            ])?;
        }
        // on disk at least every --log-interval steps (episodes of the warm-up included)
        if log_step {
            self.flush()?;
        }
        Ok(())
    }
}

/// The checkpoint file of a run folder.
pub fn checkpoint_path(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint.bin")
}

/// The run folder's copy of the binding file the run was started with.
fn binding_path(run_dir: &Path) -> PathBuf {
    run_dir.join("binding.toml")
}

/// The copy of the binding file `run_dir`'s run was started with, if it was started with one.
pub fn recorded_binding(run_dir: &Path) -> Option<PathBuf> {
    Some(binding_path(run_dir)).filter(|path| path.is_file())
}

/// The binding file of this session: --binding, or on --resume the run's copy (a --binding that
/// differs from it is refused).
fn session_binding(args: &FitArgs) -> anyhow::Result<Option<PathBuf>> {
    if !args.resume {
        return Ok(args.binding.clone());
    }
    let run_dir = args
        .run_dir
        .as_deref()
        .context("--resume needs --run-dir")?;
    match (&args.binding, recorded_binding(run_dir)) {
        (None, recorded) => Ok(recorded),
        (Some(given), Some(recorded)) if same_contents(given, &recorded)? => Ok(Some(recorded)),
        (Some(given), Some(recorded)) => bail!(
            "--resume keeps the run's binding: {} differs from {}, the copy of the one it was started with",
            given.display(),
            recorded.display()
        ),
        (Some(given), None) => bail!(
            "--resume keeps the run's binding: the run was started without --binding, so {} cannot be added",
            given.display()
        ),
    }
}

/// Keeps a copy of a new run's binding file in its folder, refusing a copy that is there already
/// without a run (it would be taken for this run's on --resume).
fn record_binding(run_dir: &Path, binding: Option<&Path>) -> anyhow::Result<()> {
    let copy = binding_path(run_dir);
    match binding {
        // the same file again: a run stopped before its first checkpoint, started anew
        Some(file) if copy.exists() && same_contents(file, &copy)? => Ok(()),
        Some(_) | None if copy.exists() => bail!(
            "{} is there without a checkpoint: remove it, or pass it as --binding",
            copy.display()
        ),
        Some(file) => {
            std::fs::copy(file, &copy)
                .with_context(|| format!("copy {} to {}", file.display(), copy.display()))?;
            Ok(())
        }
        None => Ok(()),
    }
}

/// Whether two binding files hold the same bytes.
fn same_contents(a: &Path, b: &Path) -> anyhow::Result<bool> {
    let read =
        |path: &Path| std::fs::read(path).with_context(|| format!("binding {}", path.display()));
    Ok(read(a)? == read(b)?)
}

/// Runs `trainer fit`.
pub fn run(args: &FitArgs) -> anyhow::Result<()> {
    if !args.fmu.is_file() {
        bail!("FMU {} not found", args.fmu.display());
    }
    let binding_file = session_binding(args)?;
    let binding = binding_file
        .as_deref()
        .map(Binding::from_toml_file)
        .transpose()?;
    let mut env = FmuEnvironment::load(&args.fmu, binding.as_ref())
        .with_context(|| crate::eval::loading(&args.fmu, binding_file.as_deref()))?;
    let stem = args
        .fmu
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());

    let (mut trainer, run_dir) = if args.resume {
        let run_dir = args.run_dir.clone().context("--resume needs --run-dir")?;
        let mut trainer = Trainer::load(&checkpoint_path(&run_dir))?;
        resume_schedule(&mut trainer.config, args)?;
        check_resumed_matmul(&trainer.config)?;
        trainer
            .restore_environment(&mut env)
            .map_err(|e| anyhow::anyhow!("resume: {e}"))?;
        (trainer, run_dir)
    } else {
        let config = effective_config(args)?;
        config.matmul.kernel()?; // a mode this machine cannot run is refused up front
        let run_dir = args
            .run_dir
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("runs/{stem}-seed{}", config.seed)));
        if checkpoint_path(&run_dir).exists() {
            bail!(
                "{} already holds a run: pass --resume, or another --run-dir",
                run_dir.display()
            );
        }
        std::fs::create_dir_all(&run_dir)
            .with_context(|| format!("create {}", run_dir.display()))?;
        record_binding(&run_dir, binding_file.as_deref())?;
        let spec = env.spec();
        (
            Trainer::new(
                config,
                spec.observation_names.len(),
                spec.action_names.len(),
            ),
            run_dir,
        )
    };
    match args.resume {
        // a damaged best.bin is refused now, not at the first evaluation
        true => drop(best::kept(&run_dir)?),
        false => best::refuse_foreign(&run_dir, &trainer.config)?,
    }
    let config = trainer.config.clone();
    std::fs::write(run_dir.join("config.toml"), config.to_toml())?;
    let spec = env.spec();
    let record = EnvironmentRecord {
        fmu: std::fs::canonicalize(&args.fmu).unwrap_or_else(|_| args.fmu.clone()),
        observation_names: spec.observation_names.clone(),
        action_names: spec.action_names.clone(),
        action_low: spec.action_low.clone(),
        action_high: spec.action_high.clone(),
    };
    std::fs::write(record_path(&run_dir), toml::to_string(&record)?)?;
    let resume_step = args.resume.then(|| trainer.steps());
    let mut logs = RunLogs::open(&run_dir, resume_step)?;
    let mut eval_env: Option<FmuEnvironment> = None;

    let stop_signal = StopSignal::install().context("install the SIGINT/SIGTERM/SIGHUP handler")?;

    let progress = ProgressBar::new(config.total_steps).with_position(trainer.steps());
    progress.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {rate}  ETA {eta}  {msg}")
            .expect("valid template")
            .with_key(
                "rate",
                |state: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.0} steps/s", state.per_sec());
                },
            ),
    );
    let save = |trainer: &Trainer, logs: &mut RunLogs| -> anyhow::Result<()> {
        logs.flush()?;
        trainer.save(&checkpoint_path(&run_dir))?;
        Ok(())
    };
    let start = (Instant::now(), trainer.steps());
    let (mut failures, mut consecutive_failures) = (0u64, 0u32);
    while !trainer.finished() {
        if let Some(stop) = stop_signal.received() {
            save(&trainer, &mut logs)?;
            progress.abandon();
            println!(
                "interrupted by {} at step {}: checkpoint written to {}; continue with --resume --run-dir {}",
                stop.name,
                trainer.steps(),
                checkpoint_path(&run_dir).display(),
                run_dir.display()
            );
            return Err(Stopped(stop).into());
        }
        let report = match trainer.step(&mut env) {
            Ok(report) => report,
            Err(StepError::Failed(reason)) => {
                failures += 1;
                consecutive_failures += 1;
                trainer.abandon_episode();
                progress.suspend(|| {
                    eprintln!(
                        "step {}: {reason}; episode dropped ({failures} failures)",
                        trainer.steps()
                    )
                });
                if consecutive_failures >= args.max_failures {
                    save(&trainer, &mut logs)?;
                    bail!("{consecutive_failures} FMU step failures in a row; stopped with a checkpoint at step {}", trainer.steps());
                }
                continue;
            }
            Err(e) => {
                save(&trainer, &mut logs)?;
                return Err(e).context(format!("step {}; checkpoint written", trainer.steps()));
            }
        };
        logs.record(&report, args.log_interval)?;
        if report.episode.is_some() {
            consecutive_failures = 0;
            progress.set_message(format!(
                "mean30 {:.1}",
                trainer.running_mean().unwrap_or(f64::NAN)
            ));
        }
        progress.set_position(report.step);
        if config.eval_interval > 0 && report.step.is_multiple_of(config.eval_interval) {
            logs.flush()?;
            evaluate(
                &run_dir,
                &mut trainer,
                &mut eval_env,
                args,
                binding.as_ref(),
                &mut logs,
                &progress,
            )?;
        }
        if config.checkpoint_interval > 0 && report.step.is_multiple_of(config.checkpoint_interval)
        {
            save(&trainer, &mut logs)?;
            learning_curve(&run_dir, &run_dir.join("learning_curve.png"), &stem)?;
        }
    }
    progress.finish_and_clear();
    let elapsed = start.0.elapsed().as_secs_f64();
    save(&trainer, &mut logs)?;
    learning_curve(&run_dir, &run_dir.join("learning_curve.png"), &stem)?;
    let steps = trainer.steps() - start.1;
    println!(
        "{} steps in {elapsed:.1} s ({:.1} steps/s), running mean of 30 episodes {:.2}, {failures} FMU step failures; run folder {}",
        steps,
        steps as f64 / elapsed,
        trainer.running_mean().unwrap_or(f64::NAN),
        run_dir.display()
    );
    if let Some(best) = best::kept(&run_dir)? {
        println!(
            "best: step {}, validation mean {:.2} (std {:.2}) over {} episodes, in {} (trainer export --checkpoint best)",
            best.step,
            best.mean,
            best.std,
            best.episodes,
            best::best_path(&run_dir).display()
        );
    }
    Ok(())
}

/// Evaluates on the validation episodes, logs the row and keeps the actor if it is the best.
fn evaluate(
    run_dir: &Path,
    trainer: &mut Trainer,
    eval_env: &mut Option<FmuEnvironment>,
    args: &FitArgs,
    binding: Option<&Binding>,
    logs: &mut RunLogs,
    progress: &ProgressBar,
) -> anyhow::Result<()> {
    let env = match eval_env {
        Some(env) => env,
        None => eval_env.insert(FmuEnvironment::load(&args.fmu, binding)?),
    };
    match trainer.evaluate(env, trainer.config.eval_episodes) {
        Ok(returns) => {
            let summary = EvalSummary::of(&returns);
            let (step, mean, std) = (trainer.steps(), summary.mean, summary.std);
            let wall_clock_s = logs.wall_clock_s();
            logs.evals.row(&summary.row(step, wall_clock_s))?;
            logs.evals.flush()?;
            let validation = best::Validation {
                step,
                episodes: returns.len(),
                mean,
                std,
            };
            let kept = match best::keep_if_best(run_dir, trainer, validation)? {
                true => ", the best so far: kept as best.bin",
                false => "",
            };
            progress.suspend(|| {
                eprintln!("step {step}: evaluation mean return {mean:.2} (std {std:.2}){kept}")
            });
            Ok(())
        }
        Err(StepError::Failed(reason)) => {
            progress
                .suspend(|| eprintln!("step {}: evaluation skipped, {reason}", trainer.steps()));
            Ok(())
        }
        Err(e) => Err(e.into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_logs_reach_the_disk_every_log_interval_steps() {
        let dir = tempfile::tempdir().unwrap();
        let mut logs = RunLogs::open(dir.path(), None).unwrap();
        let episode = |step| StepReport {
            step,
            losses: None,
            episode: Some(sac::EpisodeEnd {
                index: step / 100,
                ret: -1.0,
                length: 100,
                running_mean: -1.0,
            }),
        };
        let lines = || {
            std::fs::read_to_string(dir.path().join("episodes.csv"))
                .unwrap()
                .lines()
                .count()
        };
        logs.record(&episode(150), 100).unwrap();
        assert!(lines() <= 1, "written before step 200");
        // a warm-up step (no losses row) at a multiple of --log-interval: both rows on disk
        logs.record(&episode(200), 100).unwrap();
        assert_eq!(lines(), 3);
    }
}
