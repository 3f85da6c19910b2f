//! act() latency table, robust to a busy machine: the minimum and the median over 2000 batches
//! of 20 calls, for the runtime and candle's CPU forward of the same 15-256-256-3 actor, in the
//! same run: `cargo bench -p policy-runtime --bench act_table`.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::time::Instant;

use policy_runtime::Policy;
use support::candle_actor::CandleActor;

/// Per-call seconds of each batch, sorted.
fn batch_times(mut call: impl FnMut()) -> Vec<f64> {
    const BATCHES: usize = 2000;
    const CALLS: usize = 20;
    let mut times: Vec<f64> = (0..BATCHES)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..CALLS {
                call();
            }
            start.elapsed().as_secs_f64() / CALLS as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times
}

fn main() {
    let def = support::hopper_def();
    let bytes = def.encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let candle = CandleActor::new(&def);
    let observation = support::observations(15, 5, 11).pop().unwrap();
    let mut action = [0.0f32; 3];

    let runtime = batch_times(|| {
        policy.act(black_box(&observation), &mut action).unwrap();
        black_box(action);
    });
    let reference = batch_times(|| {
        black_box(candle.act(black_box(&observation)));
    });
    println!("act(), 15-256-256-3, one observation  |  min us | median us");
    for (name, times) in [
        ("policy-runtime", &runtime),
        ("candle-core CPU", &reference),
    ] {
        println!(
            "{name:<38} | {:7.2} | {:9.2}",
            times[0] * 1e6,
            times[times.len() / 2] * 1e6
        );
    }
    println!(
        "candle / runtime                       | {:7.2} | {:9.2}",
        reference[0] / runtime[0],
        reference[reference.len() / 2] / runtime[runtime.len() / 2]
    );
}
