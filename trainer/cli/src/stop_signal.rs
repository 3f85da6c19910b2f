//! The signals that stop `trainer fit` with a checkpoint: SIGINT (Ctrl-C), SIGTERM (`kill`,
//! `timeout`, systemd, Docker, Slurm at the time limit) and SIGHUP (a closed terminal), unless
//! SIGHUP was ignored when the process started (`nohup`), which it then stays. The first one asks
//! the run to stop after the current step; a second one ends the process at once.

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use signal_hook::flag;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// Each stop signal with its name.
const STOP_SIGNALS: [(i32, &str); 3] =
    [(SIGINT, "SIGINT"), (SIGTERM, "SIGTERM"), (SIGHUP, "SIGHUP")];

/// A received stop signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stop {
    /// Its name, e.g. "SIGTERM".
    pub name: &'static str,
    /// Its number.
    pub number: i32,
}

/// The error `trainer fit` returns after a stop signal, once the checkpoint is written and the
/// message printed: `main` turns it into the exit status, printing nothing more.
#[derive(Debug, thiserror::Error)]
#[error("stopped by {}", .0.name)]
pub struct Stopped(pub Stop);

impl Stop {
    /// The exit status of a run stopped by this signal: 128 + its number (the shell's convention
    /// for "ended by a signal": 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP).
    pub fn exit_code(&self) -> u8 {
        (128 + self.number) as u8
    }
}

/// Watches for the stop signals from [`StopSignal::install`] on.
pub struct StopSignal {
    stopping: Arc<AtomicBool>,
    received: Arc<AtomicUsize>,
}

impl StopSignal {
    /// Replaces the default action of the stop signals (ending the process) by a flag; a second
    /// signal while the flag is set ends the process with 128 + its number.
    pub fn install() -> std::io::Result<StopSignal> {
        let stopping = Arc::new(AtomicBool::new(false));
        let received = Arc::new(AtomicUsize::new(0));
        for (signal, _) in STOP_SIGNALS {
            if signal == SIGHUP && ignored(SIGHUP)? {
                continue;
            }
            // In this order: the shutdown checks the flag before the first signal sets it.
            flag::register_conditional_shutdown(signal, 128 + signal, stopping.clone())?;
            flag::register_usize(signal, received.clone(), signal as usize)?;
            flag::register(signal, stopping.clone())?;
        }
        Ok(StopSignal { stopping, received })
    }

    /// The stop signal received so far, if any.
    pub fn received(&self) -> Option<Stop> {
        if !self.stopping.load(Ordering::SeqCst) {
            return None;
        }
        let number = self.received.load(Ordering::SeqCst) as i32;
        STOP_SIGNALS
            .iter()
            .find(|(signal, _)| *signal == number)
            .map(|&(number, name)| Stop { name, number })
    }
}

/// Whether the disposition of `signal` is to ignore it (as `nohup` leaves SIGHUP).
fn ignored(signal: i32) -> std::io::Result<bool> {
    // SAFETY: `sigaction` is a plain C struct, for which all zeroes is a valid value.
    let mut current: libc::sigaction = unsafe { std::mem::zeroed() };
    // SAFETY: with a null new action, sigaction(2) only writes the current one into `current`.
    if unsafe { libc::sigaction(signal, std::ptr::null(), &mut current) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(current.sa_sigaction == libc::SIG_IGN)
}
