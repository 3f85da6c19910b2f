//! The bad-input corpus: broken and hostile FMUs, generated here at run time. Each must give an
//! error naming the problem (no panic), and nothing may be written outside the temporary folder.

mod common;

use std::path::{Path, PathBuf};

use common::{
    compile, description2, first_order2, first_order2_with, package, zip, COSIMULATION2, GUID2,
};
use fmu_env::{EnvError, FmuEnv};

fn load_error(fmu: &Path) -> EnvError {
    match FmuEnv::load(fmu, None) {
        Ok(_) => panic!("{} loaded", fmu.display()),
        Err(e) => e,
    }
}

fn assert_mentions(error: &EnvError, expected: &str) {
    assert!(
        error.to_string().contains(expected),
        "`{error}` does not mention `{expected}`"
    );
}

/// Loading `fmu` fails with an error that matches `pattern` and mentions each `text`.
macro_rules! refused {
    ($fmu:expr, $pattern:pat $(if $guard:expr)? $(, $text:expr)* $(,)?) => {{
        let error = load_error($fmu);
        assert!(matches!(error, $pattern $(if $guard)?), "{error:?}");
        $(assert_mentions(&error, $text);)*
    }};
}

fn library(dir: &Path, defines: &[&str]) -> Vec<u8> {
    compile("first_order_fmi2.c", defines, &dir.join("lib.so"))
}

/// `dir/<name>.fmu`: the first-order model's description and `entry` (a path and its bytes).
fn archive(dir: &Path, name: &str, entry: (&str, &[u8])) -> PathBuf {
    let path = dir.join(format!("{name}.fmu"));
    package(&path, &description2("2.0", GUID2), entry, &[])
}

/// The first-order FMU with `description` instead of its own.
fn described(dir: &Path, name: &str, description: &str) -> PathBuf {
    first_order2_with(dir, name, &[], description, &[])
}

/// A path in the system temp folder that an escaping entry would create.
fn escape_target(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("fmu-env-escape-{tag}-{}", std::process::id()))
}

#[test]
fn missing_file() {
    let fmu = Path::new("/nonexistent/model.fmu");
    refused!(
        fmu,
        EnvError::Io { .. },
        "cannot read /nonexistent/model.fmu"
    );
}

#[test]
fn not_a_zip() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("text.fmu");
    std::fs::write(&fmu, "this is not an FMU").unwrap();
    refused!(&fmu, EnvError::NotZip { .. }, "not a zip archive");
}

#[test]
fn empty_zip() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("empty.fmu");
    zip(&fmu, &[]);
    refused!(
        &fmu,
        EnvError::MissingModelDescription,
        "no modelDescription.xml"
    );
}

#[test]
fn no_model_description() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("no-md.fmu");
    let lib = library(dir.path(), &[]);
    zip(&fmu, &[("binaries/linux64/first_order.so", &lib)]);
    refused!(&fmu, EnvError::MissingModelDescription);
}

#[test]
fn malformed_xml() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("bad-xml.fmu");
    let xml = b"<fmiModelDescription fmiVersion=\"2.0\"><ModelVariables>";
    zip(&fmu, &[("modelDescription.xml", xml)]);
    refused!(
        &fmu,
        EnvError::MalformedModelDescription(_),
        "malformed modelDescription.xml"
    );
}

#[test]
fn not_a_number_in_the_description() {
    let dir = tempfile::tempdir().unwrap();
    let description = description2("2.0", GUID2).replace("stepSize=\"0.1\"", "stepSize=\"fast\"");
    let fmu = described(dir.path(), "nan-attr", &description);
    assert_mentions(&load_error(&fmu), "stepSize=\"fast\" is not a number");
}

#[test]
fn fmi_1_0() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = described(dir.path(), "fmi1", &description2("1.0", GUID2));
    refused!(
        &fmu,
        EnvError::UnsupportedFmiVersion(ref v) if v == "1.0",
        "unsupported FMI version `1.0`"
    );
}

#[test]
fn unknown_fmi_version() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = described(dir.path(), "fmi4", &description2("4.0", GUID2));
    assert_mentions(&load_error(&fmu), "unsupported FMI version `4.0`");
}

#[test]
fn neither_interface() {
    let dir = tempfile::tempdir().unwrap();
    let description = description2("2.0", GUID2).replace(COSIMULATION2, "");
    let fmu = described(dir.path(), "none", &description);
    refused!(
        &fmu,
        EnvError::NoInterface,
        "neither a CoSimulation nor a ModelExchange interface"
    );
}

#[test]
fn a_model_exchange_claim_over_a_co_simulation_binary() {
    let dir = tempfile::tempdir().unwrap();
    let model_exchange = r#"<ModelExchange modelIdentifier="first_order"/>"#;
    let description = description2("2.0", GUID2).replace(COSIMULATION2, model_exchange);
    let fmu = described(dir.path(), "me", &description);
    refused!(
        &fmu,
        EnvError::MissingFunction { .. },
        "does not export fmi2SetTime"
    );
}

#[test]
fn no_binary_for_this_platform() {
    let dir = tempfile::tempdir().unwrap();
    let dll = (
        "binaries/win64/first_order.dll",
        &b"MZ not really a DLL"[..],
    );
    refused!(
        &archive(dir.path(), "windows-only", dll),
        EnvError::NoBinary { .. },
        "no binary for this platform: expected binaries/linux64/first_order.so",
        "binaries/win64/first_order.dll"
    );
}

