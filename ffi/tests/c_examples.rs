//! The C and C++ examples and the C misuse checks, compiled by gcc/g++ against the libraries
//! this `cargo test` built (installed with the pkg-config file into a scratch prefix), run under
//! valgrind memcheck: the golden action bits, zero memcheck errors, zero leaks.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use policy_ffi::POLICY_ABI_VERSION;

#[path = "support/compile.rs"]
mod compile;
#[path = "support/lib_dir.rs"]
mod lib_dir;
use compile::compile;
use lib_dir::cargo_lib_dir;

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn golden(name: &str) -> PathBuf {
    manifest_dir().join("../runtime/tests/data").join(name)
}

/// Installs the libraries, the header and `policy-ffi.pc` as a user would, into a scratch prefix.
fn install(prefix: &Path) {
    let lib = prefix.join("lib");
    std::fs::create_dir_all(lib.join("pkgconfig")).unwrap();
    std::fs::create_dir_all(prefix.join("include")).unwrap();
    // The shared library goes in under its SONAME, with the unversioned name for the linker.
    let soname = format!("libpolicy_ffi.so.{POLICY_ABI_VERSION}");
    for (built, installed) in [
        ("libpolicy_ffi.a", "libpolicy_ffi.a"),
        ("libpolicy_ffi.so", soname.as_str()),
    ] {
        let built = cargo_lib_dir().join(built);
        std::fs::copy(&built, lib.join(installed))
            .unwrap_or_else(|e| panic!("{}: {e}", built.display()));
    }
    let link = lib.join("libpolicy_ffi.so");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&soname, &link).unwrap();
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

/// The installed static library and the system libraries it needs, as link arguments.
fn static_link_args(prefix: &Path) -> Vec<String> {
    let mut args = vec![prefix.join("lib/libpolicy_ffi.a").display().to_string()];
    args.extend(
        pkg_config(prefix, &["--static", "--libs-only-l"])
            .into_iter()
            .filter(|l| l != "-lpolicy_ffi"),
    );
    args
}

/// `flags`, the installed header's cflags, `source` (relative to this crate), `-o binary` and
/// the installed static library with what it links: the arguments of a static build.
fn static_build_args(flags: &[&str], source: &str, prefix: &Path, binary: &Path) -> Vec<String> {
    let mut args: Vec<String> = flags.iter().map(|flag| flag.to_string()).collect();
    args.extend(pkg_config(prefix, &["--cflags"]));
    args.push(manifest_dir().join(source).display().to_string());
    args.extend(["-o".to_string(), binary.display().to_string()]);
    args.extend(static_link_args(prefix));
    args
}

/// Runs `binary` under memcheck; fails on any error, on any leak, and on any block still in use
/// at exit. Returns the program's output.
fn memcheck(binary: &Path, args: &[&Path], stdin: Option<&Path>) -> std::process::Output {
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
        .env("RUST_BACKTRACE", "1")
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
    output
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
    assert_eq!(
        dynamic_entries(&prefix.join("lib/libpolicy_ffi.so"), "SONAME"),
        [format!("libpolicy_ffi.so.{POLICY_ABI_VERSION}")]
    );
    let needed = dynamic_entries(&binary, "NEEDED");
    assert!(
        needed.contains(&format!("libpolicy_ffi.so.{POLICY_ABI_VERSION}")),
        "the demo must depend on the versioned library, not {needed:?}"
    );
    assert_golden_actions_under_valgrind(&binary);
}

/// The `[values]` of an ELF file's dynamic entries of one kind (`readelf -d`).
fn dynamic_entries(elf: &Path, kind: &str) -> Vec<String> {
    let output = Command::new("readelf").arg("-d").arg(elf).output().unwrap();
    assert!(output.status.success(), "readelf -d {}", elf.display());
    String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .filter(|line| line.contains(&format!("({kind})")))
        .filter_map(|line| Some(line.split_once('[')?.1.split_once(']')?.0.to_string()))
        .collect()
}

