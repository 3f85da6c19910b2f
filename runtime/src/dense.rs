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
//! without changing a single bit. Four output rows are computed together to keep 4 x 8
//! independent sums in flight (latency hiding only: each row's order is still the one above).

use crate::format::Activation;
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

    /// Writes `act(W x + b)` into `y[..outputs]`, reading `x[..inputs]`.
    ///
    /// Slices shorter than the layer are computed only as far as they reach (never a panic);
    /// `Policy` always passes buffers of `MAX_WIDTH`, and parsing bounds every width by it.
    #[inline(always)]
    pub fn forward(&self, x: &[f32], y: &mut [f32]) {
        let x = x.get(..self.inputs).unwrap_or(&[]);
        let y = y.get_mut(..self.outputs).unwrap_or(&mut []);
        let row_len = self.inputs.max(1);
        let block_len = ROW_BLOCK * row_len;

        let weight_blocks = self.weights.chunks_exact(block_len);
        let bias_blocks = self.bias.chunks_exact(ROW_BLOCK);
        let mut y_blocks = y.chunks_exact_mut(ROW_BLOCK);
        let (weight_rest, bias_rest) = (weight_blocks.remainder(), bias_blocks.remainder());
        for ((w, b), y) in weight_blocks.zip(bias_blocks).zip(&mut y_blocks) {
            let rows =
                core::array::from_fn(|r| w.get(r * row_len..(r + 1) * row_len).unwrap_or(&[]));
            let sums: [f32; ROW_BLOCK] = dot_rows(rows, x);
            for ((y, s), b) in y.iter_mut().zip(sums).zip(b) {
                *y = self.activation.apply(s + f32_at(b));
            }
        }
        let rows = weight_rest.chunks_exact(row_len);
        for ((w, b), y) in rows.zip(bias_rest).zip(y_blocks.into_remainder()) {
            let [s] = dot_rows([w], x);
            *y = self.activation.apply(s + f32_at(b));
        }
    }
}

/// `Σ_i row[i]·x[i]` for each of `R` rows, in the lane order of the module docs.
#[inline(always)]
fn dot_rows<const R: usize>(rows: [&[LeF32]; R], x: &[f32]) -> [f32; R] {
    let (x_chunks, x_tail) = x.as_chunks::<LANES>();
    let rows = rows.map(|row| row.as_chunks::<LANES>());
    let mut lanes = [[0.0f32; LANES]; R];
    for (c, xs) in x_chunks.iter().enumerate() {
        for (lane, (chunks, _)) in lanes.iter_mut().zip(&rows) {
            if let Some(ws) = chunks.get(c) {
                for ((s, w), x) in lane.iter_mut().zip(ws).zip(xs) {
                    *s += f32_at(w) * x;
                }
            }
        }
    }
    for (lane, (_, tail)) in lanes.iter_mut().zip(&rows) {
        for ((s, w), x) in lane.iter_mut().zip(*tail).zip(x_tail) {
            *s += f32_at(w) * x;
        }
    }
    lanes.map(pairwise_sum)
}

/// `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`.
#[inline(always)]
fn pairwise_sum(s: [f32; LANES]) -> f32 {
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
