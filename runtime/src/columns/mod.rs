//! The columns kernel: every layer but the last laid out again at load ([`Policy::pack`]) by
//! columns of 16 rows, so that one register holds one lane sum of 16 rows and an input that is
//! zero (about half of a hidden layer's inputs, after a ReLU) costs nothing: the row kernels read
//! every weight, this one the weights of the nonzero inputs only (about twice as fast for the
//! Hopper policy on Zen 5: the runtime README's act table).
//!
//! The sums are [`crate::dense`]'s, bit for bit. Output o's lane sum k is
//! `s_k = (..((0 + W[o][k]·x[k]) + W[o][k+8]·x[k+8]) + ..)` over the inputs i ≡ k mod 8 in
//! ascending i; this kernel leaves out the terms whose x[i] is ±0. Those terms are ±0 (every
//! weight is finite, `Policy::parse` checks it), and adding ±0 leaves a lane sum unchanged:
//! it starts at +0, so it is never -0 (+0 + -0 = +0, and an exact cancellation rounds to +0).
//! Then `((s_0 + s_1) + (s_2 + s_3)) + ((s_4 + s_5) + (s_6 + s_7))`, the bias and the activation,
//! here register by register (no shuffles).
//!
//! Layout. A packed layer reads its inputs in *lane order*, position p: lane 0's inputs (0, 8,
//! 16, ..), then lane 1's (1, 9, ..), .. ([`input_at`]), so that the inputs of one lane sum are
//! one run of positions. Its outputs are written in the order the next layer reads them: lane
//! order for a packed layer, natural order for the last layer, which runs a row kernel
//! ([`crate::Kernel`]) on the file's weights. Output positions come in blocks of 16 (one
//! register; the rows past the layer's end have zero weights and bias and are dropped), blocks
//! in groups of 4, 2 or 1 ([`groups`]); a group's weights are `[position][block][16]`, so that
//! one input's weights for the whole group are one run of memory.
//!
//! The parts: `entries` (an observation's nonzero inputs, lane by lane), `group` (the sums of one
//! group of blocks), `evaluate` (`act` and `act_batch` over them). Written once over
//! [`crate::across::Lanes`]: `simd512` runs it in 512-bit registers, other CPUs (and the tests)
//! on plain `[f32; 16]` arrays.

mod entries;
mod evaluate;
mod group;

pub(crate) use entries::{Entries, Lane};
pub(crate) use group::{group_of_size, GroupJob};

use crate::dense::{Dense, LANES};
use crate::format::MAX_LAYERS;
use crate::policy::Policy;
use crate::reader::f32_at;

/// Rows in one register of sums.
pub(crate) const BLOCK: usize = 16;
/// The most blocks computed together.
pub(crate) const GROUP: usize = 4;
/// Alignment of the packed weights, in floats (64 bytes: one cache line, one register).
const ALIGN: usize = 16;

/// A policy with its layers but the last laid out by columns ([`Policy::pack`]); `act` and
/// `act_batch` give [`Policy::act`]'s bits.
#[derive(Clone, Copy, Debug)]
pub struct Packed<'a, 'b> {
    policy: Policy<'a>,
    /// Where each packed layer starts in `floats`: its groups' weights, then its bias
    /// (`[blocks][16]`, in output position order).
    starts: [usize; MAX_LAYERS],
    floats: &'b [f32],
}

/// The inputs of a layer with `n` inputs in lane order: `input_at(n, p)` for p = 0, 1, .. in
/// turn, without its search per position.
pub(crate) fn lane_order(n: usize) -> impl Iterator<Item = usize> {
    (0..LANES).flat_map(move |k| (k..n).step_by(LANES))
}

/// Input i of a layer with `n` inputs read at position `p` in lane order (`p` past the end:
/// `n`).
pub(crate) fn input_at(n: usize, mut p: usize) -> usize {
    for k in 0..LANES {
        let in_lane = (n + LANES - 1 - k) / LANES;
        if p < in_lane {
            return k + LANES * p;
        }
        p -= in_lane;
    }
    n
}

