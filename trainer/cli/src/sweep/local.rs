//! The local engine: runs a plan's entries as child processes on this machine, at most
//! `parallel` at a time, each continuing from its checkpoint when its run folder holds one.

use super::plan::{PlanEntry, ABORTED_DIR, EXIT_FILE, LOG_FILE, RUN_LOGS};
use std::io::Write;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Runs every entry of `plan`, `parallel` at a time, printing one line per finished run.
pub fn run(plan: &[PlanEntry], parallel: usize) {
    let (next, done) = (AtomicUsize::new(0), AtomicUsize::new(0));
    std::thread::scope(|scope| {
        for _ in 0..parallel.min(plan.len()) {
            scope.spawn(|| {
                while let Some(entry) = plan.get(next.fetch_add(1, Ordering::SeqCst)) {
                    let start = Instant::now();
                    let status = match run_entry(entry) {
                        Ok(()) => format!("done in {:.1} s", start.elapsed().as_secs_f64()),
                        Err(why) => format!("FAILED: {why}"),
                    };
                    let finished = done.fetch_add(1, Ordering::SeqCst) + 1;
                    eprintln!(
                        "[{finished}/{}] {} seed {}: {status}",
                        plan.len(),
                        entry.point,
                        entry.seed
                    );
                }
            });
        }
    });
}

/// Runs one entry's next command (fresh or resumed), its output appended to `fit.log` and its
/// exit status written to `fit.exit`; the reason if it failed.
fn run_entry(entry: &PlanEntry) -> Result<(), String> {
    let dir = &entry.run_dir;
    std::fs::create_dir_all(dir).map_err(|e| format!("create {}: {e}", dir.display()))?;
    set_aside_aborted_logs(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let command = entry.next_command();
    let log_path = dir.join(LOG_FILE);
    let open_log = || {
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .map_err(|e| format!("open {}: {e}", log_path.display()))
    };
    let mut log = open_log()?;
    writeln!(log, "# trainer sweep (local): {}", command.join(" "))
        .map_err(|e| format!("{}: {e}", log_path.display()))?;
    let exit_path = dir.join(EXIT_FILE);
    let _ = std::fs::remove_file(&exit_path);
    let status = Command::new(&command[0])
        .args(&command[1..])
        .stdin(Stdio::null())
        .stdout(open_log()?)
        .stderr(log)
        .status()
        .map_err(|e| format!("start {}: {e}", command[0]))?;
    let code = status
        .code()
        .or_else(|| status.signal().map(|s| 128 + s))
        .unwrap_or(-1);
    std::fs::write(&exit_path, format!("{code}\n"))
        .map_err(|e| format!("write {}: {e}", exit_path.display()))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "trainer fit exited with {status}; see {}",
            log_path.display()
        ))
    }
}

/// Before a fresh start: logs of an attempt that was killed before its first checkpoint would be
/// appended to, so they move into `aborted/<n>/` (kept, not deleted).
fn set_aside_aborted_logs(dir: &Path) -> std::io::Result<()> {
    if crate::fit::checkpoint_path(dir).exists() {
        return Ok(());
    }
    let stale: Vec<&str> = RUN_LOGS
        .into_iter()
        .filter(|name| dir.join(name).exists())
        .collect();
    if stale.is_empty() {
        return Ok(());
    }
    let aborted = (1..)
        .map(|n| dir.join(ABORTED_DIR).join(n.to_string()))
        .find(|d| !d.exists())
        .expect("a free number");
    std::fs::create_dir_all(&aborted)?;
    for name in stale {
        std::fs::rename(dir.join(name), aborted.join(name))?;
    }
    Ok(())
}
