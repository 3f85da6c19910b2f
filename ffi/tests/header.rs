//! The committed header is what cbindgen generates from the source now, plus the status
//! constants written from `policy_ffi::STATUSES` (macro-generated, so cbindgen does not see
//! them); CI fails on drift. `POLICY_BLESS=1 cargo test --release -p policy-ffi --test header`
//! rewrites it.

use std::fmt::Write as _;
use std::path::Path;

use policy_ffi::STATUSES;

#[path = "support/compile.rs"]
mod compile;
use compile::compile;

/// The line after which the status constants go: cbindgen's declaration of their type.
const STATUS_TYPEDEF: &str = "typedef uint32_t policy_status;\n";

/// cbindgen's header with the status constants, in order of value, after `STATUS_TYPEDEF`, each as
/// cbindgen writes a constant (its doc as a `/** */` block, `#define NAME value`, a blank line).
fn generated_header() -> String {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).unwrap();
    let bindings = cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .unwrap();
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let mut statuses = STATUSES.to_vec();
    statuses.sort_by_key(|status| status.code);
    let mut constants = String::from("\n");
    for status in statuses {
        constants.push_str("/**\n");
        for line in status.doc {
            let line = line.strip_prefix(' ').unwrap_or(line);
            let gap = if line.is_empty() { "" } else { " " };
            writeln!(constants, " *{gap}{line}").unwrap();
        }
        writeln!(constants, " */\n#define {} {}\n", status.name, status.code).unwrap();
    }
    assert!(
        generated.contains(STATUS_TYPEDEF),
        "cbindgen wrote no {STATUS_TYPEDEF}"
    );
    generated.replacen(STATUS_TYPEDEF, &format!("{STATUS_TYPEDEF}{constants}"), 1)
}

#[test]
fn committed_header_matches_generated_header() {
    let generated = generated_header();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("include/policy_ffi.h");
    if std::env::var_os("POLICY_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "{} is stale: regenerate it with POLICY_BLESS=1 cargo test --release -p policy-ffi --test header",
        path.display()
    );
}

/// A translation unit that includes the header and calls through every declaration; the status
/// constants are checked by `status_constants_check`.
const USES_EVERY_DECLARATION: &str = r#"#include "policy_ffi.h"
int policy_header_check(const char *path);
int policy_header_check(const char *path) {
    PolicyHandle *handle = NULL;
    struct PolicyHandle *same = NULL;
    size_t observations = 0, actions = 0, len = 0;
    float observation[1], action[1];
    char name[8];
    policy_status status = policy_load_file(path, &handle);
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

/// C90 compile-time checks that the header defines every status of `STATUSES` with its value
/// (a missing constant or another value is a compile error: an array of size -1).
fn status_constants_check() -> String {
    STATUSES
        .iter()
        .map(|s| {
            format!(
                "typedef char {0}_is_{1}[{0} == {1} ? 1 : -1];\n",
                s.name, s.code
            )
        })
        .collect()
}

#[test]
fn header_compiles_as_c90_c99_c11_and_cpp11_with_pedantic_errors() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("header-standards");
    std::fs::create_dir_all(&dir).unwrap();
    let source = dir.join("uses_header.c");
    std::fs::write(
        &source,
        format!("{USES_EVERY_DECLARATION}{}", status_constants_check()),
    )
    .unwrap();
    let include = format!("-I{}", crate_dir.join("include").display());
    for (compiler, standard, language) in [
        ("gcc", "-std=c90", "c"),
        ("gcc", "-std=c99", "c"),
        ("gcc", "-std=c11", "c"),
        ("g++", "-std=c++11", "c++"),
    ] {
        let flags = [
            standard,
            "-pedantic",
            "-Werror",
            "-Wall",
            "-Wextra",
            "-x",
            language,
            "-c",
        ];
        let mut args: Vec<String> = flags.map(String::from).into();
        let object = dir.join(format!("uses_header{standard}.o"));
        args.extend(["-o".into(), object.display().to_string(), include.clone()]);
        args.push(source.display().to_string());
        compile(compiler, &args);
    }
}
