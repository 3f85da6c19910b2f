//! The same bits with `-C target-cpu=native` (AVX-512 and FMA available here) as with the
//! baseline target, for each kernel: a small program using only this crate is built twice and
//! run on the golden cases with the scalar and (where the CPU has them) the AVX and AVX-512
//! kernels. Both
//! builds enable the `no-panic` feature with fat LTO, so they link only if the optimiser proves
//! that `Policy::parse`, `Policy::act`, `Policy::act_with`, `Policy::pack` and
//! `Packed::act_with` contain no panic path at all. The packed policy runs on every kernel too.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

mod support;

/// Builds `tests/support/bits_probe.rs` against this crate with `rustflags`, into its own target dir.
fn build_probe(name: &str, rustflags: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bits-probe");
    let manifest = write_probe_package(&root);
    let target_dir = root.join(format!("target-{name}"));
    let status = Command::new(env!("CARGO"))
        .args(["build", "--release", "--offline", "--quiet"])
        .arg("--manifest-path")
        .arg(manifest)
        .arg("--target-dir")
        .arg(&target_dir)
        .env("RUSTFLAGS", rustflags)
        .env("CARGO_PROFILE_RELEASE_LTO", "fat")
        .env("CARGO_PROFILE_RELEASE_CODEGEN_UNITS", "1")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_RUSTFLAGS")
        .env_remove("CARGO_TARGET_DIR")
        .status()
        .unwrap();
    assert!(
        status.success(),
        "building the probe with RUSTFLAGS={rustflags:?} failed"
    );
    target_dir.join("release/bits_probe")
}

/// Writes the probe's package (a binary over this crate with `no-panic`) under `root`, with the
/// workspace's lock file so that it uses the dependency versions the tests use; its manifest.
fn write_probe_package(root: &Path) -> PathBuf {
    let manifest_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::create_dir_all(root).unwrap();
    let manifest = format!(
        "[package]\nname = \"bits-probe\"\nversion = \"0.0.0\"\nedition = \"2021\"\n\n\
         [[bin]]\nname = \"bits_probe\"\npath = {main:?}\n\n\
         [dependencies]\npolicy-runtime = {{ path = {runtime:?}, features = [\"no-panic\"] }}\n\n[workspace]\n",
        main = manifest_dir.join("tests/support/bits_probe.rs"),
        runtime = manifest_dir,
    );
    std::fs::write(root.join("Cargo.toml"), manifest).unwrap();
    let _ = std::fs::copy(manifest_dir.join("../Cargo.lock"), root.join("Cargo.lock"));
    root.join("Cargo.toml")
}

fn run_probe(binary: &Path, kernel: &str) -> String {
    let data = support::data_dir();
    let output = Command::new(binary)
        .arg(data.join("golden.fpol"))
        .arg(kernel)
        .stdin(std::fs::File::open(data.join("golden_observations.txt")).unwrap())
        .stderr(Stdio::inherit())
        .output()
        .unwrap();
    assert!(output.status.success());
    String::from_utf8(output.stdout).unwrap()
}

/// The kernels this CPU runs: scalar, and AVX and AVX-512 where std's detection finds them.
fn kernels() -> Vec<&'static str> {
    let mut kernels = vec!["scalar"];
    #[cfg(target_arch = "x86_64")]
    for (kernel, found) in [
        ("avx", std::is_x86_feature_detected!("avx")),
        ("avx512", std::is_x86_feature_detected!("avx512f")),
    ] {
        match found {
            true => kernels.push(kernel),
            false => eprintln!("the {kernel} kernel not checked: this CPU lacks it"),
        }
    }
    kernels
}

#[test]
fn native_and_baseline_builds_give_the_golden_bits_and_have_no_panic_path() {
    let golden = std::fs::read_to_string(support::data_dir().join("golden_actions.txt")).unwrap();
    let baseline = build_probe("baseline", "");
    let native = build_probe("native", "-C target-cpu=native");
    let packed: Vec<String> = kernels().iter().map(|k| format!("packed-{k}")).collect();
    let plain = kernels().into_iter().map(String::from);
    for kernel in plain.chain(packed) {
        let kernel = kernel.as_str();
        assert_eq!(
            run_probe(&baseline, kernel),
            golden,
            "baseline build, {kernel} kernel, differs from the golden bits"
        );
        assert_eq!(
            run_probe(&native, kernel),
            golden,
            "target-cpu=native build, {kernel} kernel, differs from the golden bits"
        );
    }
}
