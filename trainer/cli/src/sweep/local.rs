//! The local engine: runs a plan's entries as child processes on this machine, at most
//! `parallel` at a time, each continuing from its checkpoint when its run folder holds one.
//!
//! The pool: `parallel` scoped worker threads take the next entry from one shared index (in plan
//! order; no lock is held while a run goes on) and send its outcome over a channel; this thread
//! prints one line per finished run. Runs side by side learn on one thread each: a run whose
//! plan leaves `threads = "auto"` gets `--set threads=1` (the last setting wins) when more than
//! one run goes at a time, since its measurement would see the others, and `--set threads=auto`
//! otherwise, so a run resumed alone measures again (the count never changes the bits).

use super::plan::PlanEntry;
use crate::run_dir::{RunDir, LOGS};
use anyhow::{bail, Context};
use sac::Threads;
use std::io::Write;
use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

/// Runs every entry of `plan`, `parallel` at a time, printing one line per finished run.
pub fn run(plan: &[PlanEntry], parallel: usize) {
    let next = AtomicUsize::new(0);
    let (outcomes, finished) = mpsc::channel();
    std::thread::scope(|scope| {
        for _ in 0..parallel.min(plan.len()) {
            let outcomes = outcomes.clone();
            let next = &next;
            scope.spawn(move || {
                while let Some(entry) = plan.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let start = Instant::now();
                    let outcome = run_entry(entry, parallel).map(|()| start.elapsed());
                    if outcomes.send((entry, outcome)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(outcomes);
        for (done, (entry, outcome)) in finished.iter().enumerate() {
            let status = match outcome {
                Ok(took) => format!("done in {:.1} s", took.as_secs_f64()),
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
}

/// Runs one entry's next command (fresh or resumed), with one learner thread when runs go side
/// by side (`parallel` > 1) and its plan leaves the count to `auto`; its output appended to
/// `fit.log` and its exit status written to `fit.exit`.
fn run_entry(entry: &PlanEntry, parallel: usize) -> anyhow::Result<()> {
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
    let status = Command::new(&command[0])
        .args(&command[1..])
        .stdin(Stdio::null())
        .stdout(open_log()?)
        .stderr(log)
        .status()
        .with_context(|| format!("start {}", command[0]))?;
    let code = status
        .code()
        .or_else(|| status.signal().map(|s| 128 + s))
        .unwrap_or(-1);
    std::fs::write(&exit_path, format!("{code}\n"))
        .with_context(|| format!("write {}", exit_path.display()))?;
    if !status.success() {
        bail!(
            "trainer fit exited with {status}; see {}",
            log_path.display()
        );
    }
    Ok(())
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
