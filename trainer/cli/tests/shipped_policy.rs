//! The shipped Hopper controller (models/hopper/policies/hopper-sac.fpol) on a freshly built
//! hopper.fmu: solved (mean >= 2500 over the 10 fixed seeds), deterministic (two evaluations, same
//! bytes), equal to its committed golden returns, and the same through the C ABI.
//!
//! Regenerate the golden file after a deliberate change (new policy, changed physics):
//! `cargo run --release -p trainer -- eval models/hopper/policies/hopper-sac.fpol
//! target/fmu/hopper.fmu --json > models/hopper/policies/hopper-sac.golden.json`

mod c_policy;
mod common;
mod fixtures;

use c_policy::{c_episode, CPolicy};
use common::trainer;
use fixtures::fmu;
use std::path::PathBuf;

/// HopperBulletEnv-v0's reward threshold for "solved".
const SOLVED: f64 = 2500.0;

fn shipped(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/hopper/policies")
        .join(file)
}

/// `trainer eval` of the shipped policy over seeds 0-9, as the bytes it printed.
fn evaluate() -> Vec<u8> {
    let policy = shipped("hopper-sac.fpol");
    let hopper = fmu("hopper.fmu");
    let args = [
        "eval",
        policy.to_str().unwrap(),
        hopper.to_str().unwrap(),
        "--json",
    ];
    trainer(&args).stdout
}

fn returns(evaluation: &serde_json::Value) -> Vec<(u64, String, u64)> {
    evaluation["episodes"]
        .as_array()
        .expect("an episodes array")
        .iter()
        .map(|e| {
            // the JSON text of an f64 is its shortest round-trip form: equal text, equal bits
            let seed = e["seed"].as_u64().expect("a seed");
            (
                seed,
                e["return"].to_string(),
                e["length"].as_u64().expect("a length"),
            )
        })
        .collect()
}

#[test]
fn shipped_hopper_policy_is_solved_deterministic_and_golden() {
    let (first, second) = (evaluate(), evaluate());
    assert_eq!(first, second, "two evaluations printed different bytes");

    let measured: serde_json::Value = serde_json::from_slice(&first).unwrap();
    let mean = measured["mean"].as_f64().unwrap();
    let episodes = returns(&measured);
    let seeds: Vec<u64> = episodes.iter().map(|e| e.0).collect();
    assert_eq!(seeds, (0..10).collect::<Vec<_>>());
    assert!(
        mean >= SOLVED,
        "mean return {mean} < {SOLVED}: {episodes:?}"
    );

    let golden_text = std::fs::read(shipped("hopper-sac.golden.json")).unwrap();
    let golden: serde_json::Value = serde_json::from_slice(&golden_text).unwrap();
    assert_eq!(
        episodes,
        returns(&golden),
        "per-episode returns differ from the golden file (see this file's header to regenerate)"
    );

    let policy = CPolicy::load(&shipped("hopper-sac.fpol"));
    let (seed, ret, length) = &episodes[0];
    let (c_ret, c_length) = c_episode(&policy, &fmu("hopper.fmu"), *seed, 1000);
    assert_eq!(
        (serde_json::Value::from(c_ret).to_string(), c_length as u64),
        (ret.clone(), *length),
        "seed {seed} through the C ABI"
    );
}
