//! `trainer bench`: learner update throughput against this machine's sgemm, and with an FMU,
//! training steps/s (Table 1 settings) against Stable-Baselines3 on the same FMU in the same run.

use crate::environment::FmuEnvironment;
use anyhow::Context;
use clap::Args;
use rand::{Rng, SeedableRng};
use sac::bench::{process_cpu_seconds, update_throughput};
use sac::{Config, Environment, Matmul, Threads, Trainer};
use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

/// Options of `trainer bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Also measure training on this FMU (and SB3 on it, unless --no-sb3).
    pub fmu: Option<PathBuf>,
    /// Time this many SAC updates (Table 1 settings) on random data (0: skip).
    #[arg(long, default_value_t = 500)]
    updates: usize,
    /// Observation and action dimensions of the random data (Hopper: 15, 3).
    #[arg(long, num_args = 2, value_names = ["OBS", "ACT"], default_values_t = [15, 3])]
    dims: Vec<usize>,
    /// Thread counts to try for the matrix products.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Product modes to measure (those this machine cannot run are reported as such).
    #[arg(long, value_delimiter = ',', default_value = "f32,bf16x3,bf16")]
    matmul: Vec<Matmul>,
    /// Hidden widths of the update table's networks (two layers each; Table 1: 256).
    #[arg(long, value_delimiter = ',', default_value = "256")]
    widths: Vec<usize>,
    /// Minibatch sizes of the update table (Table 1: 256).
    #[arg(long, value_delimiter = ',', default_value = "256")]
    batches: Vec<usize>,
    /// Timed training steps on the FMU, after the warm-up.
    #[arg(long, default_value_t = 2000)]
    steps: u64,
    /// Untimed random-action steps before learning starts.
    #[arg(long, default_value_t = 1000)]
    warmup: u64,
    /// Skip the Stable-Baselines3 anchor.
    #[arg(long)]
    no_sb3: bool,
    /// Python interpreter with stable-baselines3, gymnasium and fmpy.
    #[arg(long, default_value = "python3")]
    python: String,
}

/// The SB3 anchor script, next to this crate.
const SB3_SCRIPT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/sb3_fmu.py");

/// Runs the benchmark and prints its tables.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    println!("CPU: {}", sac::matmul::cpu_description());
    if args.updates > 0 {
        updates_table(args);
    }
    if let Some(fmu) = &args.fmu {
        fmu_table(args, fmu)?;
    }
    Ok(())
}

