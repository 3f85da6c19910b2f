//! `trainer export-fmu POLICY --out controller.fmu` (and `trainer export RUN --fmu ...`): a policy
//! file packaged as an FMI 2.0 co-simulation FMU around the workspace's one controller library
//! (models/controller). The archive holds that library, the policy and its sample period in
//! `resources/`, and the modelDescription.xml that the library itself generates for them.

use anyhow::{bail, Context};
use clap::Args;
use policy_controller::{Resources, MODEL_IDENTIFIER};
use policy_runtime::Policy;
use std::ffi::{c_char, CStr, CString};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The controller library as cargo names it (`cargo build --release -p controller-fmu`).
const LIBRARY_FILE: &str = "libpolicy_controller.so";

/// Where the library sits inside the FMU.
const BINARY_DIR: &str = "binaries/linux64";

/// How the controller FMU is built: its sample period and the library it wraps.
#[derive(Args, Clone, Debug, Default)]
pub struct FmuOptions {
    /// The plant the policy drives: checks that the policy fits it (names, counts, action ranges)
    /// and takes its step size as the sample period.
    #[arg(long, value_name = "FMU")]
    pub plant: Option<PathBuf>,
    /// fmu-env binding TOML for the plant (default: its resources/rl_binding.toml or the defaults).
    #[arg(long, value_name = "TOML", requires = "plant")]
    pub binding: Option<PathBuf>,
    /// Seconds between two samples of the controller (default: the plant's step size).
    #[arg(long, value_name = "SECONDS")]
    pub sample_period: Option<f64>,
    /// The controller library (default: libpolicy_controller.so beside the trainer binary or in
    /// its deps/ folder, whichever cargo built last).
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
}

/// Options of `trainer export-fmu`.
#[derive(Args)]
pub struct ExportFmuArgs {
    /// The policy file (written by `trainer export`).
    pub policy: PathBuf,
    /// The controller FMU to write (an existing file is not overwritten).
    #[arg(long, short)]
    pub out: PathBuf,
    #[command(flatten)]
    pub fmu: FmuOptions,
}

/// Runs `trainer export-fmu`.
pub fn run(args: &ExportFmuArgs) -> anyhow::Result<()> {
    let bytes = crate::eval::read_policy_file(&args.policy)?;
    write_controller_fmu(&bytes, &args.fmu, &args.out)
}

/// Packages the policy in `bytes` as the controller FMU `out` and says what it wrote.
pub fn write_controller_fmu(bytes: &[u8], options: &FmuOptions, out: &Path) -> anyhow::Result<()> {
    let policy = Policy::parse(bytes).context("not a valid policy file")?;
    refuse_existing(out)?;
    let sample_period = sample_period(bytes, options)?;
    let library = library_path(options.library.as_deref())?;
    let stage = tempfile::tempdir().context("create a temporary folder")?;
    let binary = stage
        .path()
        .join(BINARY_DIR)
        .join(format!("{MODEL_IDENTIFIER}.so"));
    let resources_dir = stage.path().join("resources");
    std::fs::create_dir_all(binary.parent().expect("a folder"))?;
    std::fs::create_dir_all(&resources_dir)?;
    std::fs::copy(&library, &binary)
        .with_context(|| format!("copy the controller library {}", library.display()))?;
    let resources = Resources {
        policy: bytes.to_vec(),
        sample_period,
    };
    resources.write(&resources_dir)?;
    let xml = model_description(&binary, &resources_dir)?;
    write_archive(stage.path(), &xml, out)?;
    println!(
        "{}: controller FMU, {} inputs -> {} outputs, sampled every {sample_period} s",
        out.display(),
        policy.observation_size(),
        policy.action_size()
    );
    Ok(())
}

/// Refuses to write over an existing file.
pub fn refuse_existing(out: &Path) -> anyhow::Result<()> {
    if out.exists() {
        bail!(
            "{} exists; remove it or choose another path (a controller FMU is never overwritten)",
            out.display()
        );
    }
    Ok(())
}

