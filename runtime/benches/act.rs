//! act() latency of the 15-256-256-3 Hopper actor, single sample, against candle's CPU forward
//! of the same weights in the same run: `cargo bench -p policy-runtime --bench act`.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;

use criterion::{criterion_main, Criterion};
use policy_runtime::Policy;
use support::candle_actor::CandleActor;

fn act_latency(c: &mut Criterion) {
    let def = support::hopper_def();
    let bytes = def.encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let candle = CandleActor::new(&def);
    let observation = support::observations(15, 5, 11).pop().unwrap();

    let mut group = c.benchmark_group("act_15-256-256-3");
    group.bench_function("policy-runtime", |b| {
        let mut action = [0.0f32; 3];
        b.iter(|| {
            policy.act(black_box(&observation), &mut action).unwrap();
            black_box(action)
        })
    });
    group.bench_function("candle-cpu", |b| {
        b.iter(|| black_box(candle.act(black_box(&observation))))
    });
    group.finish();
}

/// criterion's group, in a private module (its generated `pub fn` has no doc).
mod group {
    criterion::criterion_group!(benches, super::act_latency);
}
criterion_main!(group::benches);
