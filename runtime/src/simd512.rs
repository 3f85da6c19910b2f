//! The AVX-512 kernel: [`crate::dense`]'s summation order with two rows' 8 lanes in one
//! 512-bit register (row o in lanes 0..8, row o + 1 in lanes 8..16), so that one `vmulps` and one
//! `vaddps` (never an FMA) advance two rows, x's chunk broadcast to both halves. The `n mod 8`
//! last inputs are one more chunk whose missing entries are masked loads of +0, as the scalar
//! kernel pads them; each half is reduced as `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`
//! in registers (storing the sums and loading halves back stalled store-to-load forwarding: 5.76
//! µs per Hopper action, against 3.71 with sums in registers, both at sixteen rows).
//! Four rows are computed together (two registers of sums in flight); a short last block
//! repeats its last row (the repeats' sums are dropped).
//!
//! The block loop is written once, over [`RowPairs`] (a register of two rows' lanes): [`Zmm`] is
//! the AVX-512 register, and the tests also run the loop on plain `[f32; 16]` arrays (the same
//! operations in Rust), so its order is checked on CPUs without AVX-512 too.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m512, __mmask16, _mm256_castps_pd, _mm256_loadu_ps, _mm512_abs_ps, _mm512_add_epi32,
    _mm512_add_ps, _mm512_broadcast_f64x4, _mm512_castpd_ps, _mm512_castps256_ps512,
    _mm512_castps_pd, _mm512_cmp_ps_mask, _mm512_insertf64x4, _mm512_loadu_ps, _mm512_loadu_si512,
    _mm512_mask_cmp_ps_mask, _mm512_mask_loadu_ps, _mm512_mask_storeu_epi32, _mm512_mask_storeu_ps,
    _mm512_maskz_compress_epi32, _mm512_maskz_compress_ps, _mm512_maskz_loadu_ps,
    _mm512_maskz_mov_ps, _mm512_mul_ps, _mm512_permute_ps, _mm512_permutex2var_ps,
    _mm512_set1_epi32, _mm512_set1_ps, _mm512_setr_epi32, _mm512_setzero_ps, _mm512_shuffle_f32x4,
    _mm512_storeu_ps, _CMP_GT_OQ, _CMP_LT_OQ, _CMP_NEQ_UQ,
};
use core::sync::atomic::AtomicU8;

use crate::across::Lanes;
use crate::columns::{Entries, GroupJob, Lane};
use crate::dense::{Dense, Overflow, LANES};
use crate::format::Activation;

/// Output rows computed together (the weights stream from L2 in four runs, as in `simd`: 2.78
/// µs per Hopper action on Zen 5, against 3.71 with sixteen); `row_sums` gathers exactly two
/// registers.
const ROWS: usize = 4;
/// Registers of two rows per block.
const PAIRS: usize = ROWS / 2;

/// `avx512_usable()` once known: 0 not yet, 1 no, 2 yes.
static AVX512_USABLE: AtomicU8 = AtomicU8::new(0);

/// Proof that this CPU and its OS run AVX-512F code: only [`Avx512::detect`] makes one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Avx512(());

impl Avx512 {
    /// `Some` if AVX-512F code runs here (see the rule in [`crate::kernel`]).
    pub fn detect() -> Option<Avx512> {
        avx512_usable().then_some(Avx512(()))
    }

    /// `y = act(W x + b)` (see [`forward_pairs`]).
    #[inline(always)]
    pub fn forward(self, layer: &Dense, x: &[f32], y: &mut [f32], overflow: &mut Overflow) {
        // SAFETY: an `Avx512` exists only once `avx512_usable()` held.
        unsafe { forward_avx512(layer, x, y, overflow) }
    }

    /// A group of `size` blocks of a packed layer ([`crate::columns::group_of_size`]) in
    /// 512-bit registers; `false` if a pre-activation is not finite.
    #[inline(always)]
    pub(crate) fn columns_group<const STEPS: usize>(self, job: GroupJob<STEPS>) -> bool {
        // SAFETY: an `Avx512` exists only once `avx512_usable()` held.
        unsafe { columns_avx512(job) }
    }

