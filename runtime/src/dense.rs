//! One dense layer, `y = act(W x + b)`, in a fixed summation order that vectorises.
//!
//! The order is part of the contract (the golden bit patterns pin it down). For output `o` with
//! `n` inputs, 8 partial sums ("lanes") are accumulated, input `i` going to lane `i mod 8`:
//!
//! ```text
//! s_k = (..((0 + W[o][k]·x[k]) + W[o][k+8]·x[k+8]) + ..)        k = 0..8, ascending i
//! y_o = act( (((s_0 + s_1) + (s_2 + s_3)) + ((s_4 + s_5) + (s_6 + s_7))) + b_o )
//! ```
//!
//! Every product and every sum is one IEEE-754 binary32 operation, rounded to nearest. Rust never
//! contracts `a * b + c` into a fused multiply-add, so a build for any CPU (SSE2, AVX2, AVX-512,
//! NEON, or none) performs these same roundings: the lanes map onto SIMD registers of any width
//! without changing a single bit. Three kernels compute `W x` in this order (see [`Kernel`]): the
//! scalar one here, four output rows together (4 x 8 independent sums in flight, for latency
//! hiding only), the AVX one in `simd`, which holds the 8 lanes of a row in one register, and
//! the AVX-512 one in `simd512`, which holds two rows' lanes in one register.
//! Both end each block of rows with [`Dense::finish`]: bias, overflow check, activation.

use crate::format::Activation;
use crate::kernel::Kernel;
use crate::reader::{f32_at, LeF32};

/// Partial sums per output row.
pub const LANES: usize = 8;
/// Output rows computed together.
const ROW_BLOCK: usize = 4;

/// A layer's parameters, borrowed from the policy file.
#[derive(Clone, Copy, Debug)]
pub struct Dense<'a> {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// `W`, row-major `[outputs][inputs]`.
    pub weights: &'a [LeF32],
    /// `b`, `[outputs]`.
    pub bias: &'a [LeF32],
    /// Applied to each output after the bias.
    pub activation: Activation,
}

impl<'a> Dense<'a> {
    /// A placeholder for unused layer slots.
    pub const EMPTY: Dense<'static> = Dense {
        inputs: 0,
        outputs: 0,
        weights: &[],
        bias: &[],
        activation: Activation::Identity,
    };

    /// Writes `act(W x + b)` into `y[..outputs]`, reading `x[..inputs]`, with `kernel`
    /// computing the sums; `Err(o)` names the first output whose pre-activation `(W x + b)_o` is
    /// not finite (ReLU would hide a NaN as 0). All of `y` is written either way.
    ///
    /// Slices shorter than the layer are computed only as far as they reach (never a panic);
    /// `Policy` always passes buffers of `MAX_WIDTH`, and parsing bounds every width by it.
    #[inline(always)]
    pub fn forward(&self, kernel: Kernel, x: &[f32], y: &mut [f32]) -> Result<(), usize> {
        let x = x.get(..self.inputs).unwrap_or(&[]);
        let y = y.get_mut(..self.outputs).unwrap_or(&mut []);
        let mut overflow = Overflow::NONE;
        kernel.forward(self, x, y, &mut overflow);
        overflow.result()
    }

    /// The layer of outputs `start..end` only (clamped to the layer): the same rows, weights
    /// and bias, so each output's bits are the whole layer's.
    #[inline(always)]
    pub fn rows(&self, start: usize, end: usize) -> Dense<'a> {
        let end = end.min(self.outputs);
        let start = start.min(end);
        let weights = self.weights.get(start * self.inputs..end * self.inputs);
        Dense {
            outputs: end - start,
            weights: weights.unwrap_or(&[]),
            bias: self.bias.get(start..end).unwrap_or(&[]),
            ..*self
        }
    }

    /// Row `o` of `W` (the last row for `o >= outputs`; empty if the slice is short).
    #[inline(always)]
    pub fn row(&self, o: usize) -> &'a [LeF32] {
        let o = o.min(self.outputs.saturating_sub(1));
        self.weights
            .get(o * self.inputs..(o + 1) * self.inputs)
            .unwrap_or(&[])
    }

    /// `y[k] = act(sums[k] + bias[k])` for a block of outputs: how every kernel finishes its
    /// rows. `false` if a pre-activation is not finite (then `Overflow::find` names it; a flag
    /// per block, not an index per row, keeps the scalar kernel vectorised).
    #[inline(always)]
    pub fn finish<const N: usize>(&self, sums: [f32; N], bias: &[LeF32], y: &mut [f32]) -> bool {
        let mut finite = true;
        for ((y, s), b) in y.iter_mut().zip(sums).zip(bias) {
            let z = s + f32_at(b);
            finite &= z.is_finite();
            *y = self.activation.apply(z);
        }
        finite
    }

    /// The scalar kernel: `y = act(W x + b)` in the lane order, four rows at a time.
    #[inline(always)]
    pub fn forward_scalar(&self, x: &[f32], y: &mut [f32], overflow: &mut Overflow) {
        let blocks = y.chunks_mut(ROW_BLOCK).zip(self.bias.chunks(ROW_BLOCK));
        for (block, (y, b)) in blocks.enumerate() {
            // A short last block repeats its last row; the repeats' sums are dropped.
            let first = block * ROW_BLOCK;
            let rows = [
                self.row(first),
                self.row(first + 1),
                self.row(first + 2),
                self.row(first + 3),
            ];
            if !self.finish(dot4(rows, x), b, y) {
                overflow.find(self, first, x);
            }
        }
    }
}

