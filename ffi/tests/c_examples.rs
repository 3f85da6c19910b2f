//! The C and C++ examples and the C misuse checks, compiled by gcc/g++ against the libraries
//! this `cargo test` built (installed with the pkg-config file into a scratch prefix), run under
//! valgrind memcheck: the golden action bits, zero memcheck errors, zero leaks.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn golden(name: &str) -> PathBuf {
    manifest_dir().join("../runtime/tests/data").join(name)
}

/// Where cargo put `libpolicy_ffi.{a,so}`: beside this test in `target/release/deps/` (`cargo
/// test` leaves them there), or in `target/release/` after a `cargo build`.
fn cargo_lib_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let found = [deps, deps.parent().unwrap()]
        .into_iter()
        .find(|dir| dir.join("libpolicy_ffi.a").exists());
    found
        .unwrap_or_else(|| panic!("libpolicy_ffi.a not found next to {}", exe.display()))
        .to_path_buf()
}

/// Installs the libraries, the header and `policy-ffi.pc` as a user would, into a scratch prefix.
fn install(prefix: &Path) {
    let lib = prefix.join("lib");
    std::fs::create_dir_all(lib.join("pkgconfig")).unwrap();
    std::fs::create_dir_all(prefix.join("include")).unwrap();
    for file in ["libpolicy_ffi.a", "libpolicy_ffi.so"] {
        let built = cargo_lib_dir().join(file);
        std::fs::copy(&built, lib.join(file))
            .unwrap_or_else(|e| panic!("{}: {e}", built.display()));
    }
    std::fs::copy(
        manifest_dir().join("include/policy_ffi.h"),
        prefix.join("include/policy_ffi.h"),
    )
    .unwrap();
    let template = std::fs::read_to_string(manifest_dir().join("policy-ffi.pc.in")).unwrap();
    let pc = template
        .replace("@PREFIX@", prefix.to_str().unwrap())
        .replace("@VERSION@", env!("CARGO_PKG_VERSION"));
    std::fs::write(lib.join("pkgconfig/policy-ffi.pc"), pc).unwrap();
}

fn pkg_config(prefix: &Path, args: &[&str]) -> Vec<String> {
    let output = Command::new("pkg-config")
        .args(args)
        .arg("policy-ffi")
        .env("PKG_CONFIG_PATH", prefix.join("lib/pkgconfig"))
        .output()
        .expect("pkg-config is installed");
    assert!(
        output.status.success(),
        "pkg-config: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout)
        .unwrap()
        .split_whitespace()
        .map(str::to_string)
        .collect()
}

fn compile(compiler: &str, args: &[String]) {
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

/// Runs `binary` under memcheck; fails on any error, on any leak, and on any block still in use
/// at exit.
fn memcheck(binary: &Path, args: &[&Path], stdin: Option<&Path>) -> String {
    let log = binary.with_extension("valgrind.log");
    let output = Command::new("valgrind")
        .args([
            "--error-exitcode=99",
            "--leak-check=full",
            "--show-leak-kinds=all",
        ])
        .args([
            "--errors-for-leak-kinds=definite,indirect,possible",
            "--track-origins=yes",
        ])
        .arg(format!("--log-file={}", log.display()))
        .arg(binary)
        .args(args)
        .stdin(stdin.map_or(Stdio::null(), |path| {
            std::fs::File::open(path).unwrap().into()
        }))
        .output()
        .expect("valgrind is installed");
    let report = std::fs::read_to_string(&log).unwrap();
    assert!(
        output.status.success(),
        "{} failed under valgrind ({}):\n{}\n{report}",
        binary.display(),
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        report.contains("ERROR SUMMARY: 0 errors from 0 contexts"),
        "{report}"
    );
    assert!(
        report.contains("All heap blocks were freed -- no leaks are possible"),
        "{report}"
    );
    String::from_utf8(output.stdout).unwrap()
}

fn scratch(name: &str) -> (PathBuf, PathBuf) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let prefix = dir.join("prefix");
    install(&prefix);
    (dir, prefix)
}

#[test]
fn c_example_linked_through_pkg_config_gives_the_golden_bits_under_valgrind() {
    let (dir, prefix) = scratch("c-example");
    let binary = dir.join("policy_demo");
    let mut args: Vec<String> = [
        "-std=c11",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
        "-O2",
    ]
    .map(String::from)
    .into();
    args.push(
        manifest_dir()
            .join("examples/c/policy_demo.c")
            .display()
            .to_string(),
    );
    args.extend(["-o".to_string(), binary.display().to_string()]);
    args.extend(pkg_config(&prefix, &["--cflags", "--libs"]));
    args.push(format!("-Wl,-rpath,{}", prefix.join("lib").display()));
    compile("gcc", &args);
    assert_golden_actions_under_valgrind(&binary);
}

/// Runs a demo binary on the golden policy and observations under memcheck; it must print the golden actions.
fn assert_golden_actions_under_valgrind(binary: &Path) {
    let actions = memcheck(
        binary,
        &[&golden("golden.fpol")],
        Some(&golden("golden_observations.txt")),
    );
    assert_eq!(
        actions,
        std::fs::read_to_string(golden("golden_actions.txt")).unwrap()
    );
}

#[test]
fn cpp_example_linked_statically_gives_the_golden_bits_under_valgrind() {
    let (dir, prefix) = scratch("cpp-example");
    let binary = dir.join("policy_demo_cpp");
    let mut args: Vec<String> = ["-std=c++17", "-Wall", "-Wextra", "-Werror", "-O2"]
        .map(String::from)
        .into();
    args.extend(pkg_config(&prefix, &["--cflags"]));
    args.push(format!(
        "-I{}",
        manifest_dir().join("examples/cpp").display()
    ));
    args.push(
        manifest_dir()
            .join("examples/cpp/policy_demo.cpp")
            .display()
            .to_string(),
    );
    args.extend(["-o".to_string(), binary.display().to_string()]);
    args.push(prefix.join("lib/libpolicy_ffi.a").display().to_string());
    args.extend(
        pkg_config(&prefix, &["--static", "--libs-only-l"])
            .into_iter()
            .filter(|l| l != "-lpolicy_ffi"),
    );
    compile("g++", &args);
    assert_golden_actions_under_valgrind(&binary);
}

#[test]
fn c_misuse_checks_pass_under_valgrind() {
    let (dir, prefix) = scratch("c-misuse");
    let binary = dir.join("misuse");
    let mut args: Vec<String> = ["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1"]
        .map(String::from)
        .into();
    args.extend(pkg_config(&prefix, &["--cflags"]));
    args.push(
        manifest_dir()
            .join("tests/c/misuse.c")
            .display()
            .to_string(),
    );
    args.extend(["-o".to_string(), binary.display().to_string()]);
    args.push(prefix.join("lib/libpolicy_ffi.a").display().to_string());
    args.extend(
        pkg_config(&prefix, &["--static", "--libs-only-l"])
            .into_iter()
            .filter(|l| l != "-lpolicy_ffi"),
    );
    compile("gcc", &args);
    let stdout = memcheck(&binary, &[&golden("golden.fpol")], None);
    assert_eq!(stdout, "all misuse checks passed\n");
}
