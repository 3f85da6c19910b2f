//! `trainer`: fit, export, inspect and benchmark SAC controllers for FMUs.

mod bench;
mod csv_log;
mod environment;
mod eval;
mod export;
mod fit;
mod inspect;
mod plot;
mod render;
mod sidecar;
mod sweep;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "trainer",
    version,
    about = "Learns an embedded controller for an FMU with Soft Actor-Critic"
)]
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
    /// Writes a run's deterministic policy as a policy-runtime file.
    Export(export::ExportArgs),
    /// Measures learner and environment throughput and prints a table.
    Bench(bench::BenchArgs),
    /// Evaluates a policy file through policy-runtime over fixed-seed episodes.
    Eval(eval::EvalArgs),
    /// Draws one episode of a policy on the Hopper into an animated GIF.
    Render(render::RenderArgs),
    /// Runs `fit` over a grid of config values x seeds in parallel and compares the runs.
    Sweep(sweep::SweepArgs),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Fit(args) => fit::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Sweep(args) => sweep::run(&args),
    }
}
