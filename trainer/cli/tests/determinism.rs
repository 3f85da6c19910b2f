//! Same seed, same bits: whole training states (networks, Adam moments, temperature, replay
//! buffer, RNG) compared byte for byte, on the real Pendulum FMU.

mod common;
use common::{checkpoint, fit, scratch};

/// Short but past warm-up: 300 random steps, then 300 steps with one Table 1 update each.
const SHORT: &[&str] = &[
    "--total-steps",
    "600",
    "--warmup-steps",
    "300",
    "--eval-interval",
    "0",
    "--seed",
    "7",
];

#[test]
fn same_seed_gives_the_same_bits_and_another_seed_does_not() {
    let dir = scratch();
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    fit(&a, SHORT);
    fit(&b, SHORT);
    assert!(
        checkpoint(&a) == checkpoint(&b),
        "two runs with seed 7 differ"
    );
    let other: Vec<&str> = SHORT
        .iter()
        .map(|s| if *s == "7" { "8" } else { s })
        .collect();
    fit(&c, &other);
    assert!(
        checkpoint(&a) != checkpoint(&c),
        "seeds 7 and 8 gave the same run"
    );
}

#[test]
fn thread_count_does_not_change_the_bits() {
    let dir = scratch();
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    fit(
        &one,
        &[SHORT, &["--threads", "1", "--log-interval", "1"]].concat(),
    );
    fit(
        &two,
        &[SHORT, &["--threads", "2", "--log-interval", "1"]].concat(),
    );
    // the checkpoint records the thread count, so compare every update's losses (logged with
    // round-trip precision) and every episode's return
    let strip = |dir: &std::path::Path| {
        let text = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
        (
            text,
            std::fs::read_to_string(dir.join("losses.csv")).unwrap(),
        )
    };
    assert_eq!(
        strip(&one),
        strip(&two),
        "1 and 2 threads gave different losses or returns"
    );
}