    /// [`Entries::fill`] with AVX-512's compress: 16 inputs at a time.
    #[inline(always)]
    pub(crate) fn fill_entries<const STEPS: usize>(
        self,
        entries: &mut Entries<STEPS>,
        x: &[f32],
        n: usize,
    ) {
        // SAFETY: an `Avx512` exists only once `avx512_usable()` held.
        unsafe { fill_avx512(entries, x, n) }
    }

    /// The batch kernel ([`crate::across::forward`]) on 16 lanes, one 512-bit register.
    #[inline(always)]
    pub fn forward_across(
        self,
        layer: &Dense,
        x: &[[f32; 16]],
        y: &mut [[f32; 16]],
        overflow: &mut [usize; 16],
    ) {
        // SAFETY: an `Avx512` exists only once `avx512_usable()` held.
        unsafe { across_avx512(layer, x, y, overflow) }
    }
}

/// [`crate::columns::group_of_size`] compiled for AVX-512F.
///
/// # Safety
/// The CPU must run AVX-512F (`avx512_usable()`).
#[target_feature(enable = "avx512f")]
unsafe fn columns_avx512<const STEPS: usize>(job: GroupJob<STEPS>) -> bool {
    // SAFETY: the caller's promise is what `__m512`'s operations need.
    unsafe { crate::columns::group_of_size::<__m512, STEPS>(job) }
}

/// [`Avx512::fill_entries`], compiled for AVX-512F.
///
/// # Safety
/// The CPU must run AVX-512F and POPCNT (`avx512_usable()`).
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn fill_avx512<const STEPS: usize>(entries: &mut Entries<STEPS>, x: &[f32], n: usize) {
    entries.fill_with(x, n, |inputs, first, lane| {
        if inputs.len() > STEPS || first + inputs.len() > u32::MAX as usize {
            debug_assert!(false, "a lane of {} inputs from {first}", inputs.len());
            return 0;
        }
        // SAFETY: the caller's promise, and the lengths just checked.
        unsafe { compress_avx512(inputs, first as u32, lane) }
    });
}

/// The positions (from `first`) and values of the nonzero `inputs`, written to the front of
/// `lane` 16 inputs at a time (compare, compress, masked store); how many.
///
/// # Safety
/// The CPU must run AVX-512F; `inputs.len() <= STEPS` and `first + inputs.len()` fits a `u32`.
#[inline(always)]
unsafe fn compress_avx512<const STEPS: usize>(
    inputs: &[f32],
    first: u32,
    (positions, values): Lane<STEPS>,
) -> usize {
    let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let mut length = 0;
    for (c, chunk) in inputs.chunks(16).enumerate() {
        let present: __mmask16 = ((1u32 << chunk.len()) - 1) as __mmask16;
        // SAFETY: the masked load reads only `chunk`; the masked stores write `kept` slots from
        // `length`, and length + kept <= inputs.len() <= STEPS.
        unsafe {
            let x = _mm512_maskz_loadu_ps(present, chunk.as_ptr());
            let nonzero = _mm512_mask_cmp_ps_mask::<_CMP_NEQ_UQ>(present, x, _mm512_setzero_ps());
            let at = _mm512_add_epi32(iota, _mm512_set1_epi32((first + 16 * c as u32) as i32));
            let kept = nonzero.count_ones() as usize;
            let store: __mmask16 = ((1u32 << kept) - 1) as __mmask16;
            let compressed_at = _mm512_maskz_compress_epi32(nonzero, at);
            let compressed_x = _mm512_maskz_compress_ps(nonzero, x);
            _mm512_mask_storeu_epi32(
                positions.as_mut_ptr().add(length).cast(),
                store,
                compressed_at,
            );
            _mm512_mask_storeu_ps(values.as_mut_ptr().add(length), store, compressed_x);
            length += kept;
        }
    }
    length
}

