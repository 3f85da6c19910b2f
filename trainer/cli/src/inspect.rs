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

/// Prints `fmu_env::inspect`.
pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    print!("{}", fmu_env::inspect(&args.fmu, args.binding.as_deref())?);
    Ok(())
}
