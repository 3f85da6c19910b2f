//! `trainer`: fit, export, inspect and benchmark SAC controllers for FMUs.

mod bench;
mod best;
mod csv_log;
mod curves;
mod environment;
mod eval;
mod export;
mod export_fmu;
mod fit;
mod inspect;
mod plot;
mod render;
mod run_dir;
mod selection;
mod settings;
mod shell;
mod sidecar;
mod stats;
mod stop_signal;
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
    /// Packages a policy file as an FMI 2.0 co-simulation controller FMU.
    ExportFmu(export_fmu::ExportFmuArgs),
    /// Measures learner and environment throughput and prints a table.
    Bench(bench::BenchArgs),
    /// Evaluates a policy file through policy-runtime over fixed-seed episodes.
    Eval(eval::EvalArgs),
    /// Draws one episode of a policy on the Hopper into an animated GIF.
    Render(render::RenderArgs),
    /// Runs `fit` over a grid of config values x seeds in parallel and compares the runs.
    Sweep(sweep::SweepArgs),
    /// Compares run folders: evaluations and running means at chosen steps, and a PNG of both.
    Curves(curves::CurvesArgs),
}

/// Runs the command; an error is printed once as `error: ` and its chain of causes (each cause
/// only where the message before it does not already say it), with exit status 1. A run stopped
/// by a signal exits with 128 + the signal's number.
fn main() -> std::process::ExitCode {
    let Err(error) = dispatch(Cli::parse().command) else {
        return std::process::ExitCode::SUCCESS;
    };
    if let Some(stop_signal::Stopped(stop)) = error.downcast_ref() {
        return std::process::ExitCode::from(stop.exit_code());
    }
    eprintln!("error: {}", error_chain(&error));
    std::process::ExitCode::FAILURE
}

/// The messages of `error` and its causes joined by ": ", leaving out a cause that the message
/// before it already contains.
fn error_chain(error: &anyhow::Error) -> String {
    let mut text = String::new();
    let mut previous = String::new();
    for cause in error.chain() {
        let message = cause.to_string();
        if !previous.contains(&message) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&message);
        }
        previous = message;
    }
    text
}

fn dispatch(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Fit(args) => fit::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Export(args) => export::run(&args),
        Command::ExportFmu(args) => export_fmu::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Curves(args) => curves::run(&args),
    }
}