/// The groups of a layer with `blocks` blocks of rows: (first block, blocks in it), 4 at a time,
/// then 2, 1.
fn groups(blocks: usize) -> impl Iterator<Item = (usize, usize)> {
    let mut first = 0;
    core::iter::from_fn(move || {
        let left = blocks - first;
        let size = [GROUP, 2, 1].into_iter().find(|&g| g <= left)?;
        first += size;
        Some((first - size, size))
    })
}

/// Blocks of 16 rows holding `outputs` rows.
fn blocks(outputs: usize) -> usize {
    outputs.div_ceil(BLOCK)
}

impl<'a> Policy<'a> {
    /// Floats that [`Policy::pack`] needs (the layers but the last, once each, padded to whole
    /// blocks of 16 rows, and 15 for the alignment).
    pub fn packed_len(&self) -> usize {
        let packed = self.layer_count().saturating_sub(1);
        let sizes = self.layers().take(packed).map(|layer| {
            let rows = blocks(layer.outputs) * BLOCK;
            rows * layer.inputs + rows
        });
        sizes.sum::<usize>() + ALIGN - 1
    }

    /// This policy with its layers laid out by columns in `buffer` (its first
    /// [`Policy::packed_len`] floats, written here), or `None` if `buffer` is shorter.
    #[cfg_attr(feature = "no-panic", no_panic::no_panic)]
    pub fn pack<'b>(&self, buffer: &'b mut [f32]) -> Option<Packed<'a, 'b>> {
        let needed = self.packed_len();
        let skip = buffer.as_ptr().align_offset(ALIGN * 4).min(ALIGN - 1);
        let floats = buffer.get_mut(..needed)?.get_mut(skip..)?;
        let (mut starts, mut at) = ([0; MAX_LAYERS], 0);
        let packed = self.layer_count().saturating_sub(1);
        for (l, (layer, start)) in self.layers().zip(&mut starts).take(packed).enumerate() {
            // a packed layer's outputs in lane order for the next packed layer, else natural
            let lane_ordered_outputs = l + 1 < packed;
            *start = at;
            at += pack_layer(layer, lane_ordered_outputs, floats.get_mut(at..)?)?;
        }
        Some(Packed {
            policy: *self,
            starts,
            floats,
        })
    }
}

/// Writes `layer`'s packed weights, then its bias, at the start of `out`; the floats written.
fn pack_layer(layer: &Dense, lane_ordered_outputs: bool, out: &mut [f32]) -> Option<usize> {
    let (n, m) = (layer.inputs, layer.outputs);
    let row_at = |q: usize| match lane_ordered_outputs {
        true => input_at(m, q),
        false => q,
    };
    let weight = |q: usize, i: usize| match q < m {
        true => layer.row(row_at(q)).get(i).map_or(0.0, f32_at),
        false => 0.0,
    };
    let mut at = 0;
    for (first, size) in groups(blocks(m)) {
        for i in lane_order(n) {
            for q in first * BLOCK..(first + size) * BLOCK {
                *out.get_mut(at)? = weight(q, i);
                at += 1;
            }
        }
    }
    for q in 0..blocks(m) * BLOCK {
        let bias = layer.bias.get(row_at(q)).map_or(0.0, f32_at);
        *out.get_mut(at)? = if q < m { bias } else { 0.0 };
        at += 1;
    }
    Some(at)
}

#[cfg(test)]
mod tests {
    use super::{input_at, lane_order};

    #[test]
    fn lane_order_is_input_at_in_turn() {
        for n in 0..100 {
            assert!(lane_order(n).eq((0..n).map(|p| input_at(n, p))), "n = {n}");
            assert_eq!(lane_order(n).count(), n);
            assert_eq!(input_at(n, n), n, "past the end");
        }
    }
}
