//! Environment throughput through the fmi crate, and the cost of reset vs re-instantiation.
//!
//! cargo run --release -p fmu-env --example bench -- [FMU] [STEPS_PER_INSTANCE] [INSTANCES...]
//!
//! FMU defaults to target/fmu/hopper.fmu, or target/fmu/pendulum.fmu while the Hopper is not
//! built (the output says which); INSTANCES default to 1 2 4. Prints markdown tables; ratios are
//! against anchors measured in the same run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use fmu_env::{Binding, EnvError, FmuEnv, ResetMode, VecEnv};

const RESETS: usize = 200;

/// A deterministic action for instance `i` at step `k`, in [-1, 1].
fn action(i: usize, k: usize, dims: usize) -> Vec<f32> {
    (0..dims)
        .map(|d| (((i * 7919 + k * 104_729 + d * 31) % 2001) as f32 / 1000.0) - 1.0)
        .collect()
}

/// Steps/s of one FmuEnv called directly on this thread: the anchor.
fn direct_steps_per_second(fmu: &Path, steps: usize) -> Result<f64, EnvError> {
    let mut env = FmuEnv::load(fmu, None)?;
    let dims = env.spec().action_names.len();
    let mut seed = 0;
    env.reset(seed)?;
    let start = Instant::now();
    for k in 0..steps {
        let step = env.step(&action(0, k, dims))?;
        if step.terminated || step.truncated {
            seed += 1;
            env.reset(seed)?;
        }
    }
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

/// Total env steps/s of a VecEnv of `n` instances (resets of finished episodes included).
fn vec_steps_per_second(fmu: &Path, n: usize, steps: usize) -> Result<f64, EnvError> {
    let mut env = VecEnv::new(fmu, None, n)?;
    let dims = env.spec().action_names.len();
    let mut seeds: Vec<u64> = (0..n as u64).collect();
    env.reset(&seeds)?;
    let start = Instant::now();
    for k in 0..steps {
        let actions: Vec<Vec<f32>> = (0..n).map(|i| action(i, k, dims)).collect();
        for (i, step) in env.step(&actions)?.iter().enumerate() {
            if step.terminated || step.truncated {
                seeds[i] += n as u64;
                env.reset_at(i, seeds[i])?;
            }
        }
    }
    Ok((n * steps) as f64 / start.elapsed().as_secs_f64())
}

/// Mean microseconds of `reset` after a few steps, with the given reset mode.
fn reset_micros(fmu: &Path, mode: ResetMode) -> Result<f64, EnvError> {
    // The binding `load(fmu, None)` picks (the FMU's own, or defaults), with only `reset` changed.
    let binding = Binding {
        reset: Some(mode),
        ..FmuEnv::load(fmu, None)?.binding().clone()
    };
    let mut env = FmuEnv::load(fmu, Some(&binding))?;
    let dims = env.spec().action_names.len();
    env.reset(0)?;
    let mut total = 0.0;
    for r in 0..RESETS {
        for k in 0..5 {
            let step = env.step(&action(0, k, dims))?;
            if step.terminated || step.truncated {
                break;
            }
        }
        let start = Instant::now();
        env.reset(r as u64)?;
        total += start.elapsed().as_secs_f64();
    }
    let stats = env.stats();
    if mode == ResetMode::Fmi && stats.refused_resets > 0 {
        println!(
            "note: the FMU refused fmi reset {} times",
            stats.refused_resets
        );
    }
    Ok(total / RESETS as f64 * 1e6)
}

/// Mean microseconds of a full `FmuEnv::load` (extract, parse, dlopen, instantiate) + reset.
fn load_micros(fmu: &Path) -> Result<f64, EnvError> {
    let loads = RESETS / 10;
    let start = Instant::now();
    for r in 0..loads {
        FmuEnv::load(fmu, None)?.reset(r as u64)?;
    }
    Ok(start.elapsed().as_secs_f64() / loads as f64 * 1e6)
}

fn main() -> Result<(), EnvError> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let fmu = match args.first() {
        Some(path) => PathBuf::from(path),
        None => {
            let hopper = workspace.join("target/fmu/hopper.fmu");
            if hopper.is_file() {
                hopper
            } else {
                println!("hopper.fmu is not built yet: benchmarking pendulum.fmu instead\n");
                workspace.join("target/fmu/pendulum.fmu")
            }
        }
    };
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let mut instances: Vec<usize> = args.iter().skip(2).filter_map(|s| s.parse().ok()).collect();
    if instances.is_empty() {
        instances = vec![1, 2, 4];
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "FMU: {}  ({steps} steps per instance, {cores} CPU cores)\n",
        fmu.display()
    );

    let anchor = direct_steps_per_second(&fmu, steps)?;
    println!("| instances | env steps/s (total) | per instance | vs direct FmuEnv |");
    println!("|---|---|---|---|");
    println!("| FmuEnv, direct (anchor) | {anchor:.0} | {anchor:.0} | 1.00 |");
    for n in instances {
        let total = vec_steps_per_second(&fmu, n, steps)?;
        println!(
            "| VecEnv {n} | {total:.0} | {:.0} | {:.2} |",
            total / n as f64,
            total / anchor
        );
    }

    let fmi = reset_micros(&fmu, ResetMode::Fmi)?;
    let fresh = reset_micros(&fmu, ResetMode::Reinstantiate)?;
    let load = load_micros(&fmu)?;
    println!("\n| reset path | µs per reset | vs fmi reset |");
    println!("|---|---|---|");
    println!("| fmi2Reset / fmi3Reset (anchor) | {fmi:.1} | 1.00 |");
    println!(
        "| free + re-instantiate | {fresh:.1} | {:.2} |",
        fresh / fmi
    );
    println!(
        "| full load (extract + dlopen + instantiate) | {load:.1} | {:.2} |",
        load / fmi
    );
    Ok(())
}
