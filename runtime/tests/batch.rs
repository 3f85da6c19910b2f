//! `act_batch` is `act` row by row, bit for bit, with every kernel, any strides and any batch
//! size; and its first refused row is the one `act` would refuse first, with `act`'s error.

mod support;

use policy_runtime::{ActError, Batch, BatchError, Kernel, Policy, BATCH_BLOCK};
use proptest::prelude::*;
use support::{hopper_def, mlp, observations};

/// `act` on each row, as bits (or its error).
fn one_by_one(
    policy: &Policy,
    kernel: Kernel,
    rows: &[Vec<f32>],
) -> Vec<Result<Vec<u32>, ActError>> {
    let act = |obs: &Vec<f32>| {
        let mut action = vec![0.0f32; policy.action_size()];
        policy.act_with(kernel, obs, &mut action)?;
        Ok(action.iter().map(|a| a.to_bits()).collect())
    };
    rows.iter().map(act).collect()
}

/// `act_batch` on the rows laid out with `pad` floats after each observation and action.
fn batched(
    policy: &Policy,
    kernel: Kernel,
    rows: &[Vec<f32>],
    pad: usize,
) -> (Result<(), BatchError>, Vec<Vec<u32>>) {
    let (obs, act) = (policy.observation_size(), policy.action_size());
    let batch = Batch {
        rows: rows.len(),
        observation_stride: obs + pad,
        action_stride: act + pad,
    };
    let mut observations = vec![f32::NAN; rows.len() * batch.observation_stride];
    for (row, values) in rows.iter().enumerate() {
        observations[row * batch.observation_stride..][..obs].copy_from_slice(values);
    }
    let mut actions = vec![0.0f32; rows.len() * batch.action_stride];
    let result = policy.act_batch_with(kernel, &observations, &mut actions, batch);
    let bits = actions
        .chunks(batch.action_stride)
        .map(|a| a[..act].iter().map(|v| v.to_bits()).collect())
        .collect();
    (result, bits)
}

fn check(policy: &Policy, rows: &[Vec<f32>], pad: usize) {
    for kernel in Kernel::available() {
        let expected = one_by_one(policy, kernel, rows);
        let (result, bits) = batched(policy, kernel, rows, pad);
        let first_error = expected.iter().position(Result::is_err);
        match first_error {
            None => assert_eq!(result, Ok(()), "{}", kernel.name()),
            Some(row) => {
                let error = *expected[row].as_ref().unwrap_err();
                assert_eq!(result, Err(BatchError { row, error }), "{}", kernel.name());
            }
        }
        for (row, (expected, bits)) in expected
            .iter()
            .zip(&bits)
            .enumerate()
            .take(first_error.unwrap_or(rows.len()))
        {
            assert_eq!(
                expected.as_ref().unwrap(),
                bits,
                "{} row {row}",
                kernel.name()
            );
        }
    }
}

#[test]
fn the_hopper_sized_actor_in_batches_of_1_to_300_rows() {
    let bytes = hopper_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    for rows in [
        1,
        2,
        7,
        8,
        9,
        BATCH_BLOCK - 1,
        BATCH_BLOCK,
        BATCH_BLOCK + 1,
        37,
        256,
        300,
    ] {
        check(&policy, &observations(15, rows, rows as u64), rows % 3);
    }
}

#[test]
fn the_first_refused_row_and_its_error_are_acts() {
    let bytes = hopper_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let mut rows = observations(15, 20, 9);
    rows[13][4] = f32::NAN; // NonFiniteObservation
    rows[17][0] = f32::MAX; // a pre-activation overflows, deeper in the network
    check(&policy, &rows, 1);
    rows[5][2] = 1e38; // an earlier row overflows
    check(&policy, &rows, 0);
}

#[test]
fn a_policy_wider_than_a_sixteen_lane_block_holds_runs_in_eight_lanes() {
    // 600 > WIDE_BLOCK_WIDTH: the AVX-512 kernel's batch falls back to 8 lanes (AVX)
    let def = mlp(11, &[15, 600, 3], vec![-1.0; 3], vec![1.0; 3]);
    let bytes = def.encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    for rows in [1, 8, 9, 17, 40] {
        check(&policy, &observations(15, rows, rows as u64 + 5), 2);
    }
}

/// The error of row `row`: an observation (or action, `action`) of `found` floats, not the Hopper's.
fn short_row(row: usize, found: usize, action: bool) -> Result<(), BatchError> {
    let error = match action {
        false => ActError::ObservationLength {
            expected: 15,
            found,
        },
        true => ActError::ActionLength { expected: 3, found },
    };
    Err(BatchError { row, error })
}

#[test]
fn strides_and_buffers_too_small_are_length_errors() {
    let bytes = hopper_def().encode().unwrap();
    let policy = Policy::parse(&bytes).unwrap();
    let mut actions = vec![0.0; 9];
    let batch = |rows, observation_stride| Batch {
        rows,
        observation_stride,
        action_stride: 3,
    };
    let stride_14 = policy.act_batch(&[0.0; 45], &mut actions, batch(3, 14));
    assert_eq!(stride_14, short_row(0, 14, false));
    let fits_two = policy.act_batch(&[0.0; 44], &mut actions, batch(3, 15));
    assert_eq!(fits_two, short_row(2, 14, false));
    let two_actions = policy.act_batch(&[0.0; 45], &mut actions[..8], batch(3, 15));
    assert_eq!(two_actions, short_row(2, 2, true));
    assert_eq!(policy.act_batch(&[], &mut [], batch(0, 15)), Ok(()));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn random_policies_and_observations(seed in any::<u64>(), widths in proptest::collection::vec(1usize..70, 2..5), rows in 1usize..40, pad in 0usize..4) {
        let outputs = *widths.last().unwrap();
        let def = mlp(seed, &widths, vec![-2.0; outputs], vec![3.0; outputs]);
        let bytes = def.encode().unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        check(&policy, &observations(widths[0], rows, seed ^ 0x5eed), pad);
    }
}
