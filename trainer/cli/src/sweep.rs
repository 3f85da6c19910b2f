//! `trainer sweep`: a grid over `trainer fit` config keys x seeds, each run a child process
//! `trainer fit` with its own run folder (`OUT/<point>/seed<k>`, its output in `fit.log` there), at
//! most `--parallel` at a time; then table.md and curves.png in OUT. A failed run is reported and
//! left out of the statistics; the other runs go on. Running the same sweep again resumes every run
//! from its checkpoint (a finished run is only re-read).

mod curves;
mod grid;
mod summary;

use anyhow::{bail, Context};
use clap::Args;
use grid::{Axis, Point};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
use summary::{PointRuns, RunCurve};

/// Options of `trainer sweep`.
#[derive(Args)]
pub struct SweepArgs {
    /// The FMU to train on.
    #[arg(long)]
    pub fmu: PathBuf,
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
    #[arg(long)]
    pub steps: u64,
    /// Runs at the same time.
    #[arg(long, default_value_t = 2)]
    pub parallel: usize,
    /// The sweep folder.
    #[arg(long)]
    pub out: PathBuf,
    /// A config setting for every run, as `trainer fit --set` takes it (e.g. eval_interval=10000).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// fmu-env binding TOML passed to every run.
    #[arg(long)]
    pub binding: Option<PathBuf>,
}

/// One child `trainer fit`.
struct Job {
    point: usize,
    seed: u64,
    dir: PathBuf,
}

/// Runs `trainer sweep`.
pub fn run(args: &SweepArgs) -> anyhow::Result<()> {
    if !args.fmu.is_file() {
        bail!("FMU {} not found", args.fmu.display());
    }
    if args.seeds == 0 || args.parallel == 0 || args.steps == 0 {
        bail!("--seeds, --parallel and --steps must be at least 1");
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
    let jobs: Vec<Job> = points
        .iter()
        .enumerate()
        .flat_map(|(i, p)| (0..args.seeds).map(move |seed| (i, p, seed)))
        .map(|(point, p, seed)| Job {
            point,
            seed,
            dir: args.out.join(p.folder()).join(format!("seed{seed}")),
        })
        .collect();
    std::fs::create_dir_all(&args.out).with_context(|| format!("create {}", args.out.display()))?;
    let exe = std::env::current_exe().context("find the trainer executable")?;
    eprintln!(
        "sweep: {} points x {} seeds = {} runs of {} steps, {} at a time",
        points.len(),
        args.seeds,
        jobs.len(),
        args.steps,
        args.parallel
    );

    let outcomes: Vec<Mutex<Option<Result<(), String>>>> =
        jobs.iter().map(|_| Mutex::new(None)).collect();
    let (next, done) = (AtomicUsize::new(0), AtomicUsize::new(0));
    std::thread::scope(|scope| {
        for _ in 0..args.parallel.min(jobs.len()) {
            scope.spawn(|| {
                let mut index = next.fetch_add(1, Ordering::SeqCst);
                while let Some(job) = jobs.get(index) {
                    let start = Instant::now();
                    let outcome = run_child(&exe, args, &points[job.point], job);
                    let finished = done.fetch_add(1, Ordering::SeqCst) + 1;
                    let status = match &outcome {
                        Ok(()) => format!("done in {:.1} s", start.elapsed().as_secs_f64()),
                        Err(why) => format!("FAILED: {why}"),
                    };
                    eprintln!(
                        "[{finished}/{}] {} seed {}: {status}",
                        jobs.len(),
                        points[job.point].label(),
                        job.seed
                    );
                    *outcomes[index].lock().expect("no poisoned outcome") = Some(outcome);
                    index = next.fetch_add(1, Ordering::SeqCst);
                }
            });
        }
    });

    let mut runs: Vec<PointRuns> = points
        .iter()
        .map(|p| PointRuns {
            label: p.label(),
            curves: vec![],
            failures: vec![],
        })
        .collect();
    for (job, outcome) in jobs.iter().zip(outcomes) {
        let outcome = outcome
            .into_inner()
            .expect("no poisoned outcome")
            .unwrap_or_else(|| Err("not run".into()));
        let curve = outcome.and_then(|()| RunCurve::read(&job.dir).map_err(|e| format!("{e:#}")));
        match curve {
            Ok(curve) => runs[job.point].curves.push((job.seed, curve)),
            Err(why) => runs[job.point].failures.push((job.seed, why)),
        }
    }
    let fmu_name = args
        .fmu
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = format!(
        "Sweep on {fmu_name}: {} steps, {} seeds per setting",
        args.steps, args.seeds
    );
    let table = summary::table(&title, &runs);
    std::fs::write(args.out.join("table.md"), &table).context("write table.md")?;
    curves::draw(&args.out.join("curves.png"), &title, &runs)?;
    print!("{table}");
    println!(
        "\nwrote {} and {}",
        args.out.join("table.md").display(),
        args.out.join("curves.png").display()
    );
    if runs.iter().all(|p| p.curves.is_empty()) {
        bail!(
            "every run failed (see the fit.log files under {})",
            args.out.display()
        );
    }
    Ok(())
}

/// Runs one `trainer fit` (resuming it if its folder holds a checkpoint); the reason if it failed.
fn run_child(exe: &Path, args: &SweepArgs, point: &Point, job: &Job) -> Result<(), String> {
    std::fs::create_dir_all(&job.dir).map_err(|e| format!("create {}: {e}", job.dir.display()))?;
    let log_path = job.dir.join("fit.log");
    let log = std::fs::File::create(&log_path)
        .map_err(|e| format!("create {}: {e}", log_path.display()))?;
    let log_err = log
        .try_clone()
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
    let mut command = Command::new(exe);
    command
        .arg("fit")
        .arg(&args.fmu)
        .arg("--run-dir")
        .arg(&job.dir)
        .arg("--total-steps")
        .arg(args.steps.to_string());
    if crate::fit::checkpoint_path(&job.dir).exists() {
        command.arg("--resume");
    } else {
        command.arg("--seed").arg(job.seed.to_string());
        let settings = args
            .set
            .iter()
            .cloned()
            .chain(point.settings.iter().map(|(k, v)| format!("{k}={v}")));
        for setting in settings {
            command.arg("--set").arg(setting);
        }
    }
    if let Some(binding) = &args.binding {
        command.arg("--binding").arg(binding);
    }
    let status = command
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(log_err)
        .status()
        .map_err(|e| format!("start {}: {e}", exe.display()))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "trainer fit exited with {status}; see {}",
            log_path.display()
        ))
    }
}
