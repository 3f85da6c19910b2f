//! Project tasks.
//!
//! `cargo xtask fmu`  builds the model crates and writes `target/fmu/<model>.fmu`.
//! `cargo xtask test` packages the FMUs, checks that the README's builds reuse their Bullet build,
//! then runs the Rust and Python test suites.

use anyhow::{bail, Context, Result};
use std::ffi::{c_char, CStr};
use std::fs;
use std::io::Write;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// An FMU this workspace ships: its model identifier and its folder.
struct Fmu {
    identifier: &'static str,
    folder: &'static str,
}

const FMUS: [Fmu; 2] = [
    Fmu {
        identifier: "pendulum",
        folder: "models/pendulum",
    },
    Fmu {
        identifier: "hopper",
        folder: "models/hopper",
    },
];

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
}

fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"))
}

fn cargo(root: &Path, args: &[&str]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(args)
        .current_dir(root)
        .status()
        .context("running cargo")?;
    if !status.success() {
        bail!("cargo {} failed", args.join(" "));
    }
    Ok(())
}

/// Reads the modelDescription.xml that the built library itself implements.
fn model_description(library: &Path) -> Result<String> {
    // SAFETY: the library is one of ours, built just now; the symbol returns a static C string.
    unsafe {
        let lib = libloading::Library::new(library)
            .with_context(|| format!("loading {}", library.display()))?;
        let describe: libloading::Symbol<unsafe extern "C" fn() -> *const c_char> = lib
            .get(b"fmi2exportModelDescription")
            .context("the library exports no model description")?;
        Ok(CStr::from_ptr(describe()).to_str()?.to_owned())
    }
}

/// Adds every file under `dir` to the archive under `prefix`, in sorted order.
fn add_tree(
    zip: &mut zip::ZipWriter<fs::File>,
    dir: &Path,
    prefix: &str,
    options: zip::write::SimpleFileOptions,
) -> Result<()> {
    let mut entries: Vec<_> = fs::read_dir(dir)?.collect::<Result<_, _>>()?;
    entries.sort_by_key(|e| e.file_name());
    for entry in entries {
        let name = format!("{prefix}{}", entry.file_name().to_string_lossy());
        if entry.file_type()?.is_dir() {
            zip.add_directory(format!("{name}/"), options)?;
            add_tree(zip, &entry.path(), &format!("{name}/"), options)?;
        } else {
            zip.start_file(name, options)?;
            zip.write_all(&fs::read(entry.path())?)?;
        }
    }
    Ok(())
}

/// Writes `target/fmu/<identifier>.fmu` (through a temporary file, so a failed run leaves the old one).
fn package(root: &Path, fmu: &Fmu) -> Result<PathBuf> {
    let target = target_dir(root);
    let library = target
        .join("release")
        .join(format!("lib{}.so", fmu.identifier));
    let xml = model_description(&library)?;
    let out_dir = target.join("fmu");
    fs::create_dir_all(&out_dir)?;
    let out = out_dir.join(format!("{}.fmu", fmu.identifier));
    let partial = out_dir.join(format!(".{}.fmu.partial", fmu.identifier));
    let mut zip = zip::ZipWriter::new(fs::File::create(&partial)?);
    // Fixed timestamps: the same sources give the same archive.
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    zip.start_file("modelDescription.xml", options)?;
    zip.write_all(xml.as_bytes())?;
    zip.add_directory("binaries/", options)?;
    zip.add_directory("binaries/linux64/", options)?;
    zip.start_file(format!("binaries/linux64/{}.so", fmu.identifier), options)?;
    zip.write_all(&fs::read(&library)?)?;
    zip.add_directory("resources/", options)?;
    let resources = root.join(fmu.folder).join("resources");
    if resources.is_dir() {
        add_tree(&mut zip, &resources, "resources/", options)?;
    }
    zip.finish()?;
    fs::rename(&partial, &out)?;
    Ok(out)
}

