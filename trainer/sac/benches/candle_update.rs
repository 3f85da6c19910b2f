//! `cargo bench -p sac --features candle --bench candle_update [-- UPDATES]`: SAC updates per
//! second, Table 1 settings (obs 15, actions 3: Hopper), of this crate in every product mode the
//! machine runs and of the same update written with candle-nn, in one run.

use sac::bench::update_throughput;
use sac::{Config, Matmul};

fn main() {
    let updates = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(300);
    println!("SAC updates, Table 1 settings, obs 15, actions 3, {updates} timed updates:");
    println!("| implementation | updates/s | updates per CPU-s |");
    println!("|---|---|---|");
    for matmul in [Matmul::F32, Matmul::Bf16x3, Matmul::Bf16] {
        let config = Config {
            matmul,
            ..Config::default()
        };
        match update_throughput(&config, (15, 3), 1, updates) {
            Ok(t) => println!(
                "| sac, matmul = \"{matmul}\", 1 thread | {:.1} | {:.1} |",
                t.updates_per_s, t.updates_per_cpu_s
            ),
            Err(e) => println!("| sac, matmul = \"{matmul}\" | not run: {e} | - |"),
        }
    }
    match sac::candle_sac::update_throughput(15, 3, updates) {
        Ok((wall, cpu)) => {
            println!("| candle-nn 0.9 (its own thread count) | {wall:.1} | {cpu:.1} |")
        }
        Err(e) => println!("| candle-nn | failed: {e} | - |"),
    }
}