#[test]
fn binary_that_is_not_a_shared_library() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = (
        "binaries/linux64/first_order.so",
        &b"\x7fELF but truncated"[..],
    );
    refused!(
        &archive(dir.path(), "garbage", garbage),
        EnvError::LibraryLoad { .. },
        "cannot load the FMU's binary binaries/linux64/first_order.so"
    );
}

#[test]
fn binary_missing_fmi2_do_step() {
    let dir = tempfile::tempdir().unwrap();
    refused!(
        &first_order2(dir.path(), "no-dostep", &["NO_DOSTEP"]),
        EnvError::MissingFunction {
            function: "fmi2DoStep",
            ..
        },
        "does not export fmi2DoStep"
    );
}

#[test]
fn wrong_guid() {
    let dir = tempfile::tempdir().unwrap();
    let description = description2("2.0", "{not-the-binary's-guid}");
    refused!(
        &described(dir.path(), "guid", &description),
        EnvError::Instantiation { .. },
        "fmi2Instantiate returned NULL",
        "GUID",
        "{not-the-binary's-guid}"
    );
}

#[test]
fn entry_climbing_out_with_dot_dot() {
    let dir = tempfile::tempdir().unwrap();
    let target = escape_target("dotdot");
    let name = format!("../{}", target.file_name().unwrap().to_string_lossy());
    let fmu = archive(dir.path(), "zip-slip", (&name, b"escaped"));
    refused!(
        &fmu,
        EnvError::UnsafeEntry { .. },
        &format!("entry `{name}`")
    );
    assert!(!target.exists(), "{} was written", target.display());
}

#[test]
fn entry_with_absolute_path() {
    let dir = tempfile::tempdir().unwrap();
    let target = escape_target("absolute");
    let name = target.to_string_lossy().into_owned();
    // The zip writer strips a leading `/`; write `_tmp/...` and patch the `_` into `/`.
    let placeholder = format!("_{}", &name[1..]);
    let fmu = archive(dir.path(), "absolute", (&placeholder, b"escaped"));
    let mut bytes = std::fs::read(&fmu).unwrap();
    let mut patched = 0;
    while let Some(at) = bytes
        .windows(placeholder.len())
        .position(|w| w == placeholder.as_bytes())
    {
        bytes[at] = b'/';
        patched += 1;
    }
    assert_eq!(patched, 2, "local and central headers");
    std::fs::write(&fmu, bytes).unwrap();
    refused!(&fmu, EnvError::UnsafeEntry { .. }, "is an absolute path");
    assert!(!target.exists(), "{} was written", target.display());
}

#[test]
fn symlink_entry() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("symlink.fmu");
    let mut writer = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    writer
        .add_symlink(
            "resources/passwd",
            "/etc/passwd",
            zip::write::SimpleFileOptions::default(),
        )
        .unwrap();
    writer.finish().unwrap();
    refused!(&fmu, EnvError::UnsafeEntry { .. }, "symbolic link");
}

#[test]
fn huge_declared_uncompressed_size() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("bomb.fmu");
    zip(
        &fmu,
        &[(
            "modelDescription.xml",
            description2("2.0", GUID2).as_bytes(),
        )],
    );
    // Declare ~4 GiB uncompressed in the central directory (offset 24 of its file header).
    let mut bytes = std::fs::read(&fmu).unwrap();
    let central = bytes
        .windows(4)
        .position(|w| w == b"PK\x01\x02")
        .expect("central directory header");
    bytes[central + 24..central + 28].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    std::fs::write(&fmu, bytes).unwrap();
    refused!(
        &fmu,
        EnvError::ArchiveTooLarge {
            declared: 0xFFFF_FFF0,
            ..
        },
        "too large: it declares 4294967280 bytes uncompressed"
    );
}

#[test]
fn do_step_returning_fmi2_error() {
    let dir = tempfile::tempdir().unwrap();
    let mut env =
        FmuEnv::load(&first_order2(dir.path(), "err", &["STEP_ERROR_AT=1"]), None).unwrap();
    env.reset(0).unwrap();
    let error = env.step(&[0.0]).unwrap_err();
    assert!(
        matches!(
            error,
            EnvError::FmiCall {
                function: "fmi2DoStep",
                status: fmu_env::FmiStatus::Error,
                ..
            }
        ),
        "{error:?}"
    );
    assert!(error.is_recoverable());
    assert_mentions(&error, "fmi2DoStep returned Error at t = 0");
}

#[test]
fn outputs_that_are_nan() {
    let dir = tempfile::tempdir().unwrap();
    // NaN from the first step: already the observation after reset is NaN-free (steps = 0), the
    // first step's is not.
    let mut env = FmuEnv::load(&first_order2(dir.path(), "nan", &["NAN_AT=1"]), None).unwrap();
    env.reset(0).unwrap();
    let error = env.step(&[0.0]).unwrap_err();
    assert!(matches!(error, EnvError::NonFinite { .. }), "{error:?}");
    assert_mentions(&error, "non-finite value for `x` (NaN)");
}

#[test]
fn input_without_range() {
    let dir = tempfile::tempdir().unwrap();
    let description = description2("2.0", GUID2).replace(" min=\"-3\" max=\"1\"", "");
    refused!(
        &described(dir.path(), "no-range", &description),
        EnvError::Binding(_),
        "input `u` has no declared min/max"
    );
}

#[test]
fn broken_carried_binding() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = first_order2_with(
        dir.path(),
        "bad-binding",
        &[],
        &description2("2.0", GUID2),
        &[("resources/rl_binding.toml", b"observations = 3")],
    );
    let error = load_error(&fmu);
    assert_mentions(&error, "the FMU's resources/rl_binding.toml");
    assert_mentions(&error, "invalid type");
}
