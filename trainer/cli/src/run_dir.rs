//! The run folder of `trainer fit`, the one place that knows its layout:
//!
//! ```text
//! command.txt         the command line of every session of the run (a resume appends one)
//! config.toml         the effective configuration
//! binding.toml        a copy of the --binding file the run was started with (if any)
//! environment.toml    the FMU and its observation and action variables, for export
//! checkpoint.bin      the whole training state (written atomically)
//! best.bin            the actor of the best validation (see `best`)
//! actors/STEP.bin     the actor of every evaluation, in best.bin's format (for the levers of `export`)
//! episodes.csv, losses.csv, evals.csv    the logs, appended to
//! learning_curve.png  training and evaluation returns over steps
//! policy.bin          what `trainer export` writes unless told otherwise
//! fit.log, fit.exit, aborted/            a sweep engine's log, exit status and set-aside logs
//! ```

use anyhow::{bail, Context};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The checkpoint's file name.
pub const CHECKPOINT: &str = "checkpoint.bin";
/// The logs `trainer fit` appends to (a sweep engine moves them aside before a fresh start over
/// an attempt killed before its first checkpoint).
pub const LOGS: [&str; 3] = [EPISODES, LOSSES, EVALS];
/// The sweep engine's log of every `trainer fit` it started in the folder (appended to).
pub const FIT_LOG: &str = "fit.log";
/// The exit status of the last `trainer fit` a sweep engine ran in the folder.
pub const FIT_EXIT: &str = "fit.exit";
/// Where a sweep engine moves the logs of an attempt killed before its first checkpoint.
pub const ABORTED: &str = "aborted";

const EPISODES: &str = "episodes.csv";
const LOSSES: &str = "losses.csv";
const EVALS: &str = "evals.csv";

/// A run folder (which need not exist yet).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunDir {
    path: PathBuf,
}

impl RunDir {
    /// The run folder at `path`.
    pub fn new(path: impl Into<PathBuf>) -> RunDir {
        RunDir { path: path.into() }
    }

    /// The folder itself.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// checkpoint.bin: the whole training state.
    pub fn checkpoint(&self) -> PathBuf {
        self.path.join(CHECKPOINT)
    }

    /// best.bin: the actor of the best validation.
    pub fn best(&self) -> PathBuf {
        self.path.join("best.bin")
    }

    /// actors/: one file per evaluation, the actor evaluated at that step.
    pub fn actors(&self) -> PathBuf {
        self.path.join("actors")
    }

    /// actors/STEP.bin: the actor evaluated at `step` (zero-padded, so names sort by step).
    pub fn evaluated_actor(&self, step: u64) -> PathBuf {
        self.actors().join(format!("{step:010}.bin"))
    }

    /// config.toml: the effective configuration.
    pub fn config(&self) -> PathBuf {
        self.path.join("config.toml")
    }

    /// binding.toml: the copy of the binding file the run was started with.
    pub fn binding(&self) -> PathBuf {
        self.path.join("binding.toml")
    }

    /// environment.toml: the FMU and its variables.
    pub fn environment(&self) -> PathBuf {
        self.path.join("environment.toml")
    }

    /// command.txt: one command line per session.
    pub fn command(&self) -> PathBuf {
        self.path.join("command.txt")
    }

    /// episodes.csv: one row per training episode.
    pub fn episodes(&self) -> PathBuf {
        self.path.join(EPISODES)
    }

    /// losses.csv: one row per --log-interval updates.
    pub fn losses(&self) -> PathBuf {
        self.path.join(LOSSES)
    }

    /// evals.csv: one row per deterministic evaluation.
    pub fn evals(&self) -> PathBuf {
        self.path.join(EVALS)
    }

    /// learning_curve.png.
    pub fn learning_curve(&self) -> PathBuf {
        self.path.join("learning_curve.png")
    }

    /// policy.bin: `trainer export`'s default output.
    pub fn policy(&self) -> PathBuf {
        self.path.join("policy.bin")
    }

    /// fit.log: a sweep engine's log of the folder's `trainer fit` sessions.
    pub fn fit_log(&self) -> PathBuf {
        self.path.join(FIT_LOG)
    }

    /// fit.exit: the exit status of the last `trainer fit` a sweep engine ran here.
    pub fn fit_exit(&self) -> PathBuf {
        self.path.join(FIT_EXIT)
    }

    /// aborted/<n>: the first free folder for the logs of an aborted attempt.
    pub fn free_aborted(&self) -> PathBuf {
        (1..)
            .map(|n| self.path.join(ABORTED).join(n.to_string()))
            .find(|d| !d.exists())
            .expect("a free number")
    }

    /// The copy of the binding file the run was started with, if it was started with one.
    pub fn recorded_binding(&self) -> Option<PathBuf> {
        Some(self.binding()).filter(|path| path.is_file())
    }

    /// Keeps a copy of a new run's binding file, refusing a copy that is there already without a
    /// run (it would be taken for this run's on --resume) unless it is the same file.
    pub fn record_binding(&self, binding: Option<&Path>) -> anyhow::Result<()> {
        let copy = self.binding();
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

    /// Writes command.txt with `command` as its only line (`Session::Fresh`) or appends it
    /// (`Session::Resumed`).
    pub fn record_command(&self, command: &str, session: Session) -> anyhow::Result<()> {
        let path = self.command();
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(session == Session::Resumed)
            .truncate(session == Session::Fresh)
            .open(&path)
            .with_context(|| format!("open {}", path.display()))?;
        writeln!(file, "{command}").with_context(|| format!("write {}", path.display()))
    }
}

/// Whether a `trainer fit` starts a run or continues it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Session {
    /// A new run.
    Fresh,
    /// `--resume`: continues from the checkpoint.
    Resumed,
}

/// Whether two binding files hold the same bytes.
pub fn same_contents(a: &Path, b: &Path) -> anyhow::Result<bool> {
    let read =
        |path: &Path| std::fs::read(path).with_context(|| format!("binding {}", path.display()));
    Ok(read(a)? == read(b)?)
}

/// A run folder in a new temporary folder (removed with the guard), for unit tests.
#[cfg(test)]
pub fn scratch() -> (tempfile::TempDir, RunDir) {
    let guard = tempfile::tempdir().expect("temporary folder");
    let run = RunDir::new(guard.path());
    (guard, run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resume_appends_its_command_and_a_fresh_start_replaces_them() {
        let (_guard, run) = scratch();
        let lines = || std::fs::read_to_string(run.command()).unwrap();
        run.record_command("trainer fit a", Session::Fresh).unwrap();
        run.record_command("trainer fit a --resume", Session::Resumed)
            .unwrap();
        assert_eq!(lines(), "trainer fit a\ntrainer fit a --resume\n");
        run.record_command("trainer fit b", Session::Fresh).unwrap();
        assert_eq!(lines(), "trainer fit b\n");
    }
}
