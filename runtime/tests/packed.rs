//! A packed policy (`Policy::pack`, the columns kernel) gives `act`'s bits and errors, one
//! observation at a time and in batches, on every kernel: the golden file, the Hopper-sized
//! actor, random policies (every width from 1, tails of lanes and of 16-row blocks, every
//! activation) and observations with zeros of both signs.

mod support;

use policy_runtime::{ActError, Activation, Batch, BatchError, Kernel, Packed, Policy, PolicyDef};
use proptest::prelude::*;
use support::{data_dir, from_hex_lines, golden_def, hopper_def, mlp, observations};

/// `act` on the scalar kernel, as bits (or its error).
fn expected(policy: &Policy, obs: &[f32]) -> Result<Vec<u32>, ActError> {
    let mut action = vec![0.0f32; policy.action_size()];
    policy.act_with(Kernel::SCALAR, obs, &mut action)?;
    Ok(action.iter().map(|a| a.to_bits()).collect())
}

/// The packed policy's `act` on `kernel`, as bits (or its error).
fn packed_act(
    packed: &Packed,
    kernel: Kernel,
    obs: &[f32],
    size: usize,
) -> Result<Vec<u32>, ActError> {
    let mut action = vec![0.0f32; size];
    packed.act_with(kernel, obs, &mut action)?;
    Ok(action.iter().map(|a| a.to_bits()).collect())
}

/// Every kernel's packed `act` and `act_batch` against the scalar `act`, row by row.
fn check(policy: &Policy, rows: &[Vec<f32>]) {
    let mut buffer = vec![f32::NAN; policy.packed_len()];
    let packed = policy
        .pack(&mut buffer)
        .expect("a buffer of packed_len floats");
    let wanted: Vec<_> = rows.iter().map(|obs| expected(policy, obs)).collect();
    let (obs_size, act_size) = (policy.observation_size(), policy.action_size());
    for kernel in Kernel::available() {
        for (obs, wanted) in rows.iter().zip(&wanted) {
            assert_eq!(
                &packed_act(&packed, kernel, obs, act_size),
                wanted,
                "{}",
                kernel.name()
            );
        }
        let batch = Batch {
            rows: rows.len(),
            observation_stride: obs_size + 1,
            action_stride: act_size + 2,
        };
        let mut observations = vec![f32::NAN; rows.len() * batch.observation_stride];
        for (row, values) in rows.iter().enumerate() {
            observations[row * batch.observation_stride..][..obs_size].copy_from_slice(values);
        }
        let mut actions = vec![0.0f32; rows.len() * batch.action_stride];
        let result = packed.act_batch_with(kernel, &observations, &mut actions, batch);
        let first_error = wanted.iter().position(Result::is_err);
        let expected_result = first_error.map_or(Ok(()), |row| {
            Err(BatchError {
                row,
                error: *wanted[row].as_ref().unwrap_err(),
            })
        });
        assert_eq!(result, expected_result, "{}", kernel.name());
        for (row, action) in actions.chunks(batch.action_stride).enumerate() {
            if first_error.is_some_and(|first| row >= first) {
                break;
            }
            let bits: Vec<u32> = action[..act_size].iter().map(|a| a.to_bits()).collect();
            assert_eq!(
                &bits,
                wanted[row].as_ref().unwrap(),
                "{} row {row}",
                kernel.name()
            );
        }
    }
}

/// Observations with about half their values ±0 (as a ReLU layer's outputs are).
fn with_zeros(size: usize, count: usize, seed: u64) -> Vec<Vec<f32>> {
    let mut rows = observations(size, count, seed);
    for (r, row) in rows.iter_mut().enumerate() {
        for (i, v) in row.iter_mut().enumerate() {
            match (r * 31 + i * 17) % 4 {
                0 => *v = 0.0,
                1 => *v = -0.0,
                _ => {}
            }
        }
    }
    rows
}

#[test]
fn the_committed_golden_policy_gives_the_committed_bits_packed() {
    let bytes = std::fs::read(data_dir().join("golden.fpol")).unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let committed =
        from_hex_lines(&std::fs::read_to_string(data_dir().join("golden_actions.txt")).unwrap());
    let mut buffer = vec![0.0f32; policy.packed_len()];
    let packed = policy.pack(&mut buffer).unwrap();
    for kernel in Kernel::available() {
        for (obs, action) in observations(7, 24, 0x0b5e_0001).iter().zip(&committed) {
            let bits: Vec<u32> = action.iter().map(|a| a.to_bits()).collect();
            assert_eq!(
                packed_act(&packed, kernel, obs, 3),
                Ok(bits),
                "{}",
                kernel.name()
            );
        }
    }
    check(&policy, &with_zeros(7, 40, 1));
    let def = golden_def();
    assert_eq!(def.encode().unwrap(), bytes, "golden.fpol is golden_def()");
}

