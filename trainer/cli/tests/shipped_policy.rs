//! The shipped Hopper controller (models/hopper/policies/hopper-sac.fpol) on a freshly built
//! hopper.fmu: solved (mean >= 2500 over the 10 fixed seeds), deterministic (two evaluations, same
//! bytes), equal to its committed golden returns on those seeds and on the first 20 test seeds
//! (1000-1019, models/hopper/policies/README.md), and the same through the C ABI.
//!
//! Regenerate the golden files after a deliberate change (new policy, changed physics):
//! `cargo run --release -p trainer -- eval models/hopper/policies/hopper-sac.fpol
//! target/fmu/hopper.fmu --json > models/hopper/policies/hopper-sac.golden.json` and the same with
//! `--episodes 20 --seed 1000` into `hopper-sac.golden-test.json`.

mod c_policy;
mod common;
mod fixtures;

use c_policy::{c_episode, CPolicy};
use fixtures::{episodes, eval_json, fmu, shipped};

/// HopperBulletEnv-v0's reward threshold for "solved".
const SOLVED: f64 = 2500.0;

/// `trainer eval` of the shipped policy over seeds 0-9, as the text it printed.
fn evaluate() -> String {
    eval_json(&shipped("hopper-sac.fpol"), "hopper.fmu", &[])
}

/// Asserts that `measured`'s episodes equal those of the golden file `file`, bit for bit.
fn assert_golden(measured: &serde_json::Value, file: &str) {
    let golden_text = std::fs::read(shipped(file)).unwrap();
    let golden: serde_json::Value = serde_json::from_slice(&golden_text).unwrap();
    assert_eq!(
        episodes(measured),
        episodes(&golden),
        "per-episode returns differ from {file} (see this file's header to regenerate)"
    );
}

#[test]
fn shipped_hopper_policy_is_solved_deterministic_and_golden() {
    let (first, second) = (evaluate(), evaluate());
    assert_eq!(first, second, "two evaluations printed different bytes");

    let measured: serde_json::Value = serde_json::from_str(&first).unwrap();
    let mean = measured["mean"].as_f64().unwrap();
    let returns = episodes(&measured);
    let seeds: Vec<u64> = returns.iter().map(|e| e.0).collect();
    assert_eq!(seeds, (0..10).collect::<Vec<_>>());
    assert!(mean >= SOLVED, "mean return {mean} < {SOLVED}: {returns:?}");

    assert_golden(&measured, "hopper-sac.golden.json");

    let policy = CPolicy::load(&shipped("hopper-sac.fpol"));
    let (seed, ret, length) = &returns[0];
    let (c_ret, c_length) = c_episode(&policy, &fmu("hopper.fmu"), *seed, 1000);
    assert_eq!(
        (serde_json::Value::from(c_ret).to_string(), c_length as u64),
        (ret.clone(), *length),
        "seed {seed} through the C ABI"
    );
}

#[test]
fn shipped_hopper_policy_is_golden_on_the_first_20_test_seeds() {
    let text = eval_json(
        &shipped("hopper-sac.fpol"),
        "hopper.fmu",
        &["--episodes", "20", "--seed", "1000"],
    );
    let measured: serde_json::Value = serde_json::from_str(&text).unwrap();
    let seeds: Vec<u64> = episodes(&measured).iter().map(|e| e.0).collect();
    assert_eq!(seeds, (1000..1020).collect::<Vec<_>>());
    assert_golden(&measured, "hopper-sac.golden-test.json");
}