/// The sample period: given, or the plant's step size once the policy is checked against it.
fn sample_period(bytes: &[u8], options: &FmuOptions) -> anyhow::Result<f64> {
    let from_plant = match &options.plant {
        Some(plant) => {
            let env = crate::eval::load_env(plant, options.binding.as_deref())?;
            crate::eval::Controller::new(bytes, env.spec()).with_context(|| {
                format!("the policy does not fit the plant {}", plant.display())
            })?;
            Some(env.spec().step_size)
        }
        None => None,
    };
    match (options.sample_period, from_plant) {
        (Some(given), _) => {
            let text = given.to_string();
            policy_controller::parse_sample_period(text.as_bytes())
                .map_err(|reason| anyhow::anyhow!("--sample-period: {reason}"))
        }
        (None, Some(step)) => Ok(step),
        (None, None) => bail!(
            "the policy file does not record the plant's step: give the plant (--plant model.fmu) or --sample-period SECONDS"
        ),
    }
}

/// The library to package: `given`, or the one cargo builds beside this binary.
fn library_path(given: Option<&Path>) -> anyhow::Result<PathBuf> {
    let path = match given {
        Some(path) => path.to_path_buf(),
        None => {
            let exe = std::env::current_exe().context("locate the trainer binary")?;
            let dir = exe.parent().context("the trainer binary's folder")?;
            // cargo leaves the library beside the binary when it builds the workspace, and only in
            // deps/ when it builds it as the trainer's dependency: the newer one is current
            let modified = |p: &PathBuf| std::fs::metadata(p).and_then(|m| m.modified()).ok();
            [dir.join(LIBRARY_FILE), dir.join("deps").join(LIBRARY_FILE)]
                .into_iter()
                .filter(|p| p.is_file())
                .max_by_key(modified)
                .unwrap_or_else(|| dir.join(LIBRARY_FILE))
        }
    };
    if !path.is_file() {
        bail!(
            "the controller library {} is missing: build it with `cargo build --release -p controller-fmu` \
             (`cargo xtask fmu` builds it too) or pass --library",
            path.display()
        );
    }
    Ok(path)
}

/// The XML the staged library generates for the staged resources (the same code path as
/// fmi2Instantiate's, so the archive's GUID is the one its library will check).
fn model_description(library: &Path, resources: &Path) -> anyhow::Result<String> {
    type Describe = unsafe extern "C" fn(*const c_char, *mut *const c_char) -> *const c_char;
    let dir = CString::new(resources.to_str().context("a UTF-8 temporary path")?)?;
    // SAFETY: the library is the workspace's controller library (checked by its symbol); the
    // function takes a C string and a writable pointer and returns C strings it keeps alive.
    unsafe {
        let lib = libloading::Library::new(library)
            .with_context(|| format!("load the controller library {}", library.display()))?;
        let describe: libloading::Symbol<Describe> = lib
            .get(b"policy_controller_model_description")
            .with_context(|| format!("{} is not the controller library", library.display()))?;
        let mut xml = std::ptr::null();
        let reason = describe(dir.as_ptr(), &mut xml);
        if !reason.is_null() {
            bail!("{}", CStr::from_ptr(reason).to_string_lossy());
        }
        Ok(CStr::from_ptr(xml).to_str()?.to_owned())
    }
}

/// Zips the staged folder and the XML into `out`, through a partial file renamed at the end (and
/// removed if anything fails).
fn write_archive(stage: &Path, xml: &str, out: &Path) -> anyhow::Result<()> {
    let partial = out.with_extension("fmu.partial");
    let written = zip_into(stage, xml, &partial)
        .and_then(|()| std::fs::rename(&partial, out).map_err(anyhow::Error::from));
    if written.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    written.with_context(|| format!("write {}", out.display()))
}

fn zip_into(stage: &Path, xml: &str, path: &Path) -> anyhow::Result<()> {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path)?);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    zip.start_file("modelDescription.xml", options)?;
    zip.write_all(xml.as_bytes())?;
    let binary = format!("{BINARY_DIR}/{MODEL_IDENTIFIER}.so");
    let resources = [
        policy_controller::POLICY_FILE,
        policy_controller::SAMPLE_PERIOD_FILE,
    ]
    .map(|name| format!("resources/{name}"));
    for entry in std::iter::once(&binary).chain(&resources) {
        zip.start_file(entry.as_str(), options)?;
        zip.write_all(&std::fs::read(stage.join(entry))?)?;
    }
    zip.finish()?;
    Ok(())
}