/// [`crate::across::forward`] compiled for AVX-512F.
///
/// # Safety
/// The CPU must run AVX-512F (`avx512_usable()`).
#[target_feature(enable = "avx512f")]
unsafe fn across_avx512(
    layer: &Dense,
    x: &[[f32; 16]],
    y: &mut [[f32; 16]],
    overflow: &mut [usize; 16],
) {
    // SAFETY: the caller's promise is what `__m512`'s operations need.
    unsafe { crate::across::forward::<16, __m512>(layer, x, y, overflow) }
}

impl Lanes<16> for __m512 {
    #[inline(always)]
    unsafe fn zero() -> Self {
        unsafe { _mm512_setzero_ps() }
    }
    #[inline(always)]
    unsafe fn load(x: &[f32; 16]) -> Self {
        unsafe { _mm512_loadu_ps(x.as_ptr()) }
    }
    #[inline(always)]
    unsafe fn add_product(self, w: f32, x: Self) -> Self {
        unsafe { _mm512_add_ps(self, _mm512_mul_ps(_mm512_set1_ps(w), x)) }
    }
    #[inline(always)]
    unsafe fn add(self, other: Self) -> Self {
        unsafe { _mm512_add_ps(self, other) }
    }
    #[inline(always)]
    unsafe fn lanes(self) -> [f32; 16] {
        let mut out = [0.0; 16];
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), self) };
        out
    }
    #[inline(always)]
    unsafe fn splat(v: f32) -> Self {
        unsafe { _mm512_set1_ps(v) }
    }
    #[inline(always)]
    unsafe fn store(self, out: &mut [f32; 16]) {
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), self) }
    }
    #[inline(always)]
    unsafe fn finish(self, bias: Self, activation: Activation) -> (Self, bool) {
        unsafe {
            let z = _mm512_add_ps(self, bias);
            // |z| < inf is false for an infinity and for NaN
            let finite =
                _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(z), _mm512_set1_ps(f32::INFINITY));
            let y = match activation {
                Activation::Identity => z,
                // z where z > 0, else +0 (NaN and -0 included), as `Activation::apply`
                Activation::Relu => {
                    _mm512_maskz_mov_ps(_mm512_cmp_ps_mask::<_CMP_GT_OQ>(z, _mm512_setzero_ps()), z)
                }
                Activation::Tanh => {
                    let (y, finite) =
                        crate::across::finish_lanes(self.lanes(), bias.lanes(), activation);
                    return (_mm512_loadu_ps(y.as_ptr()), finite);
                }
            };
            (y, finite == 0xffff)
        }
    }
}

/// Whether this CPU and its OS run AVX-512F code (and POPCNT, which every AVX-512 CPU has and
/// the compress counts with).
fn avx512_usable() -> bool {
    let built_in = cfg!(all(target_feature = "avx512f", target_feature = "popcnt"));
    built_in || crate::simd::cached(&AVX512_USABLE, detect_avx512)
}

/// CPUID.1:ECX has OSXSAVE (bit 27) and POPCNT (bit 23), CPUID.(7, 0):EBX has AVX512F (bit 16), and XCR0 enables
/// the SSE, AVX, opmask and ZMM state (bits 1, 2, 5, 6, 7).
fn detect_avx512() -> bool {
    use core::arch::x86_64::{__cpuid, __cpuid_count};
    let osxsave = __cpuid(1).ecx & (1 << 27) != 0;
    let popcnt = __cpuid(1).ecx & (1 << 23) != 0;
    // leaf 7 is read only if the maximum leaf has it
    let avx512f = __cpuid(0).eax >= 7 && __cpuid_count(7, 0).ebx & (1 << 16) != 0;
    // SAFETY: OSXSAVE says the OS enabled XGETBV.
    osxsave && popcnt && avx512f && unsafe { crate::simd::xcr0() } & 0xe6 == 0xe6
}

