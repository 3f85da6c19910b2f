//! Hostile files and arguments: each failure has its own error and code; nothing panics.

mod support;

use std::collections::BTreeSet;

use policy_runtime::format::{
    CHECKSUM, HEADER_LEN, MAX_FILE_LEN, MAX_HEADER_LEN, MAX_LAYERS, MAX_NAME_LEN, MAX_WIDTH,
};
use policy_runtime::{ActError, EncodeError, LoadError, Policy};
use proptest::prelude::*;
use support::golden_def;

fn golden_bytes() -> Vec<u8> {
    golden_def().encode().unwrap()
}

/// Rewrites the trailing CRC-32 so that the check under test is reached.
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    let body = bytes.len() - 4;
    let crc = CHECKSUM.checksum(&bytes[..body]);
    bytes[body..].copy_from_slice(&crc.to_le_bytes());
    bytes
}

fn put_u32(bytes: &mut [u8], offset: usize, value: u32) {
    bytes[offset..offset + 4].copy_from_slice(&value.to_le_bytes());
}

fn load_error(bytes: &[u8]) -> LoadError {
    Policy::parse(bytes).expect_err("a hostile file must be rejected")
}

/// Byte offset of the first weight of layer 0 in the golden file (7-33-20-3, normalised).
fn first_weight_offset() -> usize {
    let (layers, observations, actions) = (3, 7, 3);
    HEADER_LEN + 4 * (layers + 1) + 4 * layers + 8 * actions + 8 * observations
}

/// One hostile file per error, each built from the valid golden file.
fn hostile_files() -> Vec<(&'static str, Vec<u8>)> {
    let good = golden_bytes();
    let mut files = Vec::new();
    files.push(("truncated", good[..good.len() - 1].to_vec()));
    let mut bad = good.clone();
    bad[0] = b'X';
    files.push(("wrong magic", bad));
    let mut bad = good.clone();
    bad[4] = 2;
    files.push(("wrong version", bad));
    let mut bad = good.clone();
    bad[first_weight_offset()] ^= 0x40;
    files.push(("flipped weight bit", bad));
    let mut bad = good.clone();
    bad[6] |= 0x80;
    files.push(("unknown flag", bad));
    let mut bad = good.clone();
    put_u32(&mut bad, 8, 1_000_000);
    files.push(("absurd layer count", bad));
    let mut bad = good.clone();
    put_u32(&mut bad, HEADER_LEN + 4, u32::MAX);
    files.push(("absurd layer width", bad));
    let mut bad = good.clone();
    put_u32(&mut bad, HEADER_LEN + 16, 77);
    files.push(("unknown activation", reseal(bad)));
    let mut bad = good.clone();
    bad[first_weight_offset()..][..4].copy_from_slice(&f32::NAN.to_le_bytes());
    files.push(("NaN weight", reseal(bad)));
    let mut bad = good.clone();
    let std_offset = first_weight_offset() - 4 * 7;
    bad[std_offset..][..4].copy_from_slice(&0.0f32.to_le_bytes());
    files.push(("zero std", reseal(bad)));
    let mut bad = good.clone();
    let low_offset = HEADER_LEN + 4 * 4 + 4 * 3;
    bad[low_offset..][..4].copy_from_slice(&5.0f32.to_le_bytes());
    files.push(("low above high", reseal(bad)));
    let mut bad = good.clone();
    let name_offset = good.len() - 4 - "brake".len();
    bad[name_offset] = 0xff;
    files.push(("name not UTF-8", reseal(bad)));
    let mut bad = good.clone();
    bad.push(0);
    files.push(("trailing byte", bad));
    files
}

/// Each hostile file's name and the error its load gives (printed with its code).
fn hostile_errors() -> Vec<(&'static str, LoadError)> {
    let errors: Vec<(&str, LoadError)> = hostile_files()
        .into_iter()
        .map(|(what, f)| (what, load_error(&f)))
        .collect();
    for (what, error) in &errors {
        println!("{what:>20}: code {:2}: {error}", error.code());
    }
    errors
}

#[test]
fn each_hostile_file_gets_its_own_error_and_code() {
    let errors = hostile_errors();
    let expect = |what: &str| errors.iter().find(|(w, _)| *w == what).unwrap().1;
    assert!(matches!(expect("truncated"), LoadError::Truncated { .. }));
    assert!(matches!(expect("wrong magic"), LoadError::BadMagic { found } if &found == b"XPOL"));
    assert_eq!(
        expect("wrong version"),
        LoadError::UnsupportedVersion {
            found: 2,
            supported: 1
        }
    );
    assert!(matches!(
        expect("flipped weight bit"),
        LoadError::ChecksumMismatch { .. }
    ));
    assert_eq!(
        expect("unknown flag"),
        LoadError::UnknownFlags { flags: 0x0083 }
    );
    assert!(matches!(
        expect("absurd layer count"),
        LoadError::BadLayerCount {
            count: 1_000_000,
            ..
        }
    ));
    assert!(matches!(
        expect("absurd layer width"),
        LoadError::BadLayerWidth {
            index: 1,
            width: u32::MAX,
            ..
        }
    ));
    assert_eq!(
        expect("unknown activation"),
        LoadError::UnknownActivation { layer: 0, code: 77 }
    );
    assert_eq!(
        expect("NaN weight"),
        LoadError::NonFiniteParameter { layer: 0, index: 0 }
    );
    assert_eq!(expect("zero std"), LoadError::BadNormalisation { index: 0 });
    assert_eq!(
        expect("low above high"),
        LoadError::BadActionRange { index: 0 }
    );
    assert_eq!(expect("name not UTF-8"), LoadError::BadName { index: 9 });
    assert_eq!(
        expect("trailing byte"),
        LoadError::TrailingBytes { extra: 1 }
    );
    let codes: BTreeSet<u32> = errors.iter().map(|(_, e)| e.code()).collect();
    assert_eq!(codes.len(), errors.len(), "error codes must be distinct");
}

