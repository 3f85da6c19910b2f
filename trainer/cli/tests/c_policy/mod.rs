//! A policy file driven through the C ABI of policy-ffi: the functions of
//! `ffi/include/policy_ffi.h`, declared here as a C program sees them and linked from the
//! policy-ffi library, and one episode run the way a C controller would run it.

#![allow(dead_code)] // each test file uses its own subset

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
pub struct CPolicy(*mut PolicyHandle);

impl CPolicy {
    pub fn load(path: &Path) -> CPolicy {
        let path = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
        let mut handle = std::ptr::null_mut();
        // SAFETY: a NUL-terminated path and a writable handle pointer, as the header asks.
        assert_eq!(
            unsafe { policy_load_file(path.as_ptr(), &mut handle) },
            POLICY_OK
        );
        CPolicy(handle)
    }

    pub fn sizes(&self) -> (usize, usize) {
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

    pub fn act(&self, observation: &[f32], action: &mut [f32]) {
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
/// step in FMU units; returns (return, length).
pub fn c_episode(policy: &CPolicy, fmu_path: &Path, seed: u64, max_steps: usize) -> (f64, usize) {
    let mut env = fmu_env::FmuEnv::load(fmu_path, None).expect("load the FMU");
    let spec = env.spec().clone();
    let (observations, actions) = policy.sizes();
    assert_eq!(
        (observations, actions),
        (spec.observation_names.len(), spec.action_names.len())
    );
    let mut action = vec![0.0f32; actions];
    episode(&mut env, seed, max_steps, |observation| {
        policy.act(observation, &mut action);
        action.clone()
    })
}

/// One episode of `env` from `reset(seed)` whose every step sets the FMU input values
/// `controller(observation)` (f32, as a policy computes them), as `trainer eval` sets
/// `policy_act`'s; returns (return, length).
pub fn episode(
    env: &mut fmu_env::FmuEnv,
    seed: u64,
    max_steps: usize,
    mut controller: impl FnMut(&[f32]) -> Vec<f32>,
) -> (f64, usize) {
    let mut observation = env.reset(seed).unwrap();
    let (mut ret, mut length) = (0.0f64, 0);
    while length < max_steps {
        let inputs: Vec<f64> = controller(&observation)
            .iter()
            .map(|&u| f64::from(u))
            .collect();
        let step = env.step_inputs(&inputs).unwrap();
        ret += step.reward;
        length += 1;
        observation = step.observation;
        if step.terminated || step.truncated {
            break;
        }
    }
    (ret, length)
}
