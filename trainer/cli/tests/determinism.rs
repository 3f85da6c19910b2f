//! Same seed, same bits: whole training states (networks, Adam moments, temperature, replay
//! buffer, RNG) compared byte for byte, on the real Pendulum FMU.

mod common;
use common::{checkpoint, fit, fit_failure, scratch, SHORT_RUN};
use std::path::Path;

/// A short run past warm-up with `seed` and `extra` flags: 300 random steps, then 300 steps with
/// one Table 1 update each.
fn short(run_dir: &Path, seed: &str, extra: &[&str]) {
    let steps = ["--total-steps", "600", "--seed", seed];
    fit(run_dir, &[SHORT_RUN, &steps, extra].concat());
}

#[test]
fn same_seed_gives_the_same_bits_and_another_seed_does_not() {
    let dir = scratch();
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    short(&a, "7", &[]);
    short(&b, "7", &[]);
    assert!(
        checkpoint(&a) == checkpoint(&b),
        "two runs with seed 7 differ"
    );
    short(&c, "8", &[]);
    assert!(
        checkpoint(&a) != checkpoint(&c),
        "seeds 7 and 8 gave the same run"
    );
}

#[test]
fn threads_auto_is_the_default_measured_each_session_and_changes_no_bit() {
    let dir = scratch();
    let (auto, one) = (dir.path().join("auto"), dir.path().join("one"));
    let logged = ["--log-interval", "1"];
    let output = fit(
        &auto,
        &[SHORT_RUN, &["--total-steps", "600", "--seed", "7"], &logged].concat(),
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("learner threads: ") && stderr.contains("(threads = auto"),
        "the choice is reported: {stderr}"
    );
    let config = std::fs::read_to_string(auto.join("config.toml")).unwrap();
    assert!(config.contains("threads = \"auto\""), "{config}");
    short(&one, "7", &["--threads", "1", "--log-interval", "1"]);
    let logs = |dir: &Path| std::fs::read_to_string(dir.join("losses.csv")).unwrap();
    assert_eq!(
        logs(&auto),
        logs(&one),
        "auto and 1 thread gave different losses"
    );
    // the count may change on --resume (it changes no bit)
    let output = fit(
        &one,
        &["--resume", "--total-steps", "650", "--threads", "2"],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("learner threads: 2 (threads = 2)"),
        "{stderr}"
    );
    for wrong in ["0", "257"] {
        let stderr = fit_failure(&dir.path().join("wrong"), &["--threads", wrong]);
        assert!(
            stderr.contains("threads must be \"auto\" or a count from 1 to 256"),
            "{stderr}"
        );
    }
    let stderr = fit_failure(&dir.path().join("wrong"), &["--threads", "many"]);
    assert!(
        stderr.contains("threads must be \"auto\" or a count"),
        "{stderr}"
    );
}

#[test]
fn thread_count_does_not_change_the_bits() {
    let dir = scratch();
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    short(&one, "7", &["--threads", "1", "--log-interval", "1"]);
    short(&two, "7", &["--threads", "2", "--log-interval", "1"]);
    // the checkpoint records the thread count, so compare every update's losses (logged with
    // round-trip precision) and every episode's return
    let strip = |dir: &Path| {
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
