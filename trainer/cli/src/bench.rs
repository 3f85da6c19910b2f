//! `trainer bench`: update throughput of the learner (and, with an FMU, environment steps/s).

use clap::Args;
use sac::bench::update_throughput;
use sac::Config;

/// Options of `trainer bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Time this many SAC updates (Table 1 settings) on random data.
    #[arg(long, default_value_t = 500)]
    updates: usize,
    /// Observation dimension of the random data (Hopper: 15).
    #[arg(long, default_value_t = 15)]
    obs_dim: usize,
    /// Action dimension of the random data (Hopper: 3).
    #[arg(long, default_value_t = 3)]
    action_dim: usize,
    /// Thread counts to try for the matrix products.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
}

/// Runs the benchmark and prints its table.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    println!("| threads | kernel | updates/s | MFLOP/update | update GFLOP/s | sgemm GFLOP/s (kernel) | update/sgemm | sgemm GFLOP/s (gemm crate) |");
    println!("|---|---|---|---|---|---|---|---|");
    for &threads in &args.threads {
        let config = Config {
            threads,
            ..Config::default()
        };
        let t = update_throughput(&config, args.obs_dim, args.action_dim, args.updates);
        println!(
            "| {threads} | {:?} | {:.1} | {:.0} | {:.1} | {:.1} | {:.2} | {:.1} |",
            t.kernel,
            t.updates_per_s,
            t.flops_per_update / 1e6,
            t.update_gflops,
            t.sgemm_gflops,
            t.update_gflops / t.sgemm_gflops,
            t.gemm_crate_gflops
        );
    }
    Ok(())
}
