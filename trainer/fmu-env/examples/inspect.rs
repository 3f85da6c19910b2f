//! What `trainer inspect` prints, without the CLI:
//! cargo run --release -p fmu-env --example inspect -- MODEL.fmu [BINDING.toml]

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let Some(fmu) = args.first() else {
        eprintln!("usage: inspect MODEL.fmu [BINDING.toml]");
        return ExitCode::FAILURE;
    };
    match fmu_env::inspect(fmu, args.get(1).map(PathBuf::as_path)) {
        Ok(inspection) => {
            print!("{}", inspection.text);
            match inspection.problem {
                Some(problem) => {
                    eprintln!("error: {problem}");
                    ExitCode::FAILURE
                }
                None => ExitCode::SUCCESS,
            }
        }
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}
