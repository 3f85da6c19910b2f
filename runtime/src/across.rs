//! The batch kernel: one layer for a block of B observations at once, observation b in lane b of
//! every value (`x[i][b]` is input i of observation b). Each lane performs, for its observation,
//! exactly the operations of [`crate::dense`]'s order: lane sums s_k over the inputs i ≡ k mod 8
//! in ascending i, from +0, one multiply and one add per term; then
//! `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`, the bias and the activation. So every lane
//! has the scalar kernel's bits, and a weight is read once for B multiplies instead of once per
//! multiply. (The scalar kernel pads the `n mod 8` last inputs with +0 products; a lane sum
//! starts at +0 and so is never -0, and adding +0 leaves it unchanged: here the pad is left out.)
//!
//! Written once over [`Lanes`]: `simd512` runs it on 16 lanes in a 512-bit register (for
//! `act_batch` on the AVX-512 kernel), and the unit test below on plain arrays, so the lane
//! order is checked on every CPU.
#![allow(unsafe_code)]

use crate::batch::{observation, Batch, BatchError, WIDE_BLOCK_WIDTH};
use crate::dense::{Dense, LANES};
use crate::error::ActError;
use crate::format::{Activation, MAX_WIDTH};
use crate::policy::Policy;
use crate::reader::f32_at;

/// No overflow in this lane (yet).
pub(crate) const NO_OVERFLOW: usize = usize::MAX;

/// One activation of B observations, in a register or an array.
///
/// # Safety
/// Its operations may need CPU features: the caller promises that the CPU runs them.
pub(crate) trait Lanes<const B: usize>: Copy {
    /// Every lane +0.
    unsafe fn zero() -> Self;
    /// The lanes of `x`.
    unsafe fn load(x: &[f32; B]) -> Self;
    /// `self + w·x` lane by lane: a multiply, then an add (two roundings).
    unsafe fn add_product(self, w: f32, x: Self) -> Self;
    /// `self + other` lane by lane.
    unsafe fn add(self, other: Self) -> Self;
    /// The lanes as an array.
    unsafe fn lanes(self) -> [f32; B];
    /// `v` in every lane.
    unsafe fn splat(v: f32) -> Self;
    /// Writes the lanes to `out` (one store).
    unsafe fn store(self, out: &mut [f32; B]);
    /// `act(self + bias)` lane by lane ([`Activation::apply`]'s operations), and whether every
    /// lane's `self + bias` is finite.
    unsafe fn finish(self, bias: Self, activation: Activation) -> (Self, bool);
}

/// `(s_0 + s_1) + (s_2 + s_3)` lane by lane: a half of [`crate::dense::pairwise_sum`]'s tree, the
/// one home of that order for every kernel written over [`Lanes`].
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
pub(crate) unsafe fn quad_sum<const B: usize, L: Lanes<B>>([s0, s1, s2, s3]: [L; 4]) -> L {
    // SAFETY: the caller's promise.
    unsafe { s0.add(s1).add(s2.add(s3)) }
}

/// [`Lanes::finish`] one lane at a time.
#[inline(always)]
pub(crate) fn finish_lanes<const B: usize>(
    sum: [f32; B],
    bias: [f32; B],
    activation: Activation,
) -> ([f32; B], bool) {
    let mut finite = true;
    let y = core::array::from_fn(|l| {
        let z = sum[l] + bias[l];
        finite &= z.is_finite();
        activation.apply(z)
    });
    (y, finite)
}

impl<const B: usize> Lanes<B> for [f32; B] {
    #[inline(always)]
    unsafe fn zero() -> Self {
        [0.0; B]
    }
    #[inline(always)]
    unsafe fn load(x: &[f32; B]) -> Self {
        *x
    }
    #[inline(always)]
    unsafe fn add_product(self, w: f32, x: Self) -> Self {
        core::array::from_fn(|l| self[l] + w * x[l])
    }
    #[inline(always)]
    unsafe fn add(self, other: Self) -> Self {
        core::array::from_fn(|l| self[l] + other[l])
    }
    #[inline(always)]
    unsafe fn splat(v: f32) -> Self {
        [v; B]
    }
    #[inline(always)]
    unsafe fn store(self, out: &mut [f32; B]) {
        *out = self;
    }
    #[inline(always)]
    unsafe fn finish(self, bias: Self, activation: Activation) -> (Self, bool) {
        finish_lanes(self, bias, activation)
    }
    #[inline(always)]
    unsafe fn lanes(self) -> [f32; B] {
        self
    }
}

