//! Memory over many resets, alone in its own test binary so no other test moves the resident size.

use fmi2_export::testing::TestInstance;
use fmi2_export::types::Fmi2Status;
use hopper::{vr, Hopper};

mod common;

use common::{started, DT};

fn resident_kib() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("Linux");
    let pages: u64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4
}

#[test]
fn ten_thousand_resets_do_not_grow_memory() {
    let mut h = started(41);
    let cycle = |h: &mut TestInstance<Hopper>, seed: i32| {
        assert_eq!(h.reset(), Fmi2Status::Ok);
        assert_eq!(h.initialize(&[(vr::SEED, seed)], &[]), Fmi2Status::Ok);
        for k in 0..3 {
            h.set_real(vr::COMMANDS, 0.5);
            assert_eq!(h.do_step(k as f64 * DT, DT), Fmi2Status::Ok);
        }
    };
    for seed in 0..1_000 {
        cycle(&mut h, seed);
    }
    let before = resident_kib();
    for seed in 0..10_000 {
        cycle(&mut h, seed);
    }
    let growth = resident_kib().saturating_sub(before);
    assert!(
        growth < 1024,
        "resident memory grew by {growth} KiB over 10,000 resets"
    );
}