/// [`forward_pairs`] on AVX-512 registers.
///
/// # Safety
/// The CPU must run AVX-512F (`avx512_usable()`).
#[target_feature(enable = "avx512f")]
unsafe fn forward_avx512(layer: &Dense, x: &[f32], y: &mut [f32], overflow: &mut Overflow) {
    // SAFETY: the caller's promise is what `Zmm`'s operations need.
    unsafe { forward_pairs::<Zmm>(layer, x, y, overflow) }
}

/// A register of two rows' 8 lanes: row o's in lanes 0..8, row o + 1's in lanes 8..16.
///
/// # Safety
/// Its operations may need CPU features: the caller promises that the CPU runs them.
trait RowPairs: Copy {
    /// Every lane +0.
    unsafe fn zero() -> Self;
    /// Lanes 0..8 from `w0[..8]`, lanes 8..16 from `w1[..8]`.
    unsafe fn rows(w0: *const f32, w1: *const f32) -> Self;
    /// The first `tail < 8` values of each row in its half, the other lanes +0 (never read).
    unsafe fn row_tails(w0: *const f32, w1: *const f32, tail: usize) -> Self;
    /// `x[..8]` in both halves.
    unsafe fn twice(x: *const f32) -> Self;
    /// `self + w·x` lane by lane: a multiply, then an add (two roundings).
    unsafe fn add_product(self, w: Self, x: Self) -> Self;
    /// Each row's `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`, rows in register order.
    unsafe fn row_sums(acc: &[Self; PAIRS]) -> [f32; ROWS];
}

/// `y_o = act(Σ_i W[o][i]·x[i] + b_o)` for every row `o`, in the lane order, four rows at a
/// time in registers `R`, each block finished by [`Dense::finish`].
///
/// # Safety
/// The CPU must run `R`'s operations. Slices shorter than the layer make it return without
/// writing.
#[inline(always)]
unsafe fn forward_pairs<R: RowPairs>(
    layer: &Dense,
    x: &[f32],
    y: &mut [f32],
    overflow: &mut Overflow,
) {
    let (n, m) = (layer.inputs, layer.outputs);
    if m == 0 || x.len() < n || y.len() < m || layer.weights.len() < n * m || layer.bias.len() < m {
        return;
    }
    let (full, tail) = (n / LANES, n % LANES);
    let weights = layer.weights.as_ptr().cast::<f32>();
    let x_last: [f32; LANES] = core::array::from_fn(|k| {
        x.get(LANES * full + k)
            .filter(|_| k < tail)
            .map_or(0.0, |v| *v)
    });
    for first in (0..m).step_by(ROWS) {
        // SAFETY: each row index is below `m` and `weights` holds `m` rows of `n` (LE = native) f32.
        let rows: [[*const f32; 2]; PAIRS] = core::array::from_fn(|p| {
            [0, 1].map(|h| unsafe { weights.add((first + 2 * p + h).min(m - 1) * n) })
        });
        let mut acc = [unsafe { R::zero() }; PAIRS];
        for c in 0..full {
            // SAFETY: chunk `c < full` lies inside `x` and inside every row.
            unsafe {
                let xv = R::twice(x.as_ptr().add(LANES * c));
                for (acc, [w0, w1]) in acc.iter_mut().zip(rows) {
                    let w = R::rows(w0.add(LANES * c), w1.add(LANES * c));
                    *acc = acc.add_product(w, xv);
                }
            }
        }
        if tail > 0 {
            // SAFETY: each row's last `tail` values lie inside it; `x_last` has 8 values.
            unsafe {
                let xv = R::twice(x_last.as_ptr());
                for (acc, [w0, w1]) in acc.iter_mut().zip(rows) {
                    let w = R::row_tails(w0.add(LANES * full), w1.add(LANES * full), tail);
                    *acc = acc.add_product(w, xv);
                }
            }
        }
        // SAFETY: as for the sums above.
        let sums = unsafe { R::row_sums(&acc) };
        let block = first..(first + ROWS).min(m);
        if let (Some(y), Some(b)) = (y.get_mut(block.clone()), layer.bias.get(block)) {
            if !layer.finish(sums, b, y) {
                overflow.find(layer, first, x);
            }
        }
    }
}