#[test]
fn the_hopper_sized_actor_packed() {
    let bytes = hopper_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    check(&policy, &observations(15, 64, 3));
    check(&policy, &with_zeros(15, 64, 4));
}

#[test]
fn errors_are_acts_packed() {
    let bytes = hopper_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let mut rows = observations(15, 20, 9);
    rows[17][0] = f32::MAX; // a pre-activation overflows, deeper in the network
    rows[13][4] = f32::NAN; // NonFiniteObservation
    check(&policy, &rows);
    rows[5][2] = 1e38; // an earlier row overflows
    check(&policy, &rows);
    let mut buffer = vec![0.0f32; policy.packed_len()];
    let packed = policy.pack(&mut buffer).unwrap();
    let mut action = [0.0f32; 3];
    assert_eq!(
        packed.act(&[0.0; 14], &mut action),
        Err(ActError::ObservationLength {
            expected: 15,
            found: 14
        })
    );
    assert_eq!(
        packed.act(&[0.0; 15], &mut action[..2]),
        Err(ActError::ActionLength {
            expected: 3,
            found: 2
        })
    );
}

#[test]
fn an_overflow_in_a_packed_layer_names_acts_stage_and_output() {
    // output 37 of layer 1 (outputs in lane order inside) or of layer 2 (natural order)
    // overflows: its weight of one input is f32::MAX and that input is large; inputs 8 (of 9)
    // and 66 (of 70) are in the last, partial chunk of 8
    for (layer, input) in [(0, 3), (0, 8), (1, 3), (1, 66)] {
        let mut def = mlp(21, &[9, 70, 40, 2], vec![-1.0; 2], vec![1.0; 2]);
        let inputs = def.layers[layer].inputs;
        def.layers[layer].weights[37 * inputs + input] = f32::MAX;
        let mut obs = vec![0.5f32; 9];
        match layer {
            0 => obs[input] = 4.0,
            _ => def.layers[0].bias[input] = 1e30,
        }
        let bytes = def.encode().unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        let overflow = ActError::Overflow {
            stage: layer + 1,
            index: 37,
        };
        assert_eq!(
            expected(&policy, &obs),
            Err(overflow),
            "layer {layer} input {input}"
        );
        check(&policy, &[obs]);
    }
}

#[test]
fn a_buffer_shorter_than_packed_len_is_refused() {
    let bytes = hopper_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let mut buffer = vec![0.0f32; policy.packed_len() - 1];
    assert!(policy.pack(&mut buffer).is_none());
    // alignment: the packing fits at any start of a buffer of packed_len floats
    let mut buffer = vec![0.0f32; policy.packed_len() + 3];
    for skip in 0..4 {
        let len = policy.packed_len();
        assert!(policy.pack(&mut buffer[skip..skip + len]).is_some());
    }
}

#[test]
fn a_one_layer_policy_packs_to_nothing_but_acts() {
    let def = mlp(5, &[4, 3], vec![-1.0; 3], vec![1.0; 3]);
    let bytes = def.encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    assert_eq!(policy.packed_len(), 15, "only the alignment slack");
    check(&policy, &with_zeros(4, 10, 2));
}

/// `mlp` with the hidden activation `hidden` instead of ReLU.
fn with_hidden(mut def: PolicyDef, hidden: Activation) -> PolicyDef {
    let last = def.layers.len() - 1;
    for layer in &mut def.layers[..last] {
        layer.activation = hidden;
    }
    def
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_policies_and_observations_packed(
        seed in any::<u64>(),
        widths in proptest::collection::vec(1usize..90, 2..6),
        rows in 1usize..12,
        hidden in 0usize..3,
    ) {
        let outputs = *widths.last().unwrap();
        let def = mlp(seed, &widths, vec![-2.0; outputs], vec![3.0; outputs]);
        let hidden = [Activation::Relu, Activation::Tanh, Activation::Identity][hidden];
        let bytes = with_hidden(def, hidden).encode().unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        check(&policy, &with_zeros(widths[0], rows, seed ^ 0x5eed));
    }
}