fn updates_table(args: &BenchArgs) {
    let (obs_dim, action_dim) = (args.dims[0], args.dims[1]);
    println!("SAC updates, Table 1 settings but the width and batch, obs {obs_dim}, actions {action_dim}:");
    println!("(per CPU-s: per second of this process's CPU time, all threads; robust to a shared machine; bf16 GFLOP count the f32 product's operations)");
    println!("| matmul | width | batch | threads | kernel | updates/s | updates per CPU-s | MFLOP/update | update GFLOP per CPU-s | sgemm GFLOP per CPU-s (kernel) | update/sgemm | sgemm GFLOP per CPU-s (gemm crate) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let shapes = args
        .widths
        .iter()
        .flat_map(|&w| args.batches.iter().map(move |&b| (w, b)));
    for ((width, batch), &matmul) in shapes.flat_map(|s| args.matmul.iter().map(move |m| (s, m))) {
        for &threads in &args.threads {
            let config = Config {
                matmul,
                hidden: vec![width, width],
                batch_size: batch,
                ..Config::default()
            };
            let row = format!("| {matmul} | {width} | {batch} | {threads}");
            match update_throughput(&config, (obs_dim, action_dim), threads, args.updates) {
                Ok(t) => println!(
                    "{row} | {} | {:.1} | {:.1} | {:.0} | {:.1} | {:.1} | {:.2} | {:.1} |",
                    t.kernel,
                    t.updates_per_s,
                    t.updates_per_cpu_s,
                    t.flops_per_update / 1e6,
                    t.update_gflops,
                    t.sgemm_gflops,
                    t.update_gflops / t.sgemm_gflops,
                    t.gemm_crate_gflops
                ),
                Err(e) => println!("{row} | not run: {e} | - | - | - | - | - | - | - |"),
            }
        }
    }
    match sac::candle_sac::update_throughput(obs_dim, action_dim, args.updates) {
        Ok((wall, cpu)) => println!(
            "| candle-nn 0.9 (the same update; `cargo bench -p sac --features candle`) | 256 | 256 | its own | gemm crate | {wall:.1} | {cpu:.1} | - | - | - | - | - |"
        ),
        Err(e) => println!("| candle-nn | 256 | 256 | - | failed: {e} | - | - | - | - | - | - | - |"),
    }
}

/// Raw FMU steps/s with random actions, through the same environment the trainer uses.
fn env_steps_per_s(env: &mut FmuEnvironment, steps: u64) -> anyhow::Result<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let action_dim = env.spec().action_names.len();
    env.reset(0)?;
    let start = Instant::now();
    for i in 0..steps {
        let action: Vec<f32> = (0..action_dim)
            .map(|_| rng.random_range(-1.0..=1.0))
            .collect();
        env.start_step(&action)?;
        let outcome = env.finish_step()?;
        if outcome.terminated || outcome.truncated {
            env.reset(i + 1)?;
        }
    }
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

/// Training throughput of one implementation: steps per wall second and per CPU-second.
struct Rate {
    wall: f64,
    cpu: f64,
}

fn fmu_table(args: &BenchArgs, fmu: &PathBuf) -> anyhow::Result<()> {
    let mut env = FmuEnvironment::load(fmu, None)?;
    let raw = env_steps_per_s(&mut env, args.steps)?;
    let (obs_dim, action_dim) = (
        env.spec().observation_names.len(),
        env.spec().action_names.len(),
    );
    println!();
    println!(
        "Training on {} (obs {obs_dim}, actions {action_dim}), Table 1 settings, {} timed steps after {} warm-up steps:",
        fmu.display(),
        args.steps,
        args.warmup
    );
    println!("| implementation | threads | kernel | training steps/s | steps per CPU-s | FMU steps/s (random actions) | vs SB3 (wall) | vs SB3 (CPU) |");
    println!("|---|---|---|---|---|---|---|---|");
    for &threads in &args.threads {
        let sb3 = match args.no_sb3 {
            true => Err("skipped (--no-sb3)".to_string()),
            false => sb3(args, fmu, threads),
        };
        for &matmul in &args.matmul {
            let kernel = match matmul.kernel() {
                Ok(kernel) => kernel,
                Err(e) => {
                    println!(
                        "| sac, matmul = {matmul} | {threads} | not run: {e} | - | - | - | - | - |"
                    );
                    continue;
                }
            };
            let ours = train_rate(args, &mut env, threads, matmul, (obs_dim, action_dim))?;
            let (vs_wall, vs_cpu) = match &sb3 {
                Ok((rate, _)) => (
                    format!("{:.2}x", ours.wall / rate.wall),
                    format!("{:.2}x", ours.cpu / rate.cpu),
                ),
                Err(_) => ("-".into(), "-".into()),
            };
            println!(
                "| sac, matmul = {matmul} | {threads} | {kernel} | {:.1} | {:.1} | {raw:.0} | {vs_wall} | {vs_cpu} |",
                ours.wall, ours.cpu
            );
        }
        match &sb3 {
            Ok((rate, env_rate)) => println!(
                "| Stable-Baselines3 (FMPy + gymnasium) | {threads} | torch | {:.1} | {:.1} | {env_rate:.0} | 1.00x | 1.00x |",
                rate.wall, rate.cpu
            ),
            Err(reason) => println!("| Stable-Baselines3 | {threads} | not measured: {reason} | - | - | - | - | - |"),
        }
    }
    Ok(())
}

/// Our training steps/s on `env` after the warm-up, Table 1 settings.
fn train_rate(
    args: &BenchArgs,
    env: &mut FmuEnvironment,
    threads: usize,
    matmul: Matmul,
    (obs, act): (usize, usize),
) -> anyhow::Result<Rate> {
    let config = Config {
        threads: Threads::Count(threads),
        matmul,
        warmup_steps: args.warmup,
        total_steps: args.warmup + args.steps,
        eval_interval: 0,
        ..Config::default()
    };
    let mut trainer = Trainer::new(config, obs, act);
    let mut timed = None;
    while !trainer.finished() {
        if trainer.steps() == args.warmup && timed.is_none() {
            timed = Some((Instant::now(), process_cpu_seconds()));
        }
        if let Err(e) = trainer.step(env) {
            eprintln!("step {}: {e}", trainer.steps());
            trainer.abandon_episode();
        }
    }
    let (wall, cpu) = timed.context("no timed steps")?;
    let steps = args.steps as f64;
    Ok(Rate {
        wall: steps / wall.elapsed().as_secs_f64(),
        cpu: steps / (process_cpu_seconds() - cpu),
    })
}

/// (training rate, FMU steps/s) from the SB3 script with `threads` torch threads.
fn sb3(args: &BenchArgs, fmu: &PathBuf, threads: usize) -> Result<(Rate, f64), String> {
    let output = Command::new(&args.python)
        .arg(SB3_SCRIPT)
        .arg(fmu)
        .args([
            "--steps",
            &args.steps.to_string(),
            "--warmup",
            &args.warmup.to_string(),
        ])
        .args(["--threads", &threads.to_string()])
        .output()
        .map_err(|e| format!("{}: {e}", args.python))?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        return Err(stderr.lines().last().unwrap_or("failed").to_string());
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout.lines().last().ok_or("no output")?;
    let value: serde_json::Value =
        serde_json::from_str(line).map_err(|e| format!("{e}: {line}"))?;
    let field = |k: &str| value[k].as_f64().ok_or_else(|| format!("no {k} in {line}"));
    let rate = Rate {
        wall: field("train_steps_per_s")?,
        cpu: field("train_steps_per_cpu_s")?,
    };
    Ok((rate, field("env_steps_per_s")?))
}
