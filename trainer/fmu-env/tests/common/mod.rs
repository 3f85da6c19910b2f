//! Test FMUs built at run time: the C models in tests/c compiled with `cc`, zipped with a
//! model description written here (or beside the C source), in a temporary folder.
#![allow(dead_code)] // each test file uses a different part of this module

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

pub const GUID2: &str = "{fmu-env-first-order-2}";

/// Compiles `tests/c/<source>` into a shared library with the given `-D` defines.
pub fn compile(source: &str, defines: &[&str], out: &Path) -> Vec<u8> {
    // `../fmu-env` from this crate and from the trainer's tests, which include this module too.
    let source = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fmu-env/tests/c")
        .join(source);
    let mut command = Command::new("cc");
    command
        .args(["-shared", "-fPIC", "-O2", "-o"])
        .arg(out)
        .arg(&source);
    for define in defines {
        command.arg(format!("-D{define}"));
    }
    let status = command
        .arg("-lm")
        .status()
        .expect("run cc (gcc) to build a test FMU");
    assert!(status.success(), "cc failed on {}", source.display());
    std::fs::read(out).unwrap()
}

/// Writes a zip archive with the given entries.
pub fn zip(path: &Path, entries: &[(&str, &[u8])]) {
    let mut writer = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    for (name, bytes) in entries {
        writer.start_file(*name, options).unwrap();
        writer.write_all(bytes).unwrap();
    }
    writer.finish().unwrap();
}

/// The first-order model's co-simulation interface, as [`description2`] writes it.
pub const COSIMULATION2: &str = r#"<CoSimulation modelIdentifier="first_order" canHandleVariableCommunicationStepSize="true"/>"#;

/// modelDescription.xml of the FMI 2.0 first-order model (co-simulation, [`COSIMULATION2`]).
pub fn description2(fmi_version: &str, guid: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="{fmi_version}" modelName="FirstOrder" guid="{guid}" generationTool="fmu-env tests" numberOfEventIndicators="0">
  {COSIMULATION2}
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0" min="-3" max="1"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="reward" valueReference="3" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="terminated" valueReference="4" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <ScalarVariable name="last_comm_point" valueReference="5" causality="local" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="tau" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="seed" valueReference="7" causality="parameter" variability="fixed" initial="exact"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/><Unknown index="3"/><Unknown index="4"/><Unknown index="5"/></Outputs>
  </ModelStructure>
</fmiModelDescription>
"#
    )
}

/// The FMI 2.0 first-order FMU compiled with `defines`, written to `dir/<name>.fmu`.
pub fn first_order2(dir: &Path, name: &str, defines: &[&str]) -> PathBuf {
    first_order2_with(dir, name, defines, &description2("2.0", GUID2), &[])
}

/// Like [`first_order2`] with a given description and extra archive entries.
pub fn first_order2_with(
    dir: &Path,
    name: &str,
    defines: &[&str],
    description: &str,
    extra: &[(&str, &[u8])],
) -> PathBuf {
    let library = compile(
        "first_order_fmi2.c",
        defines,
        &dir.join(format!("{name}.so")),
    );
    let binary = ("binaries/linux64/first_order.so", library.as_slice());
    package(&dir.join(format!("{name}.fmu")), description, binary, extra)
}

/// Zips `path`: the model description, the `binary` (its path in the archive and its bytes) and
/// the `extra` entries.
pub fn package(
    path: &Path,
    description: &str,
    binary: (&str, &[u8]),
    extra: &[(&str, &[u8])],
) -> PathBuf {
    let mut entries = vec![("modelDescription.xml", description.as_bytes()), binary];
    entries.extend_from_slice(extra);
    zip(path, &entries);
    path.to_path_buf()
}

/// The FMI 3.0 first-order FMU, with `resources/rl_binding.toml` = `binding` when given.
pub fn first_order3(dir: &Path, binding: Option<&str>) -> PathBuf {
    // the XML is a file of its own: the Python package's tests build the same FMU
    let description = include_str!("../c/first_order_fmi3.xml");
    fmi3_fmu(
        dir,
        "first_order3",
        "first_order_fmi3.c",
        description,
        binding,
    )
}

/// `dir/<identifier>.fmu`: tests/c/`source` compiled, `description`, and `binding` as its
/// `resources/rl_binding.toml` when given.
fn fmi3_fmu(
    dir: &Path,
    identifier: &str,
    source: &str,
    description: &str,
    binding: Option<&str>,
) -> PathBuf {
    let library = compile(source, &[], &dir.join(format!("{identifier}.so")));
    let binary = format!("binaries/x86_64-linux/{identifier}.so");
    let carried = binding.map(|b| ("resources/rl_binding.toml", b.as_bytes()));
    let path = dir.join(format!("{identifier}.fmu"));
    let extra: Vec<(&str, &[u8])> = carried.into_iter().collect();
    package(&path, description, (&binary, &library), &extra)
}

