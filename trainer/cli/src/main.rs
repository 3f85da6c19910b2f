//! `trainer`: fit, export, inspect and benchmark SAC controllers for FMUs.

mod bench;
mod csv_log;
mod environment;
mod fit;
mod inspect;
mod plot;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "trainer", version, about = "Learns an embedded controller for an FMU with Soft Actor-Critic")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Trains SAC on an FMU; writes a run folder.
    Fit(fit::FitArgs),
    /// Shows the FMU's variables and how they bind to observations, actions and reward.
    Inspect(inspect::InspectArgs),
    /// Measures learner and environment throughput and prints a table.
    Bench(bench::BenchArgs),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Fit(args) => fit::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Bench(args) => bench::run(&args),
    }
}
