//! The sums of one group of blocks of a packed layer: each nonzero input's weights for the group
//! read as one run, the lane sums folded by `dense`'s tree as they are done.
#![allow(unsafe_code)]

use super::{blocks, Entries, BLOCK, GROUP};
use crate::across::{quad_sum, Lanes};
use crate::dense::{Dense, LANES};
use crate::format::Activation;

/// One group of `R` blocks of a packed layer: `y = act(W x + b)` for its rows, x given by its
/// nonzero entries; `false` if a pre-activation is not finite. A group of 4 blocks goes one lane
/// at a time (4 sums in a loop, over exactly that lane's nonzero inputs; the next lane's loop
/// overlaps it); a group of 1 or 2 blocks takes all 8 lanes in one loop (8 or 16 sums), each
/// lane padded to the longest. Lane sums become quads `(s_0 + s_1) + (s_2 + s_3)` and
/// `(s_4 + s_5) + (s_6 + s_7)` as soon as they are done, so few sums are ever held at once.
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
    // SAFETY (each arm): the caller's promise.
    let [low, high] = match R >= GROUP {
        true => unsafe {
            [
                quad_by_lane::<L, R, STEPS>(weights, entries, 0),
                quad_by_lane::<L, R, STEPS>(weights, entries, 4),
            ]
        },
        false => unsafe {
            let all = lane_sums::<L, R, STEPS, LANES>(weights, entries, 0);
            let (low, high) = all.split_at(4);
            [quad(low), quad(high)]
        },
    };
    let mut finite = true;
    let blocks = low.into_iter().zip(high).zip(y.chunks_mut(BLOCK).zip(bias));
    for ((low, high), (y, bias)) in blocks {
        // SAFETY: the caller's promise.
        let (values, block_finite) = unsafe { low.add(high).finish(L::load(bias), activation) };
        finite &= block_finite;
        unsafe { store_block(y, values) };
    }
    finite
}

/// The quad of lanes `first..first + 4`, each lane's sums in a loop of its own.
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
unsafe fn quad_by_lane<L: Lanes<BLOCK>, const R: usize, const STEPS: usize>(
    weights: &[[f32; BLOCK]],
    entries: &Entries<STEPS>,
    first: usize,
) -> [L; R] {
    // SAFETY: the caller's promise.
    unsafe {
        let [s0] = lane_sums::<L, R, STEPS, 1>(weights, entries, first);
        let [s1] = lane_sums::<L, R, STEPS, 1>(weights, entries, first + 1);
        let [s2] = lane_sums::<L, R, STEPS, 1>(weights, entries, first + 2);
        let [s3] = lane_sums::<L, R, STEPS, 1>(weights, entries, first + 3);
        quad(&[s0, s1, s2, s3])
    }
}

/// Each block's [`quad_sum`] of the lane sums `s[0..4]` (plain loops: a closure
/// here is not compiled for the caller's target features and may cost a call per block).
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
unsafe fn quad<L: Lanes<BLOCK>, const R: usize>(s: &[[L; R]]) -> [L; R] {
    // SAFETY (every `L` operation below): the caller's promise.
    let mut out = [unsafe { L::zero() }; R];
    if let [s0, s1, s2, s3, ..] = s {
        for (r, out) in out.iter_mut().enumerate() {
            *out = unsafe { quad_sum([s0[r], s1[r], s2[r], s3[r]]) };
        }
    }
    out
}

/// The lane sums `s_k` of the `N` lanes from `first`, for each of the `R` blocks: every nonzero
/// input's product added in ascending order, the lanes padded to the longest of the `N` with
/// (0, +0) entries.
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
unsafe fn lane_sums<L: Lanes<BLOCK>, const R: usize, const STEPS: usize, const N: usize>(
    weights: &[[f32; BLOCK]],
    entries: &Entries<STEPS>,
    first: usize,
) -> [[L; R]; N] {
    // SAFETY (every `L` operation below): the caller's promise.
    let mut sums = [[unsafe { L::zero() }; R]; N];
    // every position p < inputs, so [p * R, p * R + R) lies in `weights` (checked once here)
    let steps = match weights.len() >= entries.inputs * R {
        true => entries.steps.min(STEPS),
        false => 0,
    };
    let lengths = entries.lengths.get(first..first + N).unwrap_or(&[]);
    let longest = lengths.iter().max().copied().unwrap_or(0).min(steps);
    let positions = entries.positions.get(first..).unwrap_or(&[]);
    let values = entries.values.get(first..).unwrap_or(&[]);
    for j in 0..longest {
        for (sums, (positions, values)) in sums.iter_mut().zip(positions.iter().zip(values)) {
            let p = positions[j] as usize;
            // SAFETY: p < entries.inputs (the `Entries` invariant) and the length check above.
            let w = unsafe { &*weights.as_ptr().add(p * R).cast::<[[f32; BLOCK]; R]>() };
            for (sum, w) in sums.iter_mut().zip(w) {
                *sum = unsafe { sum.add_product(values[j], L::load(w)) };
            }
        }
    }
    sums
}

/// A block's outputs into `y`: one 16-wide store where the block is whole, else as far as `y`
/// reaches (the layer's last block; element by element every block cost a fifth of a batch).
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
unsafe fn store_block<L: Lanes<BLOCK>>(y: &mut [f32], values: L) {
    // SAFETY: the caller's promise.
    unsafe {
        match y.first_chunk_mut::<BLOCK>() {
            Some(whole) => values.store(whole),
            None => {
                for (y, v) in y.iter_mut().zip(values.lanes()) {
                    *y = v;
                }
            }
        }
    }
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
