//! The edge between C and Rust: every call runs under the default floating-point environment
//! (`fpenv`) and inside `catch_unwind`, and a panic there prints nothing. The panic hook
//! installed on the first call stays silent while the panicking thread is inside the boundary
//! and hands every other panic (a Rust host's own) to the hook it replaced.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe, PanicHookInfo};
use std::sync::OnceLock;

use crate::fpenv;
use crate::status::{policy_status, POLICY_ERR_PANIC};

/// A panic hook, as `std::panic::take_hook` returns it.
type Hook = Box<dyn Fn(&PanicHookInfo<'_>) + Sync + Send + 'static>;

thread_local! {
    /// Whether this thread is inside a call of the C ABI.
    static INSIDE: Cell<bool> = const { Cell::new(false) };
}

/// The hook that was installed before ours (std's default one, unless the host set its own).
static PREVIOUS_HOOK: OnceLock<Hook> = OnceLock::new();

/// Runs `f`, turning a panic into `POLICY_ERR_PANIC`.
pub fn guarded(f: impl FnOnce() -> policy_status) -> policy_status {
    catch(f).unwrap_or(POLICY_ERR_PANIC)
}

/// Runs `f` under the default floating-point environment; `None` if it panicked (silently).
pub fn catch<T>(f: impl FnOnce() -> T) -> Option<T> {
    let outer = INSIDE.replace(true);
    let result = catch_unwind(AssertUnwindSafe(|| {
        install_silent_hook();
        fpenv::with_default_environment(f)
    }));
    INSIDE.set(outer);
    result.ok()
}

/// Replaces the panic hook, once per process (the hook captures nothing, so this allocates
/// nothing unless the replaced hook was the host's own).
fn install_silent_hook() {
    if std::thread::panicking() {
        return; // std refuses to change hooks while this thread unwinds
    }
    PREVIOUS_HOOK.get_or_init(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(|info| {
            if !INSIDE.with(Cell::get) {
                if let Some(previous) = PREVIOUS_HOOK.get() {
                    previous(info);
                }
            }
        }));
        previous
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAME: &str =
        "boundary::tests::a_panic_inside_the_boundary_is_silent_and_one_outside_is_not";

    /// Run twice: the child (`POLICY_PANIC_CHILD` set) panics inside and outside the boundary
    /// with output capture off; the parent checks what reached the child's stderr.
    #[test]
    fn a_panic_inside_the_boundary_is_silent_and_one_outside_is_not() {
        if std::env::var_os("POLICY_PANIC_CHILD").is_some() {
            assert_eq!(guarded(|| panic!("inside the boundary")), POLICY_ERR_PANIC);
            assert!(std::panic::catch_unwind(|| panic!("outside the boundary")).is_err());
            return;
        }
        let output = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", NAME, "--nocapture", "--test-threads=1"])
            .env("POLICY_PANIC_CHILD", "1")
            .env("RUST_BACKTRACE", "1")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "{stderr}");
        assert!(!stderr.contains("inside the boundary"), "{stderr}");
        assert!(stderr.contains("outside the boundary"), "{stderr}");
    }
}
