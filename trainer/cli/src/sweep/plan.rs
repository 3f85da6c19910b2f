//! The plan of a sweep: one JSON line per run in `OUT/plan.jsonl`, with everything an engine (the
//! local pool, a Slurm array) needs to start the run or continue it: its name, its run folder,
//! the `trainer fit` command of a fresh start and of a resumed one, and the effective config that
//! command gives (computed by `trainer fit`'s own option parser and config code). Engines run the
//! plan; nothing else decides what a run is.

use super::grid::Point;
use crate::run_dir::RunDir;
use anyhow::{bail, Context};
use clap::Parser;
use sac::Matmul;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The plan's file in a sweep folder.
pub const PLAN_FILE: &str = "plan.jsonl";

/// One run of the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanEntry {
    /// Position in the plan: the Slurm array index.
    pub index: usize,
    /// `<point folder>/seed<k>`.
    pub name: String,
    /// The grid point's label (`gamma=0.9 tau=0.01`, or `defaults`).
    pub point: String,
    /// The run's seed.
    pub seed: u64,
    /// The FMU it trains on.
    pub fmu: PathBuf,
    /// Environment steps the run trains for.
    pub total_steps: u64,
    /// The run folder (see [`PlanEntry::dir`]).
    pub run_dir: PathBuf,
    /// `trainer fit ...` for a fresh start, the program first.
    pub command: Vec<String>,
    /// `trainer fit ... --resume ...`: continues the run from its checkpoint.
    pub resume_command: Vec<String>,
    /// The effective config `command` trains with (`config.toml` of the run, as JSON).
    pub config: Option<serde_json::Value>,
    /// Why `trainer fit` refuses `command`'s config, if it does (the run will fail).
    pub config_error: Option<String>,
}

/// What a sweep is made of, from `trainer sweep`'s options.
pub struct SweepSpec<'a> {
    /// The `trainer` executable the runs use.
    pub program: PathBuf,
    /// The FMU, as given.
    pub fmu: &'a Path,
    /// The grid points, in plan order.
    pub points: &'a [Point],
    /// Seeds per point: 0 .. seeds.
    pub seeds: u64,
    /// Steps of every run.
    pub steps: u64,
    /// `--set`s for every run.
    pub set: &'a [String],
    /// A binding for every run.
    pub binding: Option<&'a Path>,
}

/// `trainer fit`'s options, parsed the way `trainer fit` parses them.
#[derive(Parser)]
#[command(no_binary_name = true)]
struct FitCommand {
    #[command(flatten)]
    fit: crate::fit::FitArgs,
}

/// A path as a command argument (plans are text: paths must be UTF-8).
fn text(path: &Path) -> anyhow::Result<String> {
    path.to_str()
        .map(str::to_string)
        .with_context(|| format!("{} is not UTF-8", path.display()))
}

/// An absolute form of `path` (which must exist).
fn absolute(path: &Path) -> anyhow::Result<PathBuf> {
    std::fs::canonicalize(path).with_context(|| format!("find {}", path.display()))
}

/// The plan of `spec` with its run folders under `out` (an existing folder).
pub fn build(spec: &SweepSpec, out: &Path) -> anyhow::Result<Vec<PlanEntry>> {
    let (out, fmu) = (absolute(out)?, absolute(spec.fmu)?);
    let binding = spec.binding.map(absolute).transpose()?;
    let program = text(&spec.program)?;
    let mut plan = Vec::new();
    for point in spec.points {
        for seed in 0..spec.seeds {
            let name = format!("{}/seed{seed}", point.folder());
            let run_dir = out.join(&name);
            let common = [
                "fit".to_string(),
                text(&fmu)?,
                "--run-dir".into(),
                text(&run_dir)?,
                "--total-steps".into(),
                spec.steps.to_string(),
            ];
            let binding_args = match &binding {
                Some(b) => vec!["--binding".to_string(), text(b)?],
                None => vec![],
            };
            let settings = spec
                .set
                .iter()
                .cloned()
                .chain(point.settings.iter().map(|(k, v)| format!("{k}={v}")));
            let mut fresh: Vec<String> = common.to_vec();
            fresh.extend(["--seed".to_string(), seed.to_string()]);
            fresh.extend(settings.flat_map(|s| ["--set".to_string(), s]));
            fresh.extend(binding_args.iter().cloned());
            let mut resume: Vec<String> = common.to_vec();
            resume.push("--resume".into());
            resume.extend(binding_args);
            let (config, config_error) = match pinned_config(&mut fresh) {
                Ok(config) => (Some(config), None),
                Err(e) => (None, Some(format!("{e:#}"))),
            };
            plan.push(PlanEntry {
                index: plan.len(),
                name,
                point: point.label(),
                seed,
                fmu: fmu.clone(),
                total_steps: spec.steps,
                run_dir,
                command: std::iter::once(program.clone()).chain(fresh).collect(),
                resume_command: std::iter::once(program.clone()).chain(resume).collect(),
                config,
                config_error,
            });
        }
    }
    Ok(plan)
}

