//! `trainer sweep --collect DIR`: the table, the curves and a summary from whatever runs of DIR's
//! plan have finished, whichever engine ran them; the others are listed as missing (not started,
//! running, interrupted) or failed, with the reason.

use super::curves;
use super::plan::{self, PlanEntry};
use super::summary::{self, PointRuns, RunCurve};
use anyhow::{bail, Context};
use std::path::Path;

/// Where a run of the plan stands, from its run folder.
pub enum RunState {
    /// It trained all its steps.
    Finished(RunCurve),
    /// It has not (yet) trained all its steps, and may still: why.
    Missing(String),
    /// Its last `trainer fit` failed: why.
    Failed(String),
}

/// Exit statuses of a `trainer fit` stopped by SIGHUP, SIGINT or SIGTERM with a checkpoint.
const STOPPED_BY_SIGNAL: [i32; 3] = [129, 130, 143];

/// The state of `entry`'s run.
pub fn run_state(entry: &PlanEntry) -> RunState {
    let dir = entry.dir();
    let log = dir.fit_log();
    let exit: Option<i32> = std::fs::read_to_string(dir.fit_exit())
        .ok()
        .and_then(|t| t.trim().parse().ok());
    let checkpoint = dir.checkpoint();
    let steps = match checkpoint.exists().then(|| sac::Trainer::load(&checkpoint)) {
        Some(Ok(trainer)) => Some(trainer.steps()),
        Some(Err(e)) => return RunState::Failed(format!("{}: {e}", checkpoint.display())),
        None => None,
    };
    match (exit, steps) {
        (Some(code), _) if code != 0 && !STOPPED_BY_SIGNAL.contains(&code) => {
            RunState::Failed(format!(
                "trainer fit exited with status {code}; see {}",
                log.display()
            ))
        }
        (_, Some(steps)) if steps >= entry.total_steps => match RunCurve::read(&dir) {
            Ok(curve) => RunState::Finished(curve),
            Err(e) => RunState::Failed(format!("{e:#}")),
        },
        (Some(code), Some(steps)) => RunState::Missing(format!(
            "stopped (exit status {code}) at step {steps} of {}: submit again to continue",
            entry.total_steps
        )),
        (None, Some(steps)) => RunState::Missing(format!(
            "running, or killed, with a checkpoint at step {steps} of {}",
            entry.total_steps
        )),
        (Some(0), None) => kept_without_checkpoint(entry),
        (Some(code), None) => RunState::Failed(format!(
            "trainer fit exited with status {code} before its first checkpoint; see {}",
            log.display()
        )),
        (None, None) if log.exists() => {
            RunState::Missing("started, no checkpoint yet (running, or killed)".into())
        }
        (None, None) => RunState::Missing("not started".into()),
    }
}

/// A run whose `trainer fit` exited 0 (it trained all its steps) and whose checkpoint is gone:
/// removed to save space, or its logs kept without it (scripts/sweep-archive.sh).
fn kept_without_checkpoint(entry: &PlanEntry) -> RunState {
    match RunCurve::read(&entry.dir()) {
        Ok(curve) => RunState::Finished(curve),
        Err(e) => RunState::Failed(format!(
            "trainer fit exited with status 0, its checkpoint is gone, and its logs cannot be read: {e:#}"
        )),
    }
}

/// Reads DIR's plan and every run's state; writes table.md and curves.png into DIR and prints
/// the table and a summary. Fails when no run has finished.
pub fn collect(dir: &Path) -> anyhow::Result<()> {
    let plan = plan::read(dir)?;
    let mut points: Vec<PointRuns> = Vec::new();
    for entry in &plan {
        if points.last().is_none_or(|p| p.label != entry.point) {
            points.push(PointRuns {
                label: entry.point.clone(),
                curves: vec![],
                failures: vec![],
                missing: vec![],
            });
        }
        let point = points.last_mut().expect("pushed");
        match run_state(entry) {
            RunState::Finished(curve) => point.curves.push((entry.seed, curve)),
            RunState::Missing(why) => point.missing.push((entry.seed, why)),
            RunState::Failed(why) => point.failures.push((entry.seed, why)),
        }
    }
    let fmu_name = plan[0]
        .fmu
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let seeds = plan.iter().map(|e| e.seed + 1).max().unwrap_or(0);
    let title = format!(
        "Sweep on {fmu_name}: {} steps, {seeds} seeds per setting",
        plan[0].total_steps
    );
    let table = summary::table(&title, &points);
    let (table_path, png_path) = (dir.join("table.md"), dir.join("curves.png"));
    std::fs::write(&table_path, &table)
        .with_context(|| format!("write {}", table_path.display()))?;
    curves::draw(&png_path, &title, &points)?;
    let count = |f: fn(&PointRuns) -> usize| points.iter().map(f).sum::<usize>();
    let finished = count(|p| p.curves.len());
    print!("{table}");
    println!(
        "\n{finished} of {} runs finished, {} missing, {} failed; wrote {} and {}",
        plan.len(),
        count(|p| p.missing.len()),
        count(|p| p.failures.len()),
        table_path.display(),
        png_path.display()
    );
    if finished == 0 {
        bail!(
            "no run of {} has finished (see the fit.log files under {})",
            plan::path(dir).display(),
            dir.display()
        );
    }
    Ok(())
}