/// `y[o][b] = act(Σ_i W[o][i]·x[i][b] + b_o)` for every output o and lane b, in the lane order,
/// computed in `L`; `overflow[b]` becomes the first output of lane b whose pre-activation is not
/// finite (if it was [`NO_OVERFLOW`]). Reads `x[..inputs]`, writes `y[..outputs]` (as far as
/// the slices reach).
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
pub(crate) unsafe fn forward<const B: usize, L: Lanes<B>>(
    layer: &Dense,
    x: &[[f32; B]],
    y: &mut [[f32; B]],
    overflow: &mut [usize; B],
) {
    let x = x.get(..layer.inputs).unwrap_or(&[]);
    let (x_chunks, x_tail) = x.as_chunks::<LANES>();
    let outputs = layer.outputs.min(y.len());
    // ROWS rows at a time share each load of x; a short last block repeats its last row
    for first in (0..outputs).step_by(ROWS) {
        let rows: [_; ROWS] = core::array::from_fn(|r| layer.row(first + r).as_chunks::<LANES>());
        let chunks = rows
            .iter()
            .map(|(w, _)| w.len())
            .fold(x_chunks.len(), usize::min);
        let tail = rows
            .iter()
            .map(|(_, w)| w.len())
            .fold(x_tail.len(), usize::min);
        // SAFETY (every `L` operation below): the caller's promise.
        let mut s = [[unsafe { L::zero() }; LANES]; ROWS];
        for (c, x) in x_chunks.iter().enumerate().take(chunks) {
            for k in 0..LANES {
                let x = unsafe { L::load(&x[k]) };
                for (s, (w, _)) in s.iter_mut().zip(&rows) {
                    s[k] = unsafe { s[k].add_product(f32_at(&w[c][k]), x) };
                }
            }
        }
        for (k, x) in x_tail.iter().enumerate().take(tail) {
            let x = unsafe { L::load(x) };
            for (s, (_, w)) in s.iter_mut().zip(&rows) {
                s[k] = unsafe { s[k].add_product(f32_at(&w[k]), x) };
            }
        }
        for (r, s) in s.into_iter().enumerate() {
            let o = first + r;
            if let Some(y) = y.get_mut(o).filter(|_| o < outputs) {
                finish(layer, o, s, y, overflow);
            }
        }
    }
}

/// Output rows computed together: 3 x 8 lane sums in registers (3 rows: 1.15 µs per Hopper
/// observation on Zen 5; 1 row 1.88, 2 rows 1.29, 4 rows 1.27, spilling).
const ROWS: usize = 3;

/// `y = act(pairwise sum of the lane sums s + b_o)`, noting an overflow of output `o` in the
/// lanes where its pre-activation is not finite.
///
/// # Safety
/// The CPU must run `L`'s operations.
#[inline(always)]
unsafe fn finish<const B: usize, L: Lanes<B>>(
    layer: &Dense,
    o: usize,
    s: [L; LANES],
    y: &mut [f32; B],
    overflow: &mut [usize; B],
) {
    let bias = layer.bias.get(o).map_or(0.0, f32_at);
    // SAFETY: the caller's promise.
    unsafe {
        let [s0, s1, s2, s3, s4, s5, s6, s7] = s;
        let sum = quad_sum([s0, s1, s2, s3]).add(quad_sum([s4, s5, s6, s7]));
        let (values, finite) = sum.finish(L::splat(bias), layer.activation);
        values.store(y);
        if !finite {
            note_overflow(o, sum.lanes(), bias, overflow);
        }
    }
}

/// The lanes of a block: 16 observations on the AVX-512 kernel.
#[cfg(target_arch = "x86_64")]
pub(crate) const ZMM_LANES: usize = 16;

