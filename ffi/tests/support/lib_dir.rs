//! Where cargo put `libpolicy_ffi.{a,so}` for the test or bench that includes this file.

use std::path::PathBuf;

/// Beside the running test or bench in `target/release/deps/` (`cargo test` and `cargo bench`
/// leave them there), or in `target/release/` after a `cargo build`.
pub fn cargo_lib_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let found = [deps, deps.parent().unwrap()]
        .into_iter()
        .find(|dir| dir.join("libpolicy_ffi.a").exists());
    found
        .unwrap_or_else(|| panic!("libpolicy_ffi.a not found next to {}", exe.display()))
        .to_path_buf()
}
