//! The local engine: runs a plan's entries as child processes on this machine, at most
//! `parallel` at a time, each continuing from its checkpoint when its run folder holds one.
//!
//! The pool: `parallel` scoped worker threads take the next entry from one shared index (in plan
//! order; no lock is held while a run goes on) and send its outcome over a channel; this thread
//! prints one line per finished run. Runs side by side learn on one thread each: a run whose
//! plan leaves `threads = "auto"` gets `--set threads=1` (the last setting wins) when more than
//! one run goes at a time, since its measurement would see the others, and `--set threads=auto`
//! otherwise, so a run resumed alone measures again (the count never changes the bits).
//!
//! Stopping: each run goes in its own process group, so a signal meant for the sweep (Ctrl-C in
//! its terminal, `kill` of its process or its group) reaches the sweep only, whatever its
//! inherited dispositions (a shell's `&` ignores SIGINT). The sweep passes a stop signal on to
//! each run going on exactly once (a second one would end a run without its checkpoint), waits
//! for them to write their checkpoints, starts no further run and exits with 128 + the signal's
//! number; the same command then continues every run.

use super::plan::PlanEntry;
use crate::run_dir::{RunDir, LOGS};
use crate::stop_signal::{Stop, StopSignal, Stopped};
use anyhow::{bail, Context};
use sac::Threads;
use std::io::Write;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How often a worker looks at its run and at the stop signal.
const POLL: Duration = Duration::from_millis(50);

/// How a run that did not fail ended.
enum Ended {
    /// It reached its last step.
    Finished,
    /// It stopped at a checkpoint on the stop signal the sweep passed on.
    Stopped(Stop),
}

/// Runs every entry of `plan`, `parallel` at a time, printing one line per ended run; after a
/// stop signal no further run starts, and the error names the signal once the runs going on
/// have stopped at their checkpoints.
pub fn run(plan: &[PlanEntry], parallel: usize, stop_signal: &StopSignal) -> Result<(), Stopped> {
    let next = AtomicUsize::new(0);
    let (outcomes, ended) = mpsc::channel();
    std::thread::scope(|scope| {
        for _ in 0..parallel.min(plan.len()) {
            let outcomes = outcomes.clone();
            let next = &next;
            scope.spawn(move || {
                while stop_signal.received().is_none() {
                    let Some(entry) = plan.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    let start = Instant::now();
                    let outcome = run_entry(entry, parallel, stop_signal);
                    if outcomes.send((entry, outcome, start.elapsed())).is_err() {
                        break;
                    }
                }
            });
        }
        drop(outcomes);
        for (done, (entry, outcome, took)) in ended.iter().enumerate() {
            let status = match outcome {
                Ok(Ended::Finished) => format!("done in {:.1} s", took.as_secs_f64()),
                Ok(Ended::Stopped(stop)) => format!(
                    "stopped by {} after {:.1} s, at its checkpoint",
                    stop.name,
                    took.as_secs_f64()
                ),
                Err(why) => format!("FAILED: {why:#}"),
            };
            let (point, seed) = (&entry.point, entry.seed);
            eprintln!(
                "[{}/{}] {point} seed {seed}: {status}",
                done + 1,
                plan.len()
            );
        }
    });
    match stop_signal.received() {
        None => Ok(()),
        Some(stop) => {
            let started = next.load(Ordering::Relaxed).min(plan.len());
            eprintln!(
                "sweep stopped by {}: {} of {} runs not started; the same command continues every run",
                stop.name,
                plan.len() - started,
                plan.len()
            );
            Err(Stopped(stop))
        }
    }
}

/// Runs one entry's next command (fresh or resumed), with one learner thread when runs go side
/// by side (`parallel` > 1) and its plan leaves the count to `auto`; its output appended to
/// `fit.log` and its exit status written to `fit.exit`.
fn run_entry(
    entry: &PlanEntry,
    parallel: usize,
    stop_signal: &StopSignal,
) -> anyhow::Result<Ended> {
    let dir = entry.dir();
    std::fs::create_dir_all(dir.path())
        .with_context(|| format!("create {}", dir.path().display()))?;
    set_aside_aborted_logs(&dir).with_context(|| dir.path().display().to_string())?;
    let mut command = entry.next_command().to_vec();
    let threads = entry.config.as_ref().and_then(|c| c.get("threads"));
    if threads.and_then(|t| t.as_str()) == Some(&Threads::AUTO.to_string()[..]) {
        let session = if parallel > 1 { "1" } else { "auto" };
        command.extend(["--set".to_string(), format!("threads={session}")]);
    }
    let log_path = dir.fit_log();
    let open_log = || {
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .with_context(|| format!("open {}", log_path.display()))
    };
    let mut log = open_log()?;
    writeln!(log, "# trainer sweep (local): {}", command.join(" "))
        .with_context(|| log_path.display().to_string())?;
    let exit_path = dir.fit_exit();
    let _ = std::fs::remove_file(&exit_path);
    let child = Command::new(&command[0])
        .args(&command[1..])
        .stdin(Stdio::null())
        .stdout(open_log()?)
        .stderr(log)
        .process_group(0)
        .spawn()
        .with_context(|| format!("start {}", command[0]))?;
    let (status, passed_on) =
        wait_passing_on(child, stop_signal).with_context(|| format!("wait for {}", command[0]))?;
    let code = status
        .code()
        .or_else(|| status.signal().map(|s| 128 + s))
        .unwrap_or(-1);
    std::fs::write(&exit_path, format!("{code}\n"))
        .with_context(|| format!("write {}", exit_path.display()))?;
    match passed_on {
        Some(stop) if code == i32::from(stop.exit_code()) => Ok(Ended::Stopped(stop)),
        _ if status.success() => Ok(Ended::Finished),
        _ => bail!(
            "trainer fit exited with {status}; see {}",
            log_path.display()
        ),
    }
}

/// Waits for `child`, passing on to it once the first stop signal the sweep receives; its exit
/// status and the signal passed on, if any.
fn wait_passing_on(
    mut child: Child,
    stop_signal: &StopSignal,
) -> std::io::Result<(ExitStatus, Option<Stop>)> {
    let mut passed_on = None;
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok((status, passed_on));
        }
        if let (None, Some(stop)) = (passed_on, stop_signal.received()) {
            let pid = libc::pid_t::try_from(child.id()).map_err(std::io::Error::other)?;
            // SAFETY: kill(2) only sends a signal; `pid` is our child's, not yet reaped (so
            // never another process's).
            if unsafe { libc::kill(pid, stop.number) } != 0 {
                return Err(std::io::Error::last_os_error());
            }
            passed_on = Some(stop);
        }
        std::thread::sleep(POLL);
    }
}

/// Before a fresh start: logs of an attempt that was killed before its first checkpoint would be
/// appended to, so they move into `aborted/<n>/` (kept, not deleted).
fn set_aside_aborted_logs(dir: &RunDir) -> std::io::Result<()> {
    if dir.checkpoint().exists() {
        return Ok(());
    }
    let stale: Vec<&str> = LOGS
        .into_iter()
        .filter(|name| dir.path().join(name).exists())
        .collect();
    if stale.is_empty() {
        return Ok(());
    }
    let aborted = dir.free_aborted();
    std::fs::create_dir_all(&aborted)?;
    for name in stale {
        std::fs::rename(dir.path().join(name), aborted.join(name))?;
    }
    Ok(())
}
