//! Runs a C or C++ compiler for the test or bench that includes this file.

use std::process::Command;

/// Runs `compiler` with `args`; fails with its stderr if it does not succeed.
pub fn compile(compiler: &str, args: &[String]) {
    let output = Command::new(compiler)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{compiler}: {e}"));
    assert!(
        output.status.success(),
        "{compiler} {args:?}:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
