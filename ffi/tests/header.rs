//! The committed header is what cbindgen generates from the source now (CI fails on drift).
//! `POLICY_BLESS=1 cargo test --release -p policy-ffi --test header` rewrites it.

use std::path::Path;

#[test]
fn committed_header_matches_cbindgen_output() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).unwrap();
    let bindings = cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .unwrap();
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let path = crate_dir.join("include/policy_ffi.h");
    if std::env::var_os("POLICY_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "{} is stale: regenerate it with POLICY_BLESS=1 cargo test --release -p policy-ffi --test header",
        path.display()
    );
}

/// A translation unit that includes the header and calls through every declaration.
const USES_EVERY_DECLARATION: &str = r#"#include "policy_ffi.h"
int policy_header_check(const char *path);
int policy_header_check(const char *path) {
    PolicyHandle *handle = NULL;
    struct PolicyHandle *same = NULL;
    size_t observations = 0, actions = 0, len = 0;
    float observation[1], action[1];
    char name[8];
    uint32_t status = policy_load_file(path, &handle);
    status |= policy_load_bytes((const uint8_t *)path, 0, &same);
    status |= policy_observation_size(handle, &observations);
    status |= policy_action_size(handle, &actions);
    status |= policy_act(handle, observation, 1, action, 1);
    status |= policy_observation_name(handle, 0, name, sizeof name, &len);
    status |= policy_action_name(handle, 0, name, sizeof name, &len);
    status |= policy_free(handle);
    return (int)(status + policy_abi_version() + POLICY_ABI_VERSION + POLICY_ERR_OVERFLOW)
        + (policy_version()[0] == policy_status_message(POLICY_OK)[0]);
}
"#;

#[test]
fn header_compiles_as_c90_c99_c11_and_cpp11_with_pedantic_errors() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("header-standards");
    std::fs::create_dir_all(&dir).unwrap();
    let source = dir.join("uses_header.c");
    std::fs::write(&source, USES_EVERY_DECLARATION).unwrap();
    let include = format!("-I{}", crate_dir.join("include").display());
    for (compiler, standard, language) in [
        ("gcc", "-std=c90", "c"),
        ("gcc", "-std=c99", "c"),
        ("gcc", "-std=c11", "c"),
        ("g++", "-std=c++11", "c++"),
    ] {
        let output = std::process::Command::new(compiler)
            .args([
                standard,
                "-pedantic",
                "-Werror",
                "-Wall",
                "-Wextra",
                "-x",
                language,
            ])
            .args(["-c", "-o"])
            .arg(dir.join(format!("uses_header{standard}.o")))
            .arg(&include)
            .arg(&source)
            .output()
            .unwrap_or_else(|e| panic!("{compiler}: {e}"));
        assert!(
            output.status.success(),
            "policy_ffi.h does not compile with {compiler} {standard} -pedantic -Werror:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
}
