//! `trainer inspect model.fmu`: what the learner will see of an FMU.

use clap::Args;
use std::path::PathBuf;

/// Options of `trainer inspect`.
#[derive(Args)]
pub struct InspectArgs {
    /// The FMU.
    pub fmu: PathBuf,
    /// fmu-env binding TOML (default: the FMU's own or the default rules).
    #[arg(long)]
    pub binding: Option<PathBuf>,
}

/// Prints `fmu_env::inspect`'s text; its problem, if any, is the error (printed after it).
pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    let inspection = fmu_env::inspect(&args.fmu, args.binding.as_deref())?;
    print!("{}", inspection.text);
    match inspection.problem {
        Some(problem) => Err(problem.into()),
        None => Ok(()),
    }
}