#[test]
fn every_strict_prefix_is_truncated() {
    let good = golden_bytes();
    for len in 0..good.len() {
        assert!(
            matches!(load_error(&good[..len]), LoadError::Truncated { .. }),
            "prefix of {len} bytes"
        );
    }
}

#[test]
fn encoder_refuses_what_the_reader_would_refuse() {
    let mut def = golden_def();
    def.layers[1].weights[3] = f32::INFINITY;
    assert_eq!(
        def.encode(),
        Err(EncodeError::Invalid(LoadError::NonFiniteParameter {
            layer: 1,
            index: 3
        }))
    );
    let mut def = golden_def();
    def.layers[1].bias.pop();
    assert!(matches!(
        def.encode(),
        Err(EncodeError::Length {
            expected: 20,
            found: 19,
            ..
        })
    ));
    let mut def = golden_def();
    def.layers.clear();
    assert_eq!(def.encode(), Err(EncodeError::NoLayers));
    let wide = support::mlp(1, &[2, 2000, 1], vec![-1.0], vec![1.0]);
    assert!(matches!(
        wide.encode(),
        Err(EncodeError::Invalid(LoadError::BadLayerWidth {
            width: 2000,
            ..
        }))
    ));
}

#[test]
fn act_rejects_wrong_lengths_and_non_finite_observations() {
    let bytes = golden_bytes();
    let policy = Policy::parse(&bytes).unwrap();
    let mut action = [0.0; 3];
    assert_eq!(
        policy.act(&[0.0; 6], &mut action),
        Err(ActError::ObservationLength {
            expected: 7,
            found: 6
        })
    );
    assert_eq!(
        policy.act(&[0.0; 7], &mut [0.0; 4]),
        Err(ActError::ActionLength {
            expected: 3,
            found: 4
        })
    );
    let mut observation = [0.0; 7];
    observation[5] = f32::NAN;
    assert_eq!(
        policy.act(&observation, &mut action),
        Err(ActError::NonFiniteObservation { index: 5 })
    );
    let codes: BTreeSet<u32> = [
        ActError::ObservationLength {
            expected: 0,
            found: 0,
        },
        ActError::ActionLength {
            expected: 0,
            found: 0,
        },
        ActError::NonFiniteObservation { index: 0 },
        ActError::NonFiniteAction { index: 0 },
        ActError::Overflow { stage: 0, index: 0 },
    ]
    .iter()
    .map(ActError::code)
    .collect();
    assert_eq!(codes.len(), 5);
}

fn linear(inputs: usize, outputs: usize, weights: Vec<f32>) -> policy_runtime::LayerDef {
    policy_runtime::LayerDef {
        inputs,
        outputs,
        bias: vec![0.0; outputs],
        weights,
        activation: policy_runtime::Activation::Identity,
    }
}

/// A policy of `layers` with actions in `[-range, range]`, without names or normalisation.
fn network(layers: Vec<policy_runtime::LayerDef>, range: f32) -> Vec<u8> {
    let actions = layers.last().unwrap().outputs;
    policy_runtime::PolicyDef {
        layers,
        action_low: vec![-range; actions],
        action_high: vec![range; actions],
        normalisation: None,
        names: None,
    }
    .encode()
    .unwrap()
}

