//! Any bytes: `Policy::parse` returns (never panics, never reads out of bounds); a file it
//! accepts acts without panicking, keeps actions in range, and re-encodes to the same bytes.
//! (`cfg(fuzzing)` builds of the runtime skip the CRC check, so mutations reach everything.)
#![no_main]

use libfuzzer_sys::fuzz_target;
use policy_runtime::{ActError, Policy, PolicyDef};

fuzz_target!(|bytes: &[u8]| {
    let Ok(policy) = Policy::parse(bytes) else {
        return;
    };
    let observation: Vec<f32> = (0..policy.observation_size()).map(|i| bytes[i % bytes.len()] as f32 - 128.0).collect();
    let mut action = vec![0.0; policy.action_size()];
    match policy.act(&observation, &mut action) {
        Ok(()) => {
            for (a, (low, high)) in action.iter().zip(policy.action_ranges()) {
                assert!(low <= *a && *a <= high, "{a} outside [{low}, {high}]");
            }
        }
        Err(ActError::Overflow { .. } | ActError::NonFiniteAction { .. }) => {} // extreme weights overflowed
        Err(error) => panic!("lengths match and observations are finite, yet {error}"),
    }
    let encoded = PolicyDef::from_policy(&policy).encode().expect("a parsed policy encodes");
    // Equal up to the checksum, which fuzzing builds do not verify.
    let body = bytes.len() - 4;
    assert_eq!(encoded[..body], bytes[..body], "parse -> encode is not the identity");
});