/// Runs a demo binary on the golden policy and observations under memcheck; it must print the golden actions.
fn assert_golden_actions_under_valgrind(binary: &Path) {
    let output = memcheck(
        binary,
        &[&golden("golden.fpol")],
        Some(&golden("golden_observations.txt")),
    );
    assert_eq!(
        String::from_utf8(output.stdout).unwrap(),
        std::fs::read_to_string(golden("golden_actions.txt")).unwrap()
    );
}

#[test]
fn cpp_example_linked_statically_gives_the_golden_bits_under_valgrind() {
    let (dir, prefix) = scratch("cpp-example");
    let binary = dir.join("policy_demo_cpp");
    let include = format!("-I{}", manifest_dir().join("examples/cpp").display());
    let flags = ["-std=c++17", "-Wall", "-Wextra", "-Werror", "-O2", &include];
    let source = "examples/cpp/policy_demo.cpp";
    compile("g++", &static_build_args(&flags, source, &prefix, &binary));
    assert_golden_actions_under_valgrind(&binary);
}

/// Compiles `tests/c/misuse.c` against the static library with `extra` flags; the library's
/// calls to malloc, calloc, realloc and free go through the program's wrappers, which watch
/// whether freed memory is reused.
fn build_misuse(name: &str, extra: &[&str]) -> PathBuf {
    let (dir, prefix) = scratch(name);
    let binary = dir.join("misuse");
    let flags: Vec<&str> = ["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", "-g"]
        .iter()
        .chain(extra)
        .copied()
        .collect();
    let mut args = static_build_args(&flags, "tests/c/misuse.c", &prefix, &binary);
    args.push("-pthread".to_string());
    args.push("-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free".to_string());
    compile("gcc", &args);
    binary
}

/// The misuse program's stdout, after checking it passed and printed nothing on stderr (a panic
/// message or backtrace from the library would land there: `RUST_BACKTRACE` is set).
fn misuse_stdout(output: std::process::Output, how: &str) -> String {
    let stdout = String::from_utf8(output.stdout).unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "misuse checks failed {how} ({}):\n{stdout}\n{stderr}",
        output.status
    );
    assert!(stdout.ends_with("all misuse checks passed\n"), "{stdout}");
    assert!(
        stderr.is_empty(),
        "the library wrote to stderr {how}:\n{stderr}"
    );
    stdout
}

#[test]
fn c_misuse_checks_pass_with_glibc_malloc_reusing_freed_memory() {
    let binary = build_misuse("c-misuse-plain", &[]);
    let output = Command::new(&binary)
        .arg(golden("golden.fpol"))
        .arg("plain")
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let stdout = misuse_stdout(output, "with glibc malloc");
    // The program fails unless some block freed with handle A came back for handle B; the count
    // is printed to show it.
    let reuse = stdout
        .lines()
        .find(|line| line.starts_with("blocks freed with A and reused by B: "))
        .unwrap_or_else(|| panic!("no reuse line in {stdout}"));
    assert!(!reuse.contains(": 0 of"), "{reuse}");
}

#[test]
fn c_misuse_checks_pass_under_asan_and_ubsan() {
    let sanitizers = [
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
        "-fno-omit-frame-pointer",
    ];
    let binary = build_misuse("c-misuse-asan", &sanitizers);
    let output = Command::new(&binary)
        .arg(golden("golden.fpol"))
        .arg("asan")
        .env("RUST_BACKTRACE", "1")
        .env("ASAN_OPTIONS", "detect_leaks=1:halt_on_error=1")
        .env("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
        .output()
        .unwrap();
    misuse_stdout(output, "under ASan + UBSan");
}

#[test]
fn c_misuse_checks_pass_under_valgrind() {
    let binary = build_misuse("c-misuse-valgrind", &[]);
    let output = memcheck(
        &binary,
        &[&golden("golden.fpol"), Path::new("valgrind")],
        None,
    );
    misuse_stdout(output, "under valgrind");
}