/// A 512-bit AVX-512 register of two rows' lanes.
#[derive(Clone, Copy)]
struct Zmm(__m512);

impl RowPairs for Zmm {
    #[inline(always)]
    unsafe fn zero() -> Zmm {
        // SAFETY (each method): the caller promises AVX-512F; pointers as the trait documents.
        unsafe { Zmm(_mm512_setzero_ps()) }
    }

    #[inline(always)]
    unsafe fn rows(w0: *const f32, w1: *const f32) -> Zmm {
        unsafe {
            let low = _mm512_castps_pd(_mm512_castps256_ps512(_mm256_loadu_ps(w0)));
            let high = _mm256_castps_pd(_mm256_loadu_ps(w1));
            Zmm(_mm512_castpd_ps(_mm512_insertf64x4::<1>(low, high)))
        }
    }

    #[inline(always)]
    unsafe fn row_tails(w0: *const f32, w1: *const f32, tail: usize) -> Zmm {
        let low = (1u16 << tail) - 1;
        unsafe {
            let v = _mm512_maskz_loadu_ps(low, w0);
            // lane 8 + k reads w1[k]: the register's view of memory starts 8 floats before w1
            // (masked-off lanes are never read)
            Zmm(_mm512_mask_loadu_ps(
                v,
                low << LANES,
                w1.wrapping_sub(LANES),
            ))
        }
    }

    #[inline(always)]
    unsafe fn twice(x: *const f32) -> Zmm {
        unsafe {
            let chunk = _mm256_castps_pd(_mm256_loadu_ps(x));
            Zmm(_mm512_castpd_ps(_mm512_broadcast_f64x4(chunk)))
        }
    }

    #[inline(always)]
    unsafe fn add_product(self, w: Zmm, x: Zmm) -> Zmm {
        unsafe { Zmm(_mm512_add_ps(self.0, _mm512_mul_ps(w.0, x.0))) }
    }

