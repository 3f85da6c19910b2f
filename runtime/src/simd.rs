//! The AVX kernel: [`crate::dense`]'s summation order with a row's 8 lanes in one 256-bit
//! register. Per 8 inputs: `vmulps` then `vaddps` (never an FMA, whatever the build enables),
//! the `n mod 8` last inputs as one more chunk whose missing entries are masked loads of +0
//! (as the scalar kernel pads them), and the lanes reduced with `vhaddps` as
//! `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`. Four rows are computed together, so
//! four independent sums are in flight (the weights stream from L2 in four runs: 4-7% faster
//! than eight on Zen 5, twelve slower still); a short last block repeats its last row.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m256, __m256i, _mm256_add_ps, _mm256_castps256_ps128, _mm256_extractf128_ps, _mm256_hadd_ps,
    _mm256_loadu_ps, _mm256_maskload_ps, _mm256_mul_ps, _mm256_setr_epi32, _mm256_setzero_ps,
    _mm_add_ps, _mm_storeu_ps,
};
use core::sync::atomic::{AtomicU8, Ordering};

use crate::dense::{Dense, Overflow, LANES};

/// Output rows computed together.
const ROWS: usize = 4;

/// `avx_usable()` once known: 0 not yet, 1 no, 2 yes.
static AVX_USABLE: AtomicU8 = AtomicU8::new(0);

/// Proof that this CPU and its OS run AVX code: only [`Avx::detect`] makes one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Avx(());

impl Avx {
    /// `Some` if AVX code runs here (see the rule in [`crate::kernel`]).
    pub fn detect() -> Option<Avx> {
        avx_usable().then_some(Avx(()))
    }

    /// `y = act(W x + b)` (see [`forward_avx`]).
    #[inline(always)]
    pub fn forward(self, layer: &Dense, x: &[f32], y: &mut [f32], overflow: &mut Overflow) {
        // SAFETY: an `Avx` exists only once `avx_usable()` held.
        unsafe { forward_avx(layer, x, y, overflow) }
    }
}

/// Whether this CPU and its OS run AVX code.
fn avx_usable() -> bool {
    cfg!(target_feature = "avx") || cached(&AVX_USABLE, detect_avx)
}

/// `detect()`, computed once and kept in `known` (0 not yet, 1 no, 2 yes).
pub(crate) fn cached(known: &AtomicU8, detect: fn() -> bool) -> bool {
    match known.load(Ordering::Relaxed) {
        0 => {
            let found = detect();
            known.store(if found { 2 } else { 1 }, Ordering::Relaxed);
            found
        }
        known => known == 2,
    }
}

/// CPUID.1:ECX has OSXSAVE (bit 27) and AVX (bit 28), and XCR0 enables SSE and AVX state (bits 1, 2).
fn detect_avx() -> bool {
    let ecx = core::arch::x86_64::__cpuid(1).ecx;
    let (osxsave, avx) = (ecx & (1 << 27) != 0, ecx & (1 << 28) != 0);
    // SAFETY: OSXSAVE says the OS enabled XGETBV.
    osxsave && avx && unsafe { xcr0() } & 0b110 == 0b110
}

/// The XCR0 register (which register state the OS saves).
///
/// # Safety
/// The CPU must support XGETBV (CPUID.1:ECX.OSXSAVE).
#[target_feature(enable = "xsave")]
pub(crate) unsafe fn xcr0() -> u64 {
    core::arch::x86_64::_xgetbv(0)
}

/// `y_o = act(Σ_i W[o][i]·x[i] + b_o)` for every row `o`, in the lane order, four rows at a
/// time, each finished by [`Dense::finish`].
///
/// # Safety
/// The CPU must run AVX (`avx_usable()`). Slices shorter than the layer make it return
/// without writing.
#[target_feature(enable = "avx")]
unsafe fn forward_avx(layer: &Dense, x: &[f32], y: &mut [f32], overflow: &mut Overflow) {
    let (n, m) = (layer.inputs, layer.outputs);
    if m == 0 || x.len() < n || y.len() < m || layer.weights.len() < n * m || layer.bias.len() < m {
        return;
    }
    let (full, tail) = (n / LANES, n % LANES);
    let mask = tail_mask(tail);
    let weights = layer.weights.as_ptr().cast::<f32>();
    // SAFETY: `x` has `n = LANES * full + tail` values; the masked load reads only `tail` of them.
    let x_tail = unsafe { _mm256_maskload_ps(x.as_ptr().add(LANES * full), mask) };
    for first in (0..m).step_by(ROWS) {
        // SAFETY: each row index is below `m` and `weights` holds `m` rows of `n` (LE = native) f32.
        let rows: [*const f32; ROWS] =
            core::array::from_fn(|j| unsafe { weights.add((first + j).min(m - 1) * n) });
        let mut acc = [_mm256_setzero_ps(); ROWS];
        for c in 0..full {
            // SAFETY: chunk `c < full` lies inside `x` and inside every row.
            unsafe {
                let xv = _mm256_loadu_ps(x.as_ptr().add(LANES * c));
                for (acc, row) in acc.iter_mut().zip(rows) {
                    let w = _mm256_loadu_ps(row.add(LANES * c));
                    *acc = _mm256_add_ps(*acc, _mm256_mul_ps(w, xv));
                }
            }
        }
        if tail > 0 {
            for (acc, row) in acc.iter_mut().zip(rows) {
                // SAFETY: the masked load reads only the row's last `tail` values.
                let w = unsafe { _mm256_maskload_ps(row.add(LANES * full), mask) };
                *acc = _mm256_add_ps(*acc, _mm256_mul_ps(w, x_tail));
            }
        }
        let block = first..(first + ROWS).min(m);
        if let (Some(y), Some(b)) = (y.get_mut(block.clone()), layer.bias.get(block)) {
            if !layer.finish(reduce(&acc), b, y) {
                overflow.find(layer, first, x);
            }
        }
    }
}

/// Lanes `0..tail` set (loaded), the others clear (read as +0).
#[target_feature(enable = "avx")]
fn tail_mask(tail: usize) -> __m256i {
    let on = |k: usize| if k < tail { -1 } else { 0 };
    _mm256_setr_epi32(on(0), on(1), on(2), on(3), on(4), on(5), on(6), on(7))
}

/// Each register's `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`.
#[target_feature(enable = "avx")]
fn reduce(acc: &[__m256; ROWS]) -> [f32; ROWS] {
    let mut out = [0.0f32; ROWS];
    for (out, acc) in out
        .as_chunks_mut::<4>()
        .0
        .iter_mut()
        .zip(acc.as_chunks::<4>().0)
    {
        // hadd(a, b) = [a0+a1, a2+a3, b0+b1, b2+b3 | a4+a5, a6+a7, b4+b5, b6+b7], so after two
        // rounds the low half holds (s0+s1)+(s2+s3) and the high half (s4+s5)+(s6+s7) of each.
        let pairs01 = _mm256_hadd_ps(acc[0], acc[1]);
        let pairs23 = _mm256_hadd_ps(acc[2], acc[3]);
        let quads = _mm256_hadd_ps(pairs01, pairs23);
        let sums = _mm_add_ps(
            _mm256_castps256_ps128(quads),
            _mm256_extractf128_ps(quads, 1),
        );
        // SAFETY: `out` is a 4-float chunk.
        unsafe { _mm_storeu_ps(out.as_mut_ptr(), sums) };
    }
    out
}
