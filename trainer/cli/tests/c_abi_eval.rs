//! Episodes driven through the C ABI of policy-ffi (the functions of `ffi/include/policy_ffi.h`,
//! declared here as a C program sees them and linked from the policy-ffi library) give the same
//! returns, bit for bit, as `trainer eval`, which goes through the Rust API of policy-runtime.

mod common;
mod fixtures;

use common::{scratch, trainer};
use fixtures::{fmu, policy_bytes, write, HOPPER, PENDULUM};
use std::path::Path;

extern crate policy_ffi; // links the library that defines the functions below

/// An opaque `PolicyHandle *`.
#[repr(C)]
struct PolicyHandle {
    _private: [u8; 0],
}

const POLICY_OK: u32 = 0;

extern "C" {
    fn policy_load_file(path: *const std::ffi::c_char, out: *mut *mut PolicyHandle) -> u32;
    fn policy_free(handle: *mut PolicyHandle) -> u32;
    fn policy_observation_size(handle: *const PolicyHandle, size: *mut usize) -> u32;
    fn policy_action_size(handle: *const PolicyHandle, size: *mut usize) -> u32;
    fn policy_act(
        handle: *const PolicyHandle,
        observation: *const f32,
        observation_len: usize,
        action: *mut f32,
        action_len: usize,
    ) -> u32;
}

/// A policy loaded through the C ABI.
struct CPolicy(*mut PolicyHandle);

impl CPolicy {
    fn load(path: &Path) -> CPolicy {
        let path = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
        let mut handle = std::ptr::null_mut();
        // SAFETY: a NUL-terminated path and a writable handle pointer, as the header asks.
        assert_eq!(
            unsafe { policy_load_file(path.as_ptr(), &mut handle) },
            POLICY_OK
        );
        CPolicy(handle)
    }

    fn sizes(&self) -> (usize, usize) {
        let (mut observations, mut actions) = (0, 0);
        // SAFETY: a live handle and writable sizes.
        unsafe {
            assert_eq!(
                policy_observation_size(self.0, &mut observations),
                POLICY_OK
            );
            assert_eq!(policy_action_size(self.0, &mut actions), POLICY_OK);
        }
        (observations, actions)
    }

    fn act(&self, observation: &[f32], action: &mut [f32]) {
        // SAFETY: both buffers are as long as the lengths passed.
        let status = unsafe {
            policy_act(
                self.0,
                observation.as_ptr(),
                observation.len(),
                action.as_mut_ptr(),
                action.len(),
            )
        };
        assert_eq!(status, POLICY_OK);
    }
}

impl Drop for CPolicy {
    fn drop(&mut self) {
        // SAFETY: the handle came from policy_load_file and is freed once.
        assert_eq!(unsafe { policy_free(self.0) }, POLICY_OK);
    }
}

/// One episode as a C controller would run it: observation -> policy_act (FMU input values) ->
/// back to fmu-env's [-1, 1] convention -> step; returns (return, length).
fn c_episode(policy: &CPolicy, fmu_path: &Path, seed: u64, max_steps: usize) -> (f64, usize) {
    let mut env = fmu_env::FmuEnv::load(fmu_path, None).expect("load the FMU");
    let spec = env.spec().clone();
    let (observations, actions) = policy.sizes();
    assert_eq!(
        (observations, actions),
        (spec.observation_names.len(), spec.action_names.len())
    );
    let mut observation = env.reset(seed).unwrap();
    let (mut action, mut ret, mut length) = (vec![0.0f32; actions], 0.0f64, 0);
    while length < max_steps {
        policy.act(&observation, &mut action);
        let normalised: Vec<f32> = action
            .iter()
            .enumerate()
            .map(|(i, &u)| {
                (2.0 * (f64::from(u) - spec.action_low[i])
                    / (spec.action_high[i] - spec.action_low[i])
                    - 1.0) as f32
            })
            .collect();
        let step = env.step(&normalised).unwrap();
        ret += step.reward;
        length += 1;
        observation = step.observation;
        if step.terminated || step.truncated {
            break;
        }
    }
    (ret, length)
}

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