/// The first output of a layer whose pre-activation was not finite (`usize::MAX`: none).
pub struct Overflow(usize);

impl Overflow {
    /// No overflow yet.
    pub const NONE: Overflow = Overflow(usize::MAX);

    /// Notes the first output from `first` on whose pre-activation is not finite, recomputed
    /// with the scalar kernel (every kernel gives its bits).
    #[cold]
    #[inline(never)]
    pub fn find(&mut self, layer: &Dense, first: usize, x: &[f32]) {
        for o in first..layer.outputs {
            let z = dot4([layer.row(o); ROW_BLOCK], x)[0] + layer.bias.get(o).map_or(0.0, f32_at);
            if !z.is_finite() {
                self.0 = self.0.min(o);
                return;
            }
        }
    }

    /// `Err(first output that overflowed)`, or `Ok`.
    pub fn result(self) -> Result<(), usize> {
        match self.0 {
            usize::MAX => Ok(()),
            o => Err(o),
        }
    }
}

/// `Σ_i row[i]·x[i]` for four rows at once, each in the lane order of the module docs.
#[inline(always)]
fn dot4(rows: [&[LeF32]; ROW_BLOCK], x: &[f32]) -> [f32; ROW_BLOCK] {
    let (x_chunks, x_tail) = x.as_chunks::<LANES>();
    let rows = rows.map(|row| row.as_chunks::<LANES>());
    let mut sums = full_chunks(rows.map(|(chunks, _)| chunks), x_chunks);
    if !x_tail.is_empty() {
        // The last `n mod 8` inputs go to lanes 0.., as one more chunk padded with +0 (whose
        // products leave the lane sums unchanged: a lane sum starts at +0 and so is never -0).
        let x_last = core::array::from_fn(|k| x_tail.get(k).copied().unwrap_or(0.0));
        for (lanes, (_, tail)) in sums.iter_mut().zip(rows) {
            let w_last = core::array::from_fn(|k| tail.get(k).copied().unwrap_or_default());
            mul_add(lanes, &w_last, &x_last);
        }
    }
    sums.map(pairwise_sum)
}

/// The lane sums over the whole 8-input chunks of four rows.
#[inline(always)]
fn full_chunks(
    rows: [&[[LeF32; LANES]]; ROW_BLOCK],
    x_chunks: &[[f32; LANES]],
) -> [[f32; LANES]; ROW_BLOCK] {
    let [w0, w1, w2, w3] = rows;
    let mut sums = [[0.0f32; LANES]; ROW_BLOCK];
    let chunks = w0.iter().zip(w1).zip(w2.iter().zip(w3));
    for (xs, ((w0, w1), (w2, w3))) in x_chunks.iter().zip(chunks) {
        let [s0, s1, s2, s3] = &mut sums;
        mul_add(s0, w0, xs);
        mul_add(s1, w1, xs);
        mul_add(s2, w2, xs);
        mul_add(s3, w3, xs);
    }
    sums
}

/// `s[k] += w[k]·x[k]` for the 8 lanes (one SIMD multiply and add per register width).
#[inline(always)]
fn mul_add(s: &mut [f32; LANES], w: &[LeF32; LANES], x: &[f32; LANES]) {
    for k in 0..LANES {
        s[k] += f32_at(&w[k]) * x[k];
    }
}

/// `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`.
#[inline(always)]
pub(crate) fn pairwise_sum(s: [f32; LANES]) -> f32 {
    ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))
}

impl Activation {
    /// The activation of one value (ReLU maps NaN to 0; tanh is `libm::tanhf`, the same on every target).
    #[inline(always)]
    pub fn apply(self, v: f32) -> f32 {
        match self {
            Activation::Identity => v,
            Activation::Relu => {
                if v > 0.0 {
                    v
                } else {
                    0.0
                }
            }
            Activation::Tanh => libm::tanhf(v),
        }
    }
}
