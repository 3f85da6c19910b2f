//! The one error type of the crate, and whether a training run can go on after it.

use std::path::PathBuf;

/// How an FMI function call failed (the FMI status it returned).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiStatus {
    /// `fmi2Discard` / `fmi3Discard`.
    Discard,
    /// `fmi2Error` / `fmi3Error`.
    Error,
    /// `fmi2Fatal` / `fmi3Fatal`: every instance of this FMU is corrupted.
    Fatal,
}

impl std::fmt::Display for FmiStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FmiStatus::Discard => "Discard",
            FmiStatus::Error => "Error",
            FmiStatus::Fatal => "Fatal",
        })
    }
}

/// Everything that can go wrong between a path to an FMU and a step of its environment.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The FMU or binding file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file is not a zip archive (an FMU is one).
    #[error("{path} is not an FMU: not a zip archive ({reason})")]
    NotZip {
        /// The file.
        path: PathBuf,
        /// What the zip reader said.
        reason: String,
    },
    /// An archive entry would land outside the extraction folder, or is a link.
    #[error("unsafe FMU archive: entry `{entry}` {reason}; nothing was extracted")]
    UnsafeEntry {
        /// The entry's name as stored in the archive.
        entry: String,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The archive would unpack to more than the limit (a zip bomb, or not an FMU).
    #[error(
        "FMU archive too large: it declares {declared} bytes uncompressed, the limit is {limit}"
    )]
    ArchiveTooLarge {
        /// Bytes declared (or found while extracting).
        declared: u64,
        /// [`crate::MAX_UNCOMPRESSED_BYTES`].
        limit: u64,
    },
    /// Extraction failed for another reason (corrupt entry, disk full).
    #[error("cannot extract FMU archive: {0}")]
    Extract(String),
    /// The archive has no `modelDescription.xml` at its root.
    #[error("not an FMU: the archive has no modelDescription.xml at its root")]
    MissingModelDescription,
    /// `modelDescription.xml` is not well-formed XML or not a valid FMI model description.
    #[error("malformed modelDescription.xml: {0}")]
    MalformedModelDescription(String),
    /// FMI 1.0, or a version this crate does not know.
    #[error("unsupported FMI version `{0}`: fmu-env loads FMI 2.0 and FMI 3.0 FMUs")]
    UnsupportedFmiVersion(String),
    /// The model description offers neither interface.
    #[error("the FMU has neither a CoSimulation nor a ModelExchange interface")]
    NoInterface,
    /// A Model Exchange FMU could not be integrated over a step (solver, derivatives, events).
    #[error("{model} (Model Exchange) at t = {time}: {reason}")]
    Solver {
        /// The FMU's `modelName`.
        model: String,
        /// What went wrong, and what to change.
        reason: String,
        /// Simulation time where it stopped.
        time: f64,
    },
    /// The FMU has no shared library for the platform we run on.
    #[error("no binary for this platform: expected {expected} in the FMU; binaries it has: [{}]", .found.join(", "))]
    NoBinary {
        /// Path inside the archive where the library should be.
        expected: String,
        /// Files under `binaries/` in the archive.
        found: Vec<String>,
    },
    /// The shared library exists but could not be loaded.
    #[error("cannot load the FMU's binary {library}: {reason}")]
    LibraryLoad {
        /// Path inside the archive.
        library: String,
        /// What the dynamic loader said.
        reason: String,
    },
    /// The shared library lacks an FMI function the environment calls.
    #[error("the FMU's binary {library} does not export {function}")]
    MissingFunction {
        /// Path inside the archive.
        library: String,
        /// The FMI function.
        function: &'static str,
    },
    /// `fmi2Instantiate` / `fmi3InstantiateCoSimulation` returned NULL.
    #[error(
        "{function} returned NULL: the FMU refused to instantiate (usually a GUID / instantiationToken \
         mismatch between modelDescription.xml, which says `{guid}`, and the binary)"
    )]
    Instantiation {
        /// The FMI function.
        function: &'static str,
        /// The GUID / instantiation token of the model description.
        guid: String,
    },
    /// The binding file, or the binding it asks for, does not fit the FMU.
    #[error("binding: {0}")]
    Binding(String),
    /// An FMI call failed during reset or step.
    #[error("{function} returned {status} at t = {time}")]
    FmiCall {
        /// The FMI function.
        function: &'static str,
        /// The status it returned.
        status: FmiStatus,
        /// Simulation time of the call.
        time: f64,
    },
    /// The FMU returned NaN or infinity for a variable the environment reads.
    #[error("the FMU returned a non-finite value for `{variable}` ({value}) at t = {time}")]
    NonFinite {
        /// The variable.
        variable: String,
        /// The value it returned.
        value: f64,
        /// Simulation time.
        time: f64,
    },
    /// The caller used the environment wrongly (action length, step before reset, ...).
    #[error("{0}")]
    Usage(String),
    /// One instance of a [`crate::VecEnv`] of several failed.
    #[error("instance {index}: {error}")]
    Worker {
        /// Which instance.
        index: usize,
        /// Its error (in the message; not a `source`, so a chain does not print it twice).
        error: Box<EnvError>,
    },
    /// A [`crate::VecEnv`] worker thread is gone (it panicked).
    #[error("instance {0}: its worker thread has stopped")]
    WorkerGone(usize),
}

impl EnvError {
    /// [`EnvError::Solver`]: `model` could not be integrated at `time`, for `reason`.
    pub(crate) fn solver(model: &str, reason: impl Into<String>, time: f64) -> EnvError {
        EnvError::Solver {
            model: model.to_owned(),
            reason: reason.into(),
            time,
        }
    }

    /// Whether the run can go on with this environment after [`crate::FmuEnv::recover`]
    /// (a fresh instance): true for failed or non-finite steps, false for `Fatal`, loading
    /// problems and misuse.
    pub fn is_recoverable(&self) -> bool {
        match self {
            EnvError::FmiCall { status, .. } => *status != FmiStatus::Fatal,
            EnvError::NonFinite { .. } | EnvError::Solver { .. } => true,
            EnvError::Worker { error, .. } => error.is_recoverable(),
            _ => false,
        }
    }
}
