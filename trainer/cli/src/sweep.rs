//! `trainer sweep`: a grid over `trainer fit` config keys x seeds, written as a plan
//! (`OUT/plan.jsonl`: one `trainer fit` command per run, with its run folder `OUT/<point>/seed<k>`
//! and effective config), then run by an engine and collected:
//!
//! - `trainer sweep GRID --out OUT`: plan, run it on this machine (`--parallel` at a time), collect;
//! - `trainer sweep GRID --out OUT --plan`: only write the plan;
//! - `trainer sweep --slurm OUT [...]`: submit the plan's unfinished runs as a Slurm job array;
//! - `trainer sweep --collect OUT`: table.md, curves.png and a summary from the runs that finished.
//!
//! A failed run is reported and left out of the statistics. Running a plan again continues every
//! run from its checkpoint (a finished run is only re-read). A stop signal (Ctrl-C) stops the
//! local engine's runs at their checkpoints (see `local`).

mod collect;
mod curves;
mod grid;
mod local;
mod plan;
mod slurm;
mod summary;

use crate::stop_signal::StopSignal;
use anyhow::{bail, Context};
use clap::Args;
use grid::Axis;
use std::path::{Path, PathBuf};

/// The options that plan a sweep, and do not apply to --slurm and --collect.
const PLANNING: [&str; 8] = [
    "fmu",
    "grid",
    "one_at_a_time",
    "seeds",
    "steps",
    "out",
    "set",
    "binding",
];

/// Options of `trainer sweep`.
#[derive(Args)]
pub struct SweepArgs {
    /// The FMU to train on.
    #[arg(long, required_unless_present_any = ["slurm", "collect"])]
    pub fmu: Option<PathBuf>,
    /// An axis of the grid, `key=v1,v2,...`: a config key of `trainer fit` (e.g. gamma, tau,
    /// buffer_size, alpha, critics, stochastic_acting) and TOML values; repeat for more axes.
    #[arg(long = "grid", value_name = "KEY=V1,V2")]
    pub grid: Vec<Axis>,
    /// Instead of every combination: the defaults plus each grid value on its own (a
    /// sensitivity study / ablation, where each point changes one key).
    #[arg(long)]
    pub one_at_a_time: bool,
    /// Seeds per grid point: 0 .. n.
    #[arg(long, default_value_t = 2)]
    pub seeds: u64,
    /// Environment steps of every run.
    #[arg(long, required_unless_present_any = ["slurm", "collect"])]
    pub steps: Option<u64>,
    /// Runs at the same time (this machine's engine).
    #[arg(long, default_value_t = 2)]
    pub parallel: usize,
    /// The sweep folder: the plan, the run folders, table.md and curves.png.
    #[arg(long, required_unless_present_any = ["slurm", "collect"])]
    pub out: Option<PathBuf>,
    /// A config setting for every run, as `trainer fit --set` takes it (e.g. eval_interval=10000).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// fmu-env binding TOML passed to every run.
    #[arg(long)]
    pub binding: Option<PathBuf>,
    /// Only write the plan (OUT/plan.jsonl) and print it; run nothing.
    #[arg(long, conflicts_with_all = ["slurm", "collect"])]
    pub plan: bool,
    /// Submit the plan in DIR (its unfinished runs) as a Slurm job array.
    #[arg(long, value_name = "DIR", conflicts_with_all = PLANNING, conflicts_with = "collect")]
    pub slurm: Option<PathBuf>,
    #[command(flatten)]
    pub slurm_options: slurm::SlurmOptions,
    /// Build table.md, curves.png and a summary in DIR from the plan's runs that finished.
    #[arg(long, value_name = "DIR", conflicts_with_all = PLANNING)]
    pub collect: Option<PathBuf>,
}

/// Runs `trainer sweep`.
pub fn run(args: &SweepArgs) -> anyhow::Result<()> {
    if let Some(dir) = &args.slurm {
        return slurm::submit(dir, &args.slurm_options);
    }
    if let Some(dir) = &args.collect {
        return collect::collect(dir);
    }
    let out = args.out.as_deref().context("--out is needed")?;
    let plan = write_plan(args, out)?;
    if args.plan {
        for entry in &plan {
            println!("{}  {}", entry.name, entry.command.join(" "));
        }
        eprintln!(
            "wrote {} ({} runs); run it with `trainer sweep --slurm {}` or by repeating this command without --plan",
            plan::path(out).display(),
            plan.len(),
            out.display()
        );
        return Ok(());
    }
    if args.parallel == 0 {
        bail!("--parallel must be at least 1");
    }
    let pending: Vec<plan::PlanEntry> = plan
        .iter()
        .filter(|e| !matches!(collect::run_state(e), collect::RunState::Finished(_)))
        .cloned()
        .collect();
    eprintln!(
        "sweep: {} runs of {} steps ({} finished before), {} at a time",
        pending.len(),
        plan[0].total_steps,
        plan.len() - pending.len(),
        args.parallel
    );
    let stop_signal = StopSignal::install().context("install the SIGINT/SIGTERM/SIGHUP handler")?;
    local::run(&pending, args.parallel, &stop_signal)?;
    collect::collect(out)
}

/// Checks the planning options, builds the plan and writes it into `out`.
fn write_plan(args: &SweepArgs, out: &Path) -> anyhow::Result<Vec<plan::PlanEntry>> {
    let fmu = args.fmu.as_deref().context("--fmu is needed")?;
    let steps = args.steps.context("--steps is needed")?;
    if !fmu.is_file() {
        bail!("FMU {} not found", fmu.display());
    }
    if args.seeds == 0 || steps == 0 {
        bail!("--seeds and --steps must be at least 1");
    }
    for (i, axis) in args.grid.iter().enumerate() {
        if args.grid[..i].iter().any(|a| a.key == axis.key) {
            bail!(
                "--grid repeats the key `{}`: give all its values in one --grid",
                axis.key
            );
        }
    }
    let points = if args.one_at_a_time {
        grid::one_at_a_time(&args.grid)
    } else {
        grid::points(&args.grid)
    };
    std::fs::create_dir_all(out).with_context(|| format!("create {}", out.display()))?;
    let spec = plan::SweepSpec {
        program: std::env::current_exe().context("find the trainer executable")?,
        fmu,
        points: &points,
        seeds: args.seeds,
        steps,
        set: &args.set,
        binding: args.binding.as_deref(),
    };
    let plan = plan::build(&spec, out)?;
    for entry in &plan {
        if let Some(why) = &entry.config_error {
            eprintln!(
                "warning: run {} will fail, trainer fit refuses its config: {why}",
                entry.name
            );
        }
    }
    plan::write(out, &plan)?;
    Ok(plan)
}