    /// In registers (a store and narrower loads back would stall store-to-load forwarding):
    /// three rounds of a shuffle and an add leave each half's sum in its first lane, and one
    /// two-register permute gathers the four sums.
    #[inline(always)]
    unsafe fn row_sums(acc: &[Zmm; PAIRS]) -> [f32; ROWS] {
        unsafe {
            // lane 2j: s2j + s2j+1; lanes 0, 4: (s0 + s1) + (s2 + s3), (s4 + s5) + (s6 + s7);
            // lane 0 (8): the low (high) row's sum, the adds in the order of the scalar kernel
            let total = acc.map(|Zmm(s)| {
                let pairs = _mm512_add_ps(s, _mm512_permute_ps::<0xb1>(s));
                let quads = _mm512_add_ps(pairs, _mm512_permute_ps::<0x4e>(pairs));
                _mm512_add_ps(quads, _mm512_shuffle_f32x4::<0xb1>(quads, quads))
            });
            // rows 0-3 into lanes 0-3 (index 16 + k: lane k of the second register)
            let rows = [0, 8, 16, 24, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0];
            let index = _mm512_loadu_si512(rows.as_ptr().cast());
            let mut lanes = [0.0f32; 16];
            _mm512_storeu_ps(
                lanes.as_mut_ptr(),
                _mm512_permutex2var_ps(total[0], index, total[1]),
            );
            core::array::from_fn(|k| lanes[k])
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::dense::pairwise_sum;
    use crate::format::Activation;
    use crate::reader::LeF32;
    use std::vec::Vec;

    /// The same register in plain Rust: runs on every CPU.
    #[derive(Clone, Copy)]
    struct Plain([[f32; LANES]; 2]);

    impl RowPairs for Plain {
        unsafe fn zero() -> Plain {
            Plain([[0.0; LANES]; 2])
        }
        unsafe fn rows(w0: *const f32, w1: *const f32) -> Plain {
            Plain([w0, w1].map(|w| core::array::from_fn(|k| unsafe { *w.add(k) })))
        }
        unsafe fn row_tails(w0: *const f32, w1: *const f32, tail: usize) -> Plain {
            let row = |w: *const f32| {
                core::array::from_fn(|k| if k < tail { unsafe { *w.add(k) } } else { 0.0 })
            };
            Plain([row(w0), row(w1)])
        }
        unsafe fn twice(x: *const f32) -> Plain {
            let x = core::array::from_fn(|k| unsafe { *x.add(k) });
            Plain([x, x])
        }
        unsafe fn add_product(self, w: Plain, x: Plain) -> Plain {
            let lane = |h: usize, k: usize| self.0[h][k] + w.0[h][k] * x.0[h][k];
            Plain([0, 1].map(|h| core::array::from_fn(|k| lane(h, k))))
        }
        unsafe fn row_sums(acc: &[Plain; PAIRS]) -> [f32; ROWS] {
            let mut sums = [0.0f32; ROWS];
            let halves = acc.iter().flat_map(|a| a.0);
            for (sum, lanes) in sums.iter_mut().zip(halves) {
                *sum = pairwise_sum(lanes);
            }
            sums
        }
    }

    /// A deterministic value in [-1, 1) (xorshift).
    fn values(count: usize, seed: &mut u32) -> impl Iterator<Item = f32> + '_ {
        (0..count).map(move |_| {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 17;
            *seed ^= *seed << 5;
            (*seed >> 8) as f32 / (1u32 << 23) as f32 - 1.0
        })
    }

    /// The AVX-512 kernel's loop gives the scalar kernel's bits, on plain arrays (every CPU) and
    /// on AVX-512 registers where the CPU has them, for widths with and without a tail and row
    /// counts with short last blocks of odd and even length.
    #[test]
    fn the_pairs_loop_gives_the_scalar_bits() {
        let zmm = Avx512::detect();
        if zmm.is_none() {
            std::eprintln!("the AVX-512 registers not checked: this CPU has no AVX-512F");
        }
        let mut seed = 0x2545_f491;
        for (n, m) in [
            (15, 256),
            (256, 256),
            (256, 3),
            (7, 17),
            (8, 16),
            (1, 1),
            (33, 31),
        ] {
            let weights: Vec<LeF32> = values(n * m, &mut seed).map(f32::to_le_bytes).collect();
            let bias: Vec<LeF32> = values(m, &mut seed).map(f32::to_le_bytes).collect();
            let layer = Dense {
                inputs: n,
                outputs: m,
                weights: &weights,
                bias: &bias,
                activation: Activation::Relu,
            };
            let x: Vec<f32> = values(n, &mut seed).map(|v| v * 4.0).collect();
            let (mut scalar, mut plain, mut wide) = ([0.0f32; 256], [0.0f32; 256], [0.0f32; 256]);
            let mut overflow = Overflow::NONE;
            layer.forward_scalar(&x, &mut scalar[..m], &mut overflow);
            // SAFETY: `Plain` needs no CPU feature.
            unsafe { forward_pairs::<Plain>(&layer, &x, &mut plain[..m], &mut overflow) };
            let bits = |y: &[f32]| y.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&plain),
                bits(&scalar),
                "plain arrays, {n} inputs, {m} rows"
            );
            if let Some(zmm) = zmm {
                zmm.forward(&layer, &x, &mut wide[..m], &mut overflow);
                assert_eq!(bits(&wide), bits(&scalar), "AVX-512, {n} inputs, {m} rows");
            }
            assert!(overflow.result().is_ok());
        }
    }
}
