//! `trainer fit model.fmu`: trains SAC on the FMU and keeps everything in a run folder (see
//! `run_dir` for its layout): the effective config, the logs, the learning curve, the command
//! lines and checkpoint.bin (the whole training state, written atomically). `--resume` continues
//! a run bit-identically. Ctrl-C, SIGTERM and SIGHUP write a checkpoint and exit with 128 + the
//! signal's number (130, 143, 129); the logs are on disk at least every `--log-interval` steps.

mod logs;

use crate::best;
use crate::environment::{FmuEnvironment, StepError};
use crate::export::EnvironmentRecord;
use crate::plot::learning_curve;
use crate::run_dir::{same_contents, RunDir, Session};
use crate::settings::{self, Setting};
use crate::shell;
use crate::stop_signal::{Stop, StopSignal, Stopped};
use anyhow::{bail, Context};
use clap::Args;
use fmu_env::{Binding, EnvSpec};
use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use logs::RunLogs;
use sac::{Algorithm, Alpha, Config, StepReport, Threads, Trainer};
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
    /// Continue the run in --run-dir from its checkpoint (only the schedule may change: when to
    /// stop, evaluate and checkpoint; and matmul when set explicitly).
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
    #[arg(long, value_parser = settings::word::<Algorithm>)]
    pub algorithm: Option<Algorithm>,
    /// Temperature: "auto" or a number.
    #[arg(long)]
    pub alpha: Option<Alpha>,
    /// Q-networks: 2, or 1 for the single-critic ablation.
    #[arg(long)]
    pub critics: Option<usize>,
    /// Act with tanh(μ) instead of sampling (the non-stochastic-actions ablation).
    #[arg(long)]
    pub mean_actions: bool,
    /// Steps between deterministic evaluations (0: none).
    #[arg(long)]
    pub eval_interval: Option<u64>,
    /// The learner's threads: a count, or auto (the default: the faster of 1 and every core,
    /// measured at the start of the session).
    #[arg(long)]
    pub threads: Option<Threads>,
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

impl FitArgs {
    /// Whether this session starts the run or continues it.
    fn session(&self) -> Session {
        match self.resume {
            true => Session::Resumed,
            false => Session::Fresh,
        }
    }

    /// The folder of the run `--resume` continues.
    fn resumed_dir(&self) -> anyhow::Result<RunDir> {
        let path = self
            .run_dir
            .as_deref()
            .context("--resume needs --run-dir")?;
        Ok(RunDir::new(path))
    }

    /// The config settings of the command line: the flags, each a shorthand for one config key,
    /// then the `--set`s in order (a later setting of a key wins).
    fn settings(&self) -> anyhow::Result<Vec<Setting>> {
        let int = |v: u64| toml::Value::Integer(v as i64);
        let count = |v: usize| toml::Value::Integer(v as i64);
        let flags = [
            ("--seed", "seed", self.seed.map(int)),
            ("--total-steps", "total_steps", self.total_steps.map(int)),
            ("--warmup-steps", "warmup_steps", self.warmup_steps.map(int)),
            (
                "--algorithm",
                "algorithm",
                self.algorithm.map(to_toml).transpose()?,
            ),
            ("--alpha", "alpha", self.alpha.map(to_toml).transpose()?),
            ("--critics", "critics", self.critics.map(count)),
            (
                "--mean-actions",
                "stochastic_acting",
                self.mean_actions.then_some(false.into()),
            ),
            (
                "--eval-interval",
                "eval_interval",
                self.eval_interval.map(int),
            ),
            (
                "--threads",
                "threads",
                self.threads.map(to_toml).transpose()?,
            ),
        ];
        let flags = flags
            .into_iter()
            .filter_map(|(flag, key, value)| Some(Setting::flag(flag, key, value?)));
        let sets = self.set.iter().map(|pair| Setting::parse(pair));
        flags.map(Ok).chain(sets).collect()
    }
}

/// A flag's typed value as the TOML of its config key.
fn to_toml(value: impl serde::Serialize) -> anyhow::Result<toml::Value> {
    Ok(toml::Value::try_from(value)?)
}

/// The effective configuration of a new run: defaults, then the TOML file, then the flags and
/// `--set`s.
pub(crate) fn effective_config(args: &FitArgs) -> anyhow::Result<Config> {
    let table = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("config {}", path.display()))?;
            text.parse::<toml::Table>()
                .with_context(|| format!("config {}", path.display()))?
        }
        None => toml::Table::new(),
    };
    settings::apply(table, &args.settings()?)
}

