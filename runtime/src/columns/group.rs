//! The sums of one group of blocks of a packed layer: 16 registers of sums in flight, each
//! nonzero input's weights for the group read as one run.
#![allow(unsafe_code)]

use super::{blocks, Entries, BLOCK, GROUP};
use crate::across::Lanes;
use crate::dense::{Dense, LANES};
use crate::format::Activation;

/// One group of `R` blocks of a packed layer: `y = act(W x + b)` for its rows, x given by its
/// nonzero entries; `false` if a pre-activation is not finite. Lanes go a set at a time, 16 sums
/// in registers (8 lanes x 2 blocks, 4 lanes x 4 blocks; sets of 4 lanes also pad each lane to
/// the longest of 4 rather than of 8).
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
unsafe fn group<L: Lanes<BLOCK>, const R: usize, const STEPS: usize>(job: GroupJob<STEPS>) -> bool {
    let GroupJob {
        weights,
        bias,
        entries,
        activation,
        y,
        ..
    } = job;
    // SAFETY (every `L` operation below): the caller's promise.
    let mut sums = [[unsafe { L::zero() }; R]; LANES];
    let (positions, values) = (&entries.positions, &entries.values);
    // every position p < inputs, so [p * R, p * R + R) lies in `weights` (checked once here)
    let steps = match weights.len() >= entries.inputs * R {
        true => entries.steps.min(STEPS),
        false => 0,
    };
    let set = (16 / R).clamp(1, LANES);
    for first in (0..LANES).step_by(set) {
        let lanes = first..(first + set).min(LANES);
        let longest = entries
            .lengths
            .get(lanes.clone())
            .unwrap_or(&[])
            .iter()
            .max();
        for j in 0..longest.copied().unwrap_or(0).min(steps) {
            for k in lanes.clone() {
                let p = positions[k][j] as usize;
                // SAFETY: p < entries.inputs (the `Entries` invariant) and the length check above.
                let w = unsafe { &*weights.as_ptr().add(p * R).cast::<[[f32; BLOCK]; R]>() };
                for (sum, w) in sums[k].iter_mut().zip(w) {
                    *sum = unsafe { sum.add_product(values[k][j], L::load(w)) };
                }
            }
        }
    }
    let mut finite = true;
    // each block's 8 lane sums
    let blocks: [[L; LANES]; R] = core::array::from_fn(|r| core::array::from_fn(|k| sums[k][r]));
    for (s, (y, bias)) in blocks.iter().zip(y.chunks_mut(BLOCK).zip(bias)) {
        let pair = |a: L, b: L| unsafe { a.add(b) };
        let low = pair(pair(s[0], s[1]), pair(s[2], s[3]));
        let sum = pair(low, pair(pair(s[4], s[5]), pair(s[6], s[7])));
        let (values, block_finite) = unsafe { sum.finish(L::load(bias), activation) };
        finite &= block_finite;
        for (y, v) in y.iter_mut().zip(values) {
            *y = v;
        }
    }
    finite
}

/// One group of blocks of a packed layer for one observation: its weights and bias, the
/// observation's nonzero inputs and where its outputs go.
pub(crate) struct GroupJob<'j, const STEPS: usize> {
    /// Blocks in the group: 4, 2 or 1.
    pub(crate) size: usize,
    /// `[position][block]`.
    pub(crate) weights: &'j [[f32; BLOCK]],
    /// `[block]`.
    pub(crate) bias: &'j [[f32; BLOCK]],
    /// The observation's nonzero inputs to the layer.
    pub(crate) entries: &'j Entries<STEPS>,
    /// Applied to each output after the bias.
    pub(crate) activation: Activation,
    /// The group's outputs (up to the layer's last).
    pub(crate) y: &'j mut [f32],
}

/// [`group`] for the job's number of blocks; `false` if a pre-activation is not finite.
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
pub(crate) unsafe fn group_of_size<L: Lanes<BLOCK>, const STEPS: usize>(
    job: GroupJob<STEPS>,
) -> bool {
    // SAFETY (each arm): the caller's promise.
    unsafe {
        match job.size {
            GROUP => group::<L, GROUP, STEPS>(job),
            2 => group::<L, 2, STEPS>(job),
            _ => group::<L, 1, STEPS>(job),
        }
    }
}

/// A packed layer's weights and bias, by group.
#[derive(Clone, Copy)]
pub(super) struct PackedWeights<'f> {
    /// The layer as the file has it.
    pub(super) layer: Dense<'f>,
    /// The layer's packed floats, from its start.
    pub(super) floats: &'f [f32],
}

impl<'f> PackedWeights<'f> {
    /// Group `(first, size)`'s weights `[position][block]` and bias `[block]`.
    pub(super) fn group(
        &self,
        (first, size): (usize, usize),
    ) -> (&'f [[f32; BLOCK]], &'f [[f32; BLOCK]]) {
        let n = self.layer.inputs;
        let at = first * BLOCK * n;
        let weights = self.floats.get(at..at + size * BLOCK * n).unwrap_or(&[]);
        let bias_at = blocks(self.layer.outputs) * BLOCK * n + first * BLOCK;
        let bias = self.floats.get(bias_at..).unwrap_or(&[]);
        (weights.as_chunks().0, bias.as_chunks().0)
    }
}