#[test]
fn overflow_anywhere_inside_the_network_is_an_error() {
    let mut action = [0.0];
    // Layer 1 sends x to [+inf, -inf] (stage 1); so layer 2 would add them: inf + -inf = NaN.
    let bytes = network(
        vec![
            linear(1, 2, vec![3.0e38, -3.0e38]),
            linear(2, 1, vec![1.0, 1.0]),
        ],
        5.0,
    );
    let policy = Policy::parse(&bytes).unwrap();
    assert_eq!(
        policy.act(&[10.0], &mut action),
        Err(ActError::Overflow { stage: 1, index: 0 })
    );
    policy.act(&[1.0e-30], &mut action).unwrap();
    assert_eq!(action, [0.0]);
    // The golden actor (ReLU hidden layers, which map NaN to 0): every observation f32::MAX
    // overflows its normalisation (stage 0); values that normalise finitely overflow layer 1.
    let bytes = golden_bytes();
    let golden = Policy::parse(&bytes).unwrap();
    let mut actions = [0.0; 3];
    assert_eq!(
        golden.act(&[f32::MAX; 7], &mut actions),
        Err(ActError::Overflow { stage: 0, index: 0 })
    );
    let mut unnormalised = golden_def();
    unnormalised.normalisation = None;
    let bytes = unnormalised.encode().unwrap();
    let unnormalised = Policy::parse(&bytes).unwrap();
    assert!(matches!(
        unnormalised.act(&[f32::MAX; 7], &mut actions),
        Err(ActError::Overflow { stage: 1, .. })
    ));
    // Growing finite observations: an action in range or `Overflow`, never `NonFiniteAction`
    // (a tanh head cannot overflow the action map).
    for scale in (20..=38).map(|e| 10.0f32.powi(e)).chain([f32::MAX]) {
        let observation: Vec<f32> = (0..7).map(|i| scale * ((i as f32 - 3.0) / 3.0)).collect();
        match unnormalised.act(&observation, &mut actions) {
            Ok(()) => assert!(actions
                .iter()
                .zip(unnormalised.action_ranges())
                .all(|(a, (low, high))| low <= *a && *a <= high)),
            Err(ActError::Overflow { .. }) => {}
            Err(other) => panic!("scale {scale:e}: {other}"),
        }
    }
}

#[test]
fn unbounded_heads_are_clamped_unless_the_action_map_overflows() {
    let mut action = [0.0];
    // An identity head is not bounded by tanh: the clamp keeps it inside the FMU input range.
    let bytes = network(vec![linear(1, 1, vec![1.0])], 5.0);
    let policy = Policy::parse(&bytes).unwrap();
    for (observation, expected) in [(100.0, 5.0), (-100.0, -5.0), (0.5, 2.5)] {
        policy.act(&[observation], &mut action).unwrap();
        assert_eq!(
            action,
            [expected],
            "identity head, observation {observation}"
        );
    }
    // A finite head value times a half-range near f32::MAX overflows the map itself.
    let bytes = network(vec![linear(1, 1, vec![1.0])], 3.0e38);
    let policy = Policy::parse(&bytes).unwrap();
    assert_eq!(
        policy.act(&[10.0], &mut action),
        Err(ActError::NonFiniteAction { index: 0 })
    );
}

#[test]
fn a_name_with_a_nul_byte_is_refused() {
    let mut def = golden_def();
    def.names.as_mut().unwrap().actions[1] = "thr\0st".into();
    assert_eq!(
        def.encode(),
        Err(EncodeError::Invalid(LoadError::BadName { index: 8 }))
    );
}

#[test]
fn max_len_bounds_the_file_from_its_header() {
    let bytes = golden_bytes();
    let names: usize = golden_def()
        .names
        .map(|n| {
            n.observations
                .iter()
                .chain(&n.actions)
                .map(String::len)
                .sum()
        })
        .unwrap();
    // With names the bound assumes every name is 65535 bytes long.
    let bound = Policy::max_len(&bytes[..MAX_HEADER_LEN]).unwrap();
    assert_eq!(bound, bytes.len() - names + 10 * 65535);
    let mut unnamed = golden_def();
    unnamed.names = None;
    let unnamed = unnamed.encode().unwrap();
    assert_eq!(Policy::max_len(&unnamed).unwrap(), unnamed.len());
    assert!(matches!(
        Policy::max_len(&bytes[..HEADER_LEN + 4]),
        Err(LoadError::Truncated { .. })
    ));
    assert!(matches!(
        Policy::max_len(&[0; MAX_HEADER_LEN]),
        Err(LoadError::BadMagic { .. })
    ));
}

#[test]
fn the_largest_legal_policy_is_max_file_len_bytes() {
    let widths = [MAX_WIDTH; MAX_LAYERS + 1];
    let mut def = support::mlp(1, &widths, vec![-1.0; MAX_WIDTH], vec![1.0; MAX_WIDTH]);
    def.normalisation = Some(policy_runtime::NormalisationDef {
        mean: vec![0.0; MAX_WIDTH],
        std: vec![1.0; MAX_WIDTH],
    });
    let name = "n".repeat(MAX_NAME_LEN);
    def.names = Some(policy_runtime::NamesDef {
        observations: vec![name.clone(); MAX_WIDTH],
        actions: vec![name; MAX_WIDTH],
    });
    let bytes = def.encode().unwrap();
    assert_eq!(bytes.len(), MAX_FILE_LEN);
    assert_eq!(Policy::max_len(&bytes).unwrap(), MAX_FILE_LEN);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = Policy::parse(&bytes);
    }

    #[test]
    fn random_bytes_behind_a_valid_header_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..600)) {
        let mut bytes = golden_bytes()[..HEADER_LEN].to_vec();
        bytes.extend(tail);
        prop_assert!(Policy::parse(&bytes).is_err());
    }

    #[test]
    fn any_corrupted_byte_is_rejected(index in 0usize..4224, xor in 1u8..=255) {
        let mut bytes = golden_bytes();
        let index = index % bytes.len();
        bytes[index] ^= xor;
        prop_assert!(Policy::parse(&bytes).is_err());
    }
}
