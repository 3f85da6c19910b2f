//! Episodes driven through the C ABI of policy-ffi give the same returns, bit for bit, as
//! `trainer eval`, which goes through the Rust API of policy-runtime.

mod c_policy;
mod common;
mod fixtures;

use c_policy::{c_episode, CPolicy};
use common::scratch;
use fixtures::{episodes, eval_json, fmu, policy_bytes, write, HOPPER, PENDULUM};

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
        let extra = ["--seed", &seed.to_string(), "--episodes", "2"];
        let expected = eval_json(&policy_path, name, &extra);
        for (seed, ret, length) in episodes(&serde_json::from_str(&expected).unwrap()) {
            let (c_ret, c_length) = c_episode(&policy, &fmu_path, seed, 1000);
            // the JSON text of an f64 is its shortest round-trip form: equal text, equal bits
            assert_eq!(
                (serde_json::Value::from(c_ret).to_string(), c_length as u64),
                (ret, length),
                "{name} seed {seed}"
            );
        }
    }
}
