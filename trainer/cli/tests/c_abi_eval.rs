//! Episodes driven through the C ABI of policy-ffi give the same returns, bit for bit, as
//! `trainer eval`, which goes through the Rust API of policy-runtime.

mod c_policy;
mod common;
mod fixtures;

use c_policy::{c_episode, CPolicy};
use common::{scratch, trainer};
use fixtures::{fmu, policy_bytes, write, HOPPER, PENDULUM};
use std::path::Path;

/// `trainer eval --json` episodes as (return as JSON text, length).
fn rust_episodes(policy: &Path, fmu_path: &Path, seed: u64, episodes: u64) -> Vec<(String, u64)> {
    let args = [
        "eval",
        policy.to_str().unwrap(),
        fmu_path.to_str().unwrap(),
        "--json",
        "--seed",
        &seed.to_string(),
        "--episodes",
        &episodes.to_string(),
    ];
    let value: serde_json::Value = serde_json::from_slice(&trainer(&args).stdout).unwrap();
    value["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e["return"].to_string(), e["length"].as_u64().unwrap()))
        .collect()
}

#[test]
fn c_abi_episodes_match_trainer_eval_bit_for_bit() {
    let dir = scratch();
    for (name, shape, seed) in [("hopper.fmu", &HOPPER, 3), ("pendulum.fmu", &PENDULUM, 4)] {
        let fmu_path = fmu(name);
        let policy_path = write(
            dir.path(),
            &format!("{name}.policy"),
            &policy_bytes(shape, seed),
        );
        let policy = CPolicy::load(&policy_path);
        let expected = rust_episodes(&policy_path, &fmu_path, seed, 2);
        for (i, (ret, length)) in expected.iter().enumerate() {
            let (c_ret, c_length) = c_episode(&policy, &fmu_path, seed + i as u64, 1000);
            // the JSON text of an f64 is its shortest round-trip form: equal text, equal bits
            assert_eq!(
                (serde_json::Value::from(c_ret).to_string(), c_length as u64),
                (ret.clone(), *length),
                "{name} seed {}",
                seed + i as u64
            );
        }
    }
}