/// Builds and packages the FMUs named in `only` (all of them when empty).
fn fmu(root: &Path, only: &[String]) -> Result<()> {
    if let Some(unknown) = only
        .iter()
        .find(|name| !FMUS.iter().any(|f| f.identifier == name.as_str()))
    {
        bail!("no FMU named '{unknown}' (known: pendulum, hopper)");
    }
    let chosen: Vec<&Fmu> = FMUS
        .iter()
        .filter(|f| only.is_empty() || only.iter().any(|n| n == f.identifier))
        .collect();
    // The whole workspace, not just the model crates: cargo unifies the features of shared build
    // dependencies (cc's "parallel", brought by the fmi crate's zstd) over the packages it builds, and
    // a different feature set would make the test build compile Bullet (15-20 minutes) a second time.
    cargo(root, &["build", "--release", "--workspace"])?;
    for fmu in chosen {
        let out = package(root, fmu)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// The README commands that build, each of which must reuse the Bullet build of `cargo xtask fmu`
/// (`cargo run --example` and `cargo test` as the builds they start: `build --example`, `test --no-run`).
const README_BUILDS: [&[&str]; 4] = [
    &[
        "build",
        "--release",
        "-p",
        "hopper-fmu",
        "--example",
        "steps_per_second",
    ],
    &["build", "--release", "-p", "trainer"],
    &["test", "--release", "-p", "sac", "--no-run"],
    &["test", "--release", "-p", "trainer", "--no-run"],
];

/// Runs cargo and fails as soon as it starts compiling Bullet (`rsbullet_sys`), instead of spending
/// 15-40 minutes on a second build: the FMUs are already built, so Bullet must be fresh here.
fn cargo_reusing_bullet(root: &Path, args: &[&str]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut child = Command::new(cargo)
        .args(args)
        .current_dir(root)
        .stderr(Stdio::piped())
        .spawn()
        .context("running cargo")?;
    let stderr = child.stderr.take().context("cargo's stderr")?;
    for line in BufReader::new(stderr).lines() {
        let line = line?;
        eprintln!("{line}");
        if line.trim_start().starts_with("Compiling rsbullet_sys") {
            child.kill().ok();
            child.wait().ok();
            bail!(
                "`cargo {}` compiles rsbullet_sys again: Bullet's build graph has other features under \
                 this package selection (see the build-dependency on cc in models/hopper/Cargo.toml)",
                args.join(" ")
            );
        }
    }
    if !child.wait()?.success() {
        bail!("cargo {} failed", args.join(" "));
    }
    Ok(())
}

/// Checks that every README command that builds reuses the one Bullet build.
fn check_bullet_reuse(root: &Path) -> Result<()> {
    for args in README_BUILDS {
        cargo_reusing_bullet(root, args)?;
    }
    println!(
        "bullet reuse: {} README builds compiled no rsbullet_sys",
        README_BUILDS.len()
    );
    Ok(())
}

fn test(root: &Path) -> Result<()> {
    fmu(root, &[])?;
    check_bullet_reuse(root)?;
    cargo_reusing_bullet(root, &["test", "--release", "--workspace"])?;
    // the Python package, as a user installs it (its tests in tests/python import it)
    let status = Command::new("python3")
        .args([
            "-m",
            "pip",
            "install",
            "-q",
            "--disable-pip-version-check",
            "./python",
        ])
        .current_dir(root)
        .status()
        .context("running pip install ./python")?;
    if !status.success() {
        bail!("pip install ./python failed");
    }
    let status = Command::new("python3")
        .args(["-m", "pytest", "-q", "tests/python"])
        .current_dir(root)
        .status()
        .context("running pytest (pip install -r tests/python/requirements.txt)")?;
    if !status.success() {
        bail!("the Python tests failed");
    }
    Ok(())
}

fn main() -> Result<()> {
    let root = workspace_root();
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("fmu") => fmu(&root, &args[1..]),
        Some("test") => test(&root),
        Some("bullet-reuse") => check_bullet_reuse(&root),
        _ => bail!("usage: cargo xtask <fmu [NAME...] | test | bullet-reuse>\n  fmu           write target/fmu/{{pendulum,hopper}}.fmu\n  test          package the FMUs, check bullet-reuse, run every test\n  bullet-reuse  check that each README build reuses the Bullet build of `fmu`"),
    }
}