impl Policy<'_> {
    /// [`Policy::act_batch`] in blocks of 16 lanes on the AVX-512 kernel; the policy is at most
    /// [`WIDE_BLOCK_WIDTH`] wide.
    #[cfg(target_arch = "x86_64")]
    #[inline(never)]
    pub(crate) fn act_batch_in_lanes(
        &self,
        avx512: crate::simd512::Avx512,
        observations: &[f32],
        actions: &mut [f32],
        batch: Batch,
    ) -> Result<(), BatchError> {
        let forward = |l: &Dense, x: &_, y: &mut _, o: &mut _| avx512.forward_across(l, x, y, o);
        let mut buffers = [[[0.0f32; ZMM_LANES]; WIDE_BLOCK_WIDTH]; 2];
        let mut start = 0;
        while start < batch.rows {
            let rows = start..batch.rows.min(start + ZMM_LANES);
            self.lanes_block(
                &forward,
                rows.clone(),
                &mut buffers,
                (observations, actions),
                batch,
            )?;
            start = rows.end;
        }
        Ok(())
    }

    /// Rows `rows` (at most `B`) of the batch through every layer, in the lanes of `buffers`.
    fn lanes_block<const B: usize, const W: usize>(
        &self,
        forward: &impl Fn(&Dense, &[[f32; B]], &mut [[f32; B]], &mut [usize; B]),
        rows: core::ops::Range<usize>,
        [front, back]: &mut [[[f32; B]; W]; 2],
        (observations, actions): (&[f32], &mut [f32]),
        batch: Batch,
    ) -> Result<(), BatchError> {
        // each row's first error, as `act` would meet it (stage by stage, output by output)
        let mut failed: [Option<ActError>; B] = [None; B];
        let (size, mut row_values) = (self.observation_size(), [0.0f32; MAX_WIDTH]);
        for (lane, row) in rows.clone().enumerate() {
            let observation = observation(observations, row, batch.observation_stride, size);
            failed[lane] = self.input(observation, &mut row_values).err();
            for (x, value) in front.iter_mut().zip(row_values.iter().take(size)) {
                x[lane] = *value;
            }
        }
        let (mut x, mut y) = (front, back);
        for (stage, layer) in (1..).zip(self.layers()) {
            let mut overflow = [NO_OVERFLOW; B];
            forward(layer, &x[..], &mut y[..], &mut overflow);
            for (failed, index) in failed.iter_mut().zip(overflow) {
                if failed.is_none() && index != NO_OVERFLOW {
                    *failed = Some(ActError::Overflow { stage, index });
                }
            }
            core::mem::swap(&mut x, &mut y);
        }
        let last = |lane: usize, out: &mut [f32]| {
            for (out, x) in out.iter_mut().zip(x.iter()) {
                *out = x[lane];
            }
        };
        self.write_actions(rows, &mut failed, last, actions, batch)
    }
}

/// Marks output `o` in the lanes whose `sum + bias` is not finite and that had no overflow yet.
#[cold]
#[inline(never)]
fn note_overflow<const B: usize>(o: usize, sum: [f32; B], bias: f32, overflow: &mut [usize; B]) {
    for (first, sum) in overflow.iter_mut().zip(sum) {
        if *first == NO_OVERFLOW && !(sum + bias).is_finite() {
            *first = o;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::LeF32;
    use crate::Kernel;

    /// `v` as stored in a policy file.
    fn le(v: f32) -> LeF32 {
        v.to_le_bytes()
    }

    #[test]
    fn every_lane_gives_the_scalar_kernels_bits() {
        // 21 inputs (two chunks and a tail of 5), 7 outputs (a short last block of rows), values of mixed sign and size
        let value = |i: usize| ((i * 7919 % 1013) as f32 - 506.0) / 97.0;
        let weights: [LeF32; 21 * 7] = core::array::from_fn(|i| le(value(i) / 8.0));
        let bias: [LeF32; 7] = core::array::from_fn(|o| le(value(o + 999)));
        for activation in [Activation::Identity, Activation::Relu, Activation::Tanh] {
            let layer = Dense {
                inputs: 21,
                outputs: 7,
                weights: &weights,
                bias: &bias,
                activation,
            };
            let x: [[f32; 5]; 21] =
                core::array::from_fn(|i| core::array::from_fn(|b| value(i * 5 + b + 3)));
            let mut y = [[0.0f32; 5]; 7];
            let mut overflow = [NO_OVERFLOW; 5];
            // SAFETY: the array operations are plain Rust.
            unsafe { forward::<5, [f32; 5]>(&layer, &x, &mut y, &mut overflow) };
            for b in 0..5 {
                let (column, mut expected) = (x.map(|x| x[b]), [0.0f32; 7]);
                assert_eq!(
                    layer.forward(Kernel::SCALAR, &column, &mut expected),
                    Ok(())
                );
                assert_eq!(overflow[b], NO_OVERFLOW);
                assert_eq!(
                    y.map(|y| y[b].to_bits()),
                    expected.map(f32::to_bits),
                    "{activation:?} lane {b}"
                );
            }
        }
    }

    #[test]
    fn an_overflow_is_noted_in_its_lane_only_at_its_first_output() {
        let weights = [le(f32::MAX), le(1.0)];
        let bias = [le(0.0); 2];
        let layer = Dense {
            inputs: 1,
            outputs: 2,
            weights: &weights,
            bias: &bias,
            activation: Activation::Relu,
        };
        let (x, mut y, mut overflow) = ([[1.0f32, 4.0]], [[0.0f32; 2]; 2], [NO_OVERFLOW; 2]);
        // SAFETY: the array operations are plain Rust.
        unsafe { forward::<2, [f32; 2]>(&layer, &x, &mut y, &mut overflow) };
        assert_eq!(
            overflow,
            [NO_OVERFLOW, 0],
            "f32::MAX x 4 overflows, f32::MAX x 1 does not"
        );
    }
}