/// The config the fresh command `fit ARGS` trains with, as JSON; a `matmul = "auto"` is pinned in
/// the command to the mode it stands for in this build (`--set matmul=...`), so that a sweep
/// continued by a later build, whose `auto` may mean another mode, keeps its numerics.
fn pinned_config(fresh: &mut Vec<String>) -> anyhow::Result<serde_json::Value> {
    let config = effective_config(&fresh[1..])?;
    if config["matmul"] != Matmul::Auto.to_string() {
        return Ok(config);
    }
    let resolved = Matmul::Auto.resolved();
    fresh.extend(["--set".to_string(), format!("matmul=\"{resolved}\"")]);
    effective_config(&fresh[1..])
}

/// The config `trainer fit ARGS` would train with, as JSON.
fn effective_config(args: &[String]) -> anyhow::Result<serde_json::Value> {
    let command = FitCommand::try_parse_from(args).map_err(|e| anyhow::anyhow!("{e}"))?;
    let config = crate::fit::effective_config(&command.fit)?;
    let table: toml::Table = config.to_toml().parse()?;
    Ok(serde_json::to_value(table)?)
}

/// `DIR/plan.jsonl`.
pub fn path(dir: &Path) -> PathBuf {
    dir.join(PLAN_FILE)
}

/// Reads the plan of the sweep folder `dir`.
pub fn read(dir: &Path) -> anyhow::Result<Vec<PlanEntry>> {
    let file = path(dir);
    let text = std::fs::read_to_string(&file).with_context(|| {
        format!(
            "read {} (write a plan with `trainer sweep ... --out {} --plan`)",
            file.display(),
            dir.display()
        )
    })?;
    let plan: Vec<PlanEntry> = text
        .lines()
        .enumerate()
        .map(|(i, line)| {
            serde_json::from_str(line).with_context(|| format!("{} line {}", file.display(), i + 1))
        })
        .collect::<anyhow::Result<_>>()?;
    if plan.is_empty() {
        bail!("{} holds no runs", file.display());
    }
    if let Some((i, _)) = plan.iter().enumerate().find(|(i, e)| e.index != *i) {
        bail!(
            "{} line {}: index {} out of order",
            file.display(),
            i + 1,
            plan[i].index
        );
    }
    Ok(plan)
}

/// Writes the plan into `dir` atomically (a temporary file renamed over it). A plan already there
/// must describe the same runs (only the program's path and the thread count may differ): a sweep
/// folder holds one sweep, and its runs are never mixed with another's.
pub fn write(dir: &Path, plan: &[PlanEntry]) -> anyhow::Result<()> {
    let file = path(dir);
    if file.exists() {
        let old = read(dir)?;
        let runs = |p: &[PlanEntry]| -> Vec<PlanEntry> { p.iter().map(as_compared).collect() };
        if runs(&old) != runs(plan) {
            let differs = old
                .iter()
                .zip(plan)
                .find(|(a, b)| as_compared(a) != as_compared(b))
                .map(|(a, b)| match (mode(a), mode(b)) {
                    (Some(then), Some(now)) if then != now => format!(
                        "run {} differs: it trains with matmul = \"{then}\", this sweep with \"{now}\"; add --set matmul=\"{then}\" to continue it",
                        a.name
                    ),
                    _ => format!("run {} differs", a.name),
                })
                .unwrap_or_else(|| format!("{} runs there, {} now", old.len(), plan.len()));
            bail!(
                "{} holds another sweep's plan ({differs}): use another --out, or delete that plan to replace it",
                file.display()
            );
        }
    }
    let mut text = String::new();
    for entry in plan {
        text += &serde_json::to_string(entry)?;
        text.push('\n');
    }
    let temporary = dir.join(format!(".{PLAN_FILE}.tmp"));
    std::fs::write(&temporary, text).with_context(|| format!("write {}", temporary.display()))?;
    std::fs::rename(&temporary, &file).with_context(|| format!("write {}", file.display()))
}

/// The entry as plans are compared across builds: its program's path blanked, its thread count
/// left out (it changes no bit, and its default went from 1 to "auto"), and its product mode
/// compared through the config alone, where a plan written before modes were pinned says `auto`,
/// which then meant `f32`.
fn as_compared(entry: &PlanEntry) -> PlanEntry {
    let mut entry = entry.clone();
    entry.command[0].clear();
    entry.resume_command[0].clear();
    if let Some(config) = entry.config.as_mut().and_then(|c| c.as_object_mut()) {
        config.remove("threads");
        if config.get("matmul").and_then(|m| m.as_str()) == Some("auto") {
            config.insert("matmul".into(), Matmul::F32.to_string().into());
        }
    }
    let words = std::mem::take(&mut entry.command);
    let mut i = 0;
    while i < words.len() {
        let next = words.get(i + 1).map(String::as_str);
        match words[i] == "--set" && next.is_some_and(|w| w.starts_with("matmul=")) {
            true => i += 2,
            false => {
                entry.command.push(words[i].clone());
                i += 1;
            }
        }
    }
    entry
}

/// The product mode of a compared entry's config, if it has one.
fn mode(entry: &PlanEntry) -> Option<String> {
    let config = as_compared(entry).config?;
    Some(config.get("matmul")?.as_str()?.to_string())
}

impl PlanEntry {
    /// The run folder.
    pub fn dir(&self) -> RunDir {
        RunDir::new(&self.run_dir)
    }

    /// The command an engine runs now: resume if the run folder holds a checkpoint, else fresh.
    pub fn next_command(&self) -> &[String] {
        if self.dir().checkpoint().exists() {
            &self.resume_command
        } else {
            &self.command
        }
    }
}
