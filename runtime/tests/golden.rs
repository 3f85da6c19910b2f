//! Golden bit patterns: the committed policy file and actions pin down the format and the arithmetic.
//! `POLICY_BLESS=1 cargo test --release -p policy-runtime --test golden` rewrites them (add `-- --test-threads=1`; review the diff!).

mod support;

use policy_runtime::{Kernel, Policy, PolicyDef};
use support::{data_dir, from_hex_lines, golden_def, observations, to_hex_lines};

fn check_or_bless(name: &str, fresh: &[u8]) {
    let path = data_dir().join(name);
    if std::env::var_os("POLICY_BLESS").is_some() {
        std::fs::write(&path, fresh).unwrap();
    }
    let committed = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        committed == fresh,
        "{} differs from what the code produces now",
        path.display()
    );
}

fn golden_actions(policy: &Policy, cases: &[Vec<f32>]) -> Vec<Vec<f32>> {
    cases
        .iter()
        .map(|obs| {
            let mut action = vec![0.0; policy.action_size()];
            policy.act(obs, &mut action).unwrap();
            action
        })
        .collect()
}

#[test]
fn encoder_reproduces_the_committed_policy_file_byte_for_byte() {
    check_or_bless("golden.fpol", &golden_def().encode().unwrap());
}

#[test]
fn committed_policy_gives_the_committed_action_bits() {
    let cases = observations(7, 24, 0x0b5e_0001);
    check_or_bless("golden_observations.txt", to_hex_lines(&cases).as_bytes());
    let bytes = std::fs::read(data_dir().join("golden.fpol")).unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let actions = golden_actions(&policy, &cases);
    check_or_bless("golden_actions.txt", to_hex_lines(&actions).as_bytes());
    let committed =
        from_hex_lines(&std::fs::read_to_string(data_dir().join("golden_actions.txt")).unwrap());
    let bits = |v: &Vec<Vec<f32>>| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&committed), bits(&actions));
}

#[test]
fn every_kernel_gives_the_committed_bits_for_the_golden_and_hopper_actors() {
    let kernels: Vec<Kernel> = Kernel::available().collect();
    // The AVX and AVX-512 kernels are tested wherever the CPU has them (std's detection is the
    // referee).
    #[cfg(target_arch = "x86_64")]
    {
        assert_eq!(
            Kernel::avx().is_some(),
            std::is_x86_feature_detected!("avx")
        );
        assert_eq!(
            Kernel::avx512().is_some(),
            std::is_x86_feature_detected!("avx512f")
        );
        if Kernel::avx512().is_none() {
            eprintln!("the AVX-512 kernel not checked: this CPU has no AVX-512F");
        }
    }
    let committed =
        from_hex_lines(&std::fs::read_to_string(data_dir().join("golden_actions.txt")).unwrap());
    let bytes = std::fs::read(data_dir().join("golden.fpol")).unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let cases = observations(7, 24, 0x0b5e_0001);
    let hopper_bytes = support::hopper_def().encode().unwrap();
    let hopper = Policy::parse(&hopper_bytes).unwrap();
    let hopper_cases = observations(15, 64, 3);
    let act = |policy: &Policy, kernel: Kernel, obs: &[f32]| {
        let mut action = vec![0.0f32; policy.action_size()];
        policy.act_with(kernel, obs, &mut action).unwrap();
        action.iter().map(|a| a.to_bits()).collect::<Vec<u32>>()
    };
    for kernel in kernels {
        for (obs, expected) in cases.iter().zip(&committed) {
            let expected: Vec<u32> = expected.iter().map(|a| a.to_bits()).collect();
            assert_eq!(act(&policy, kernel, obs), expected, "{}", kernel.name());
        }
        // 15 inputs (a partial chunk), 256 (none), 3 outputs (a partial row block).
        for obs in &hopper_cases {
            assert_eq!(
                act(&hopper, kernel, obs),
                act(&hopper, Kernel::SCALAR, obs),
                "{} vs scalar on the Hopper-sized actor",
                kernel.name()
            );
        }
    }
}

#[test]
fn actions_lie_in_their_ranges_and_are_finite() {
    let bytes = golden_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    for action in golden_actions(&policy, &observations(7, 64, 7)) {
        for (a, (low, high)) in action.iter().zip(policy.action_ranges()) {
            assert!(
                a.is_finite() && low <= *a && *a <= high,
                "{a} outside [{low}, {high}]"
            );
        }
    }
}

#[test]
fn parse_then_from_policy_gives_back_the_definition_and_the_bytes() {
    let def = golden_def();
    let bytes = def.encode().unwrap();
    let back = PolicyDef::from_policy(&Policy::parse(&bytes).unwrap());
    assert_eq!(back, def);
    assert_eq!(back.encode().unwrap(), bytes);
}

#[test]
fn names_are_read_back_in_order() {
    let bytes = golden_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let observations: Vec<&str> = policy.observation_names().unwrap().collect();
    let actions: Vec<&str> = policy.action_names().unwrap().collect();
    assert_eq!(
        observations,
        ["obs_0", "obs_1", "obs_2", "obs_3", "obs_4", "obs_5", "obs_6"]
    );
    assert_eq!(actions, ["torque", "thrust", "brake"]);
    let mut unnamed = golden_def();
    unnamed.names = None;
    let bytes = unnamed.encode().unwrap();
    assert!(Policy::parse(&bytes).unwrap().observation_names().is_none());
}

#[test]
fn one_layer_policy_computes_the_documented_formula() {
    // a = mid + half * tanh(w·(x - mean)/std + b), the whole pipeline on numbers one can check by hand.
    let def = PolicyDef {
        layers: vec![policy_runtime::LayerDef {
            inputs: 2,
            outputs: 1,
            weights: vec![0.5, -0.25],
            bias: vec![0.125],
            activation: policy_runtime::Activation::Tanh,
        }],
        action_low: vec![1.0],
        action_high: vec![3.0],
        normalisation: Some(policy_runtime::NormalisationDef {
            mean: vec![1.0, -1.0],
            std: vec![2.0, 4.0],
        }),
        names: None,
    };
    let bytes = def.encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let mut action = [0.0];
    policy.act(&[3.0, 3.0], &mut action).unwrap();
    // x = [(3-1)/2, (3+1)/4] = [1, 1]; z = 0.5 - 0.25 + 0.125 = 0.375; a = 2 + 1 * tanh(z)
    assert_eq!(action[0], 2.0 + libm::tanhf(0.375));
}