/// A resumed run's config with this session's changes, which may only be its schedule (and
/// matmul, explicitly; see `settings::on_resume`).
fn resumed_config(config: &Config, args: &FitArgs) -> anyhow::Result<Config> {
    if args.config.is_some() {
        bail!("--resume keeps the run's config: --config cannot change");
    }
    let config = settings::apply_on_resume(config, &args.settings()?)?;
    check_resumed_matmul(&config)?;
    Ok(config)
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

/// The binding file of this session: --binding, or on --resume the run's copy (a --binding that
/// differs from it is refused).
fn session_binding(args: &FitArgs) -> anyhow::Result<Option<PathBuf>> {
    if !args.resume {
        return Ok(args.binding.clone());
    }
    match (&args.binding, args.resumed_dir()?.recorded_binding()) {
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

/// The trainer of a resumed run, from its checkpoint, with the environment where it stopped.
fn resumed_trainer(args: &FitArgs, env: &mut FmuEnvironment) -> anyhow::Result<(Trainer, RunDir)> {
    let dir = args.resumed_dir()?;
    let mut trainer = Trainer::load(&dir.checkpoint())?;
    trainer.config = resumed_config(&trainer.config, args)?;
    trainer
        .restore_environment(env)
        .map_err(|e| anyhow::anyhow!("resume: {e}"))?;
    Ok((trainer, dir))
}

/// The trainer of a new run, and its folder (created, with the binding's copy).
fn new_trainer(
    args: &FitArgs,
    env: &FmuEnvironment,
    binding_file: Option<&Path>,
) -> anyhow::Result<(Trainer, RunDir)> {
    let config = effective_config(args)?;
    config.matmul.kernel()?; // a mode this machine cannot run is refused up front
    let dir = RunDir::new(args.run_dir.clone().unwrap_or_else(|| {
        PathBuf::from(format!("runs/{}-seed{}", fmu_stem(&args.fmu), config.seed))
    }));
    if dir.checkpoint().exists() {
        bail!(
            "{} already holds a run: pass --resume, or another --run-dir",
            dir.path().display()
        );
    }
    if std::fs::read_to_string(dir.fit_exit()).is_ok_and(|exit| exit.trim() == "0") {
        bail!(
            "{} holds a finished run kept without its checkpoint (fit.exit reads 0): use another --run-dir, or remove the folder to train it again",
            dir.path().display()
        );
    }
    std::fs::create_dir_all(dir.path())
        .with_context(|| format!("create {}", dir.path().display()))?;
    dir.record_binding(binding_file)?;
    let spec = env.spec();
    let (observations, actions) = (spec.observation_names.len(), spec.action_names.len());
    let trainer = Trainer::new(config, observations, actions);
    // after Trainer::new: the config as the run records it (matmul = "auto" resolved)
    best::refuse_foreign(&dir, &trainer.config)?;
    Ok((trainer, dir))
}

/// Chooses the session's learner threads (`threads = "auto"` measures them) and says what was
/// chosen and why.
fn report_threads(trainer: &mut Trainer) -> anyhow::Result<()> {
    let configured = trainer.config.threads;
    let (threads, measured) = trainer.choose_threads()?;
    let rates: Vec<String> = measured
        .iter()
        .map(|(n, rate)| format!("{n}: {rate:.1} updates/s"))
        .collect();
    match rates.is_empty() {
        true => eprintln!("learner threads: {threads} (threads = {configured})"),
        false => eprintln!(
            "learner threads: {threads}, the fastest measured (threads = {configured}; {})",
            rates.join(", ")
        ),
    }
    Ok(())
}

/// The FMU's file name without its extension: the run's name in titles and default folders.
fn fmu_stem(fmu: &Path) -> String {
    fmu.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into())
}

/// Writes the session's records into the run folder: the effective config, the environment, and
/// the command line (appended on --resume).
fn write_records(
    dir: &RunDir,
    args: &FitArgs,
    config: &Config,
    spec: &EnvSpec,
) -> anyhow::Result<()> {
    std::fs::write(dir.config(), config.to_toml())?;
    let record = EnvironmentRecord {
        fmu: std::fs::canonicalize(&args.fmu).unwrap_or_else(|_| args.fmu.clone()),
        observation_names: spec.observation_names.clone(),
        action_names: spec.action_names.clone(),
        action_low: spec.action_low.clone(),
        action_high: spec.action_high.clone(),
    };
    std::fs::write(dir.environment(), toml::to_string(&record)?)?;
    let words: Vec<String> = std::env::args_os()
        .map(|w| w.to_string_lossy().into_owned())
        .collect();
    dir.record_command(&shell::command_line(&words), args.session())
}

/// The progress bar: steps, rate, ETA and the running mean.
fn progress_bar(total_steps: u64, position: u64) -> ProgressBar {
    let rate = |state: &ProgressState, w: &mut dyn std::fmt::Write| {
        let _ = write!(w, "{:.0} steps/s", state.per_sec());
    };
    let style =
        ProgressStyle::with_template("{bar:30} {pos}/{len} steps  {rate}  ETA {eta}  {msg}")
            .expect("valid template")
            .with_key("rate", rate);
    let progress = ProgressBar::new(total_steps).with_position(position);
    progress.set_style(style);
    progress
}

/// The failure policy: a failed FMU step drops its episode; `max_in_a_row` failures without an
/// episode finishing in between stop the run (with a checkpoint).
struct Failures {
    total: u64,
    in_a_row: u32,
    max_in_a_row: u32,
}

/// Whether `step` is a multiple of a nonzero `interval`.
fn due(step: u64, interval: u64) -> bool {
    interval > 0 && step.is_multiple_of(interval)
}

/// One `trainer fit` session's training: the trainer, its environments, the run folder and its logs.
struct Training {
    trainer: Trainer,
    env: FmuEnvironment,
    /// The validation episodes' own instance, loaded at the first evaluation.
    eval_env: Option<FmuEnvironment>,
    fmu: PathBuf,
    binding: Option<Binding>,
    dir: RunDir,
    /// The run's best.bin score, read once (a damaged file is refused before training).
    best: best::KeptBest,
    logs: RunLogs,
    progress: ProgressBar,
}

impl Training {
    /// Loads the FMU and the trainer (new, or from the checkpoint on --resume) and writes the
    /// run's records.
    fn start(args: &FitArgs) -> anyhow::Result<Training> {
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
        let (mut trainer, dir) = match args.session() {
            Session::Resumed => resumed_trainer(args, &mut env)?,
            Session::Fresh => new_trainer(args, &env, binding_file.as_deref())?,
        };
        let best = best::KeptBest::read(&dir)?;
        write_records(&dir, args, &trainer.config, env.spec())?;
        report_threads(&mut trainer)?;
        let resume_step = args.resume.then(|| trainer.steps());
        Ok(Training {
            best,
            logs: RunLogs::open(&dir, resume_step)?,
            progress: progress_bar(trainer.config.total_steps, trainer.steps()),
            trainer,
            env,
            eval_env: None,
            fmu: args.fmu.clone(),
            binding,
            dir,
        })
    }

    /// Trains to the total steps; a stop signal, an FMU error or the failure policy end the
    /// session early, with a checkpoint. Returns the failed steps.
    fn train(&mut self, stop_signal: &StopSignal, args: &FitArgs) -> anyhow::Result<u64> {
        let mut failures = Failures {
            total: 0,
            in_a_row: 0,
            max_in_a_row: args.max_failures,
        };
        while !self.trainer.finished() {
            if let Some(stop) = stop_signal.received() {
                return Err(self.stop(stop)?.into());
            }
            match self.trainer.step(&mut self.env) {
                Ok(report) => {
                    if report.episode.is_some() {
                        failures.in_a_row = 0;
                    }
                    self.after_step(&report, args.log_interval)?;
                }
                Err(StepError::Failed(reason)) => self.step_failed(&reason, &mut failures)?,
                Err(e) => {
                    self.save()?;
                    let at = format!("step {}; checkpoint written", self.trainer.steps());
                    return Err(e).context(at);
                }
            }
        }
        Ok(failures.total)
    }

    /// Writes the checkpoint after a stop signal and says how to continue.
    fn stop(&mut self, stop: Stop) -> anyhow::Result<Stopped> {
        self.save()?;
        self.progress.abandon();
        println!(
            "interrupted by {} at step {}: checkpoint written to {}; continue with --resume --run-dir {}",
            stop.name,
            self.trainer.steps(),
            self.dir.checkpoint().display(),
            self.dir.path().display()
        );
        Ok(Stopped(stop))
    }

    /// Drops the episode of a failed FMU step; stops the run when the policy says so.
    fn step_failed(&mut self, reason: &str, failures: &mut Failures) -> anyhow::Result<()> {
        failures.total += 1;
        failures.in_a_row += 1;
        self.trainer.abandon_episode();
        let (step, total) = (self.trainer.steps(), failures.total);
        self.progress
            .suspend(|| eprintln!("step {step}: {reason}; episode dropped ({total} failures)"));
        if failures.in_a_row >= failures.max_in_a_row {
            self.save()?;
            bail!(
                "{} FMU step failures in a row; stopped with a checkpoint at step {step}",
                failures.in_a_row
            );
        }
        Ok(())
    }

    /// Logs the step, moves the progress bar, and evaluates and checkpoints when they are due.
    fn after_step(&mut self, report: &StepReport, log_interval: u64) -> anyhow::Result<()> {
        self.logs.record(report, log_interval)?;
        if report.episode.is_some() {
            let mean = self.trainer.running_mean().unwrap_or(f64::NAN);
            self.progress.set_message(format!("mean30 {mean:.1}"));
        }
        self.progress.set_position(report.step);
        let config = &self.trainer.config;
        let (eval_interval, checkpoint_interval) =
            (config.eval_interval, config.checkpoint_interval);
        if due(report.step, eval_interval) {
            self.logs.flush()?;
            self.evaluate()?;
        }
        if due(report.step, checkpoint_interval) {
            self.save()?;
            self.draw_learning_curve()?;
        }
        Ok(())
    }

    /// Evaluates on the validation episodes, logs the row and keeps the actor if it is the best.
    fn evaluate(&mut self) -> anyhow::Result<()> {
        let env = match &mut self.eval_env {
            Some(env) => env,
            None => self
                .eval_env
                .insert(FmuEnvironment::load(&self.fmu, self.binding.as_ref())?),
        };
        let step = self.trainer.steps();
        let returns = match self
            .trainer
            .evaluate(env, self.trainer.config.eval_episodes)
        {
            Ok(returns) => returns,
            Err(StepError::Failed(reason)) => {
                self.progress
                    .suspend(|| eprintln!("step {step}: evaluation skipped, {reason}"));
                return Ok(());
            }
            Err(e) => return Err(e.into()),
        };
        let summary = self.logs.evaluation(step, &returns)?;
        let (mean, std) = (summary.mean, summary.std);
        let validation = best::Validation {
            step,
            episodes: returns.len(),
            mean,
            std,
        };
        best::keep_evaluated(&self.dir, &self.trainer, validation)?;
        let kept = match self
            .best
            .keep_if_better(&self.dir, &self.trainer, validation)?
        {
            true => ", the best so far: kept as best.bin",
            false => "",
        };
        self.progress.suspend(|| {
            eprintln!("step {step}: evaluation mean return {mean:.2} (std {std:.2}){kept}")
        });
        Ok(())
    }

    /// Flushes the logs and writes the checkpoint.
    fn save(&mut self) -> anyhow::Result<()> {
        self.logs.flush()?;
        self.trainer.save(&self.dir.checkpoint())?;
        Ok(())
    }

    /// Draws learning_curve.png from the logs.
    fn draw_learning_curve(&self) -> anyhow::Result<()> {
        learning_curve(&self.dir, &fmu_stem(&self.fmu))
    }

    /// Ends a session that trained to its total steps: checkpoint, curve, and the summary lines.
    fn finish(mut self, started: (Instant, u64), failures: u64) -> anyhow::Result<()> {
        self.progress.finish_and_clear();
        let elapsed = started.0.elapsed().as_secs_f64();
        self.save()?;
        self.draw_learning_curve()?;
        let steps = self.trainer.steps() - started.1;
        println!(
            "{} steps in {elapsed:.1} s ({:.1} steps/s), running mean of 30 episodes {:.2}, {failures} FMU step failures; run folder {}",
            steps,
            steps as f64 / elapsed,
            self.trainer.running_mean().unwrap_or(f64::NAN),
            self.dir.path().display()
        );
        if let Some(best) = self.best.score() {
            println!(
                "best: step {}, validation mean {:.2} (std {:.2}) over {} episodes, in {} (trainer export --checkpoint best)",
                best.step,
                best.mean,
                best.std,
                best.episodes,
                self.dir.best().display()
            );
        }
        Ok(())
    }
}

/// Runs `trainer fit`.
pub fn run(args: &FitArgs) -> anyhow::Result<()> {
    let mut session = Training::start(args)?;
    let stop_signal = StopSignal::install().context("install the SIGINT/SIGTERM/SIGHUP handler")?;
    let started = (Instant::now(), session.trainer.steps());
    let failures = session.train(&stop_signal, args)?;
    session.finish(started, failures)
}