pub const TOKEN_TYPES3: &str = "{fmu-env-types-3}";

/// The FMI 3.0 FMU of tests/c/types_fmi3.c (a variable of each type fmu-env binds, and arrays),
/// with `resources/rl_binding.toml` = `binding` when given.
pub fn types3(dir: &Path, binding: Option<&str>) -> PathBuf {
    let description = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Types3" instantiationToken="{TOKEN_TYPES3}" generationTool="fmu-env tests">
  <CoSimulation modelIdentifier="types3" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="u" valueReference="0" causality="input" variability="continuous" start="0.5 -0.5" min="-1" max="1"><Dimension valueReference="15"/></Float64>
    <Float32 name="f" valueReference="1" causality="input" variability="continuous" start="0" min="-2" max="2"/>
    <Float64 name="x" valueReference="2" causality="output" variability="continuous"/>
    <Float32 name="x32" valueReference="3" causality="output" variability="continuous"/>
    <Int8 name="i8" valueReference="4" causality="output" variability="discrete"/>
    <Int16 name="i16" valueReference="5" causality="output" variability="discrete"/>
    <Int32 name="i32" valueReference="6" causality="output" variability="discrete"/>
    <Int64 name="i64" valueReference="7" causality="output" variability="discrete"/>
    <UInt8 name="u8" valueReference="8" causality="output" variability="discrete"/>
    <UInt16 name="u16" valueReference="9" causality="output" variability="discrete"/>
    <UInt32 name="u32" valueReference="10" causality="output" variability="discrete"/>
    <UInt64 name="u64" valueReference="11" causality="output" variability="discrete"/>
    <Float64 name="xs" valueReference="12" causality="output" variability="continuous"><Dimension start="3"/></Float64>
    <Float64 name="reward" valueReference="13" causality="output" variability="continuous"/>
    <UInt64 name="seed" valueReference="14" causality="parameter" variability="fixed" start="0"/>
    <UInt64 name="n" valueReference="15" causality="structuralParameter" variability="fixed" start="2"/>
    <Float64 name="f_seen" valueReference="16" causality="local" variability="continuous"/>
    <Float64 name="u_seen" valueReference="17" causality="local" variability="continuous"><Dimension start="2"/></Float64>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2"/><Output valueReference="3"/><Output valueReference="4"/><Output valueReference="5"/>
    <Output valueReference="6"/><Output valueReference="7"/><Output valueReference="8"/><Output valueReference="9"/>
    <Output valueReference="10"/><Output valueReference="11"/><Output valueReference="12"/><Output valueReference="13"/>
  </ModelStructure>
</fmiModelDescription>
"#
    );
    fmi3_fmu(dir, "types3", "types_fmi3.c", &description, binding)
}

/// x after one exact step of the first-order lag: u + (x - u) exp(-h / tau).
pub fn lag(x: f64, u: f64, h: f64, tau: f64) -> f64 {
    u + (x - u) * (-h / tau).exp()
}

/// Initial state the models derive from the seed: (seed mod 1000) / 1000 - 0.5.
pub fn x0(seed: u64) -> f64 {
    ((seed as u32) % 1000) as f64 / 1000.0 - 0.5
}

/// `target/fmu/<name>` of the workspace, built by `cargo xtask fmu`; a missing file fails the test.
pub fn workspace_fmu(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../target/fmu")
        .join(name);
    assert!(
        path.is_file(),
        "{} is missing: run `cargo xtask fmu` first (CI does)",
        path.display()
    );
    path
}

/// `dir/<name>.fmu`: the Model Exchange test model tests/c/`model`.c compiled with `defines`
/// (FMI 3.0: with `FMI3`, described by tests/c/`model`3.xml, else FMI 2.0 and `model`.xml).
pub fn model_exchange(
    dir: &Path,
    model: &str,
    name: &str,
    defines: &[&str],
    version: fmu_env::model::FmiVersion,
) -> PathBuf {
    let c = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fmu-env/tests/c");
    let (identifier, platform, mut defines) = match version {
        fmu_env::model::FmiVersion::V2 => (model.to_owned(), "linux64", defines.to_vec()),
        fmu_env::model::FmiVersion::V3 => (
            format!("{model}3"),
            "x86_64-linux",
            [defines, &["FMI3"]].concat(),
        ),
    };
    defines.sort();
    let description = std::fs::read_to_string(c.join(format!("{identifier}.xml"))).unwrap();
    let library = compile(
        &format!("{model}.c"),
        &defines,
        &dir.join(format!("{name}.so")),
    );
    let binary = format!("binaries/{platform}/{identifier}.so");
    package(
        &dir.join(format!("{name}.fmu")),
        &description,
        (&binary, &library),
        &[],
    )
}

/// [`model_exchange`] of FMI 2.0.
pub fn model_exchange2(dir: &Path, model: &str, name: &str, defines: &[&str]) -> PathBuf {
    model_exchange(dir, model, name, defines, fmu_env::model::FmiVersion::V2)
}
