//! The bf16 arithmetic of `matmul = bf16 | bf16x3`, defined by its numbers and not by a kernel:
//!
//! - every operand is rounded to bf16 ([`round`]: nearest even, subnormals to signed zero, NaN
//!   kept quiet), so every product of two operands is exact in f32;
//! - each output element sums its products in f32 in one order, k = 0, 1, 2, ... from +0, each
//!   add rounded to nearest even with subnormal results flushed to zero, and is then added to
//!   the output once when the product accumulates;
//! - `bf16x3` splits x = hi + lo (hi = bf16(x), lo = bf16(x - hi); x - hi is exact in f32) and
//!   sums the three segments hi·hi, then hi·lo, then lo·hi, one after the other along k.
//!
//! Any kernel that produces that order gives the same bits: `fma` (a fused multiply-add on
//! bf16-valued operands is one rounded add) on any CPU with AVX2 and FMA, `avx512_bf16`'s
//! `vdpbf16ps` and `amx`'s tiles (each used only where [`gives_the_fma_bits`] passes at start).
//!
//! This file also packs one operand of a product `C = A B` into AMX tiles, converted on the fly
//! from the f32 master copy (AVX-512 BF16 `vcvtne2ps2bf16`, the same rounding as [`round`]).
//!
//! A tile is 16 rows of 64 bytes; here always 16 x 16 `u32`, each `u32` a pair of bf16 that are
//! neighbours along k (the lower half the even k). An A tile holds rows i, pair-columns q
//! (16 rows x 32 k); a B tile holds pair-rows q, columns j (the VNNI layout). Both come from the
//! same "pair block" P[o][q] of the operand seen as `outer x k` (A: outer = rows, B: outer =
//! columns), stored as is for A and transposed for B. For `bf16x3` A is packed as
//! [hi | hi | lo] and B as [hi ; lo ; hi] along k.

use crate::matmul::{Lines, Mat, Output, Side};
use std::arch::x86_64::*;

/// `u32` pairs per tile row, and rows per tile.
pub const TILE: usize = 16;
/// k values per tile (16 pairs).
pub const TILE_K: usize = 32;

/// Which bf16 part of an f32 value (x ≈ hi + lo).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// bf16(x).
    Hi,
    /// bf16(x - bf16(x)).
    Lo,
}

/// The two bf16 precisions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// One bf16 product per term (8 significant bits per operand).
    Bf16,
    /// hi·hi + hi·lo + lo·hi of the split x = hi + lo (about 16 significant bits).
    Bf16x3,
}

impl Precision {
    /// The k-segments of A and of B whose product is this precision's sum.
    pub(crate) fn parts(self) -> (&'static [Part], &'static [Part]) {
        match self {
            Precision::Bf16 => (&[Part::Hi], &[Part::Hi]),
            Precision::Bf16x3 => (
                &[Part::Hi, Part::Hi, Part::Lo],
                &[Part::Hi, Part::Lo, Part::Hi],
            ),
        }
    }
}

/// bf16(x) as an f32: round to nearest even, subnormals to signed zero, NaN kept quiet (what
/// AVX-512 BF16's `vcvtne2ps2bf16` does, whatever MXCSR says).
pub fn round(x: f32) -> f32 {
    let bits = x.to_bits();
    // masks, not branches, so that conversion loops vectorise
    let mask = |condition: bool| 0u32.wrapping_sub(condition as u32);
    let nan = mask(bits & 0x7fff_ffff > 0x7f80_0000);
    let zero_or_subnormal = mask(bits & 0x7f80_0000 == 0);
    let nearest_even = bits.wrapping_add(0x7fff + ((bits >> 16) & 1));
    let rounded = (nearest_even & !nan & !zero_or_subnormal)
        | ((bits | 0x0040_0000) & nan)
        | (bits & 0x8000_0000 & zero_or_subnormal);
    f32::from_bits(rounded & 0xffff_0000)
}

/// The bf16 part `part` of x (x ≈ hi + lo).
pub fn part(x: f32, part: Part) -> f32 {
    let hi = round(x);
    match part {
        Part::Hi => hi,
        // x - hi is exact for normal x; for subnormal x, hi = 0 and bf16(x) flushes
        Part::Lo => round(x - hi),
    }
}

/// A bf16 kernel's product: `out (+)= a b` at a precision, on some threads.
pub(crate) type Product = fn(&mut [f32], Output, Mat<'_>, Mat<'_>, Precision, usize);

/// Whether `product` computes this arithmetic on this machine: random products at both
/// precisions and both outputs, an odd depth, magnitudes down to subnormal products and sums,
/// against the FMA kernel bit for bit (the check a kernel passes at start before `bf16` uses it).
pub(crate) fn gives_the_fma_bits(product: Product) -> bool {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut random = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let unit = (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0;
        // magnitudes from 2^-136 to 2^2: subnormal and tiny products and sums among them
        unit * 2f32.powi((state % 139) as i32 - 136)
    };
    let (m, k, n) = (40, 69, 36);
    let (a, b): (Vec<f32>, Vec<f32>) = (
        (0..m * k).map(|_| random()).collect(),
        (0..k * n).map(|_| random()).collect(),
    );
    let c0: Vec<f32> = (0..m * n).map(|_| random()).collect();
    let (a, b) = (Mat::new(&a, m, k), Mat::new(&b, k, n));
    let same = |precision, output| {
        let (mut theirs, mut fma) = (c0.clone(), c0.clone());
        product(&mut theirs, output, a, b, precision, 1);
        let numerics = crate::fma::Numerics::Bf16(precision);
        crate::fma::matmul(&mut fma, output, a, b, numerics, 1);
        theirs
            .iter()
            .zip(&fma)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    };
    [Precision::Bf16, Precision::Bf16x3]
        .into_iter()
        .all(|precision| {
            [Output::Overwrite, Output::Accumulate]
                .into_iter()
                .all(|output| same(precision, output))
        })
}

/// An operand converted to bf16 tiles, ordered [outer block][k block], each `TILE x TILE` u32.
#[derive(Clone, Debug, Default)]
pub struct Packed {
    tiles: Vec<u32>,
    /// k blocks per outer block (parts x ceil(k / 32)).
    pub k_tiles: usize,
}

impl Packed {
    /// The first tile of outer block `ob` (its k tiles follow, `TILE * TILE` u32 apart).
    pub fn block(&self, ob: usize) -> *const u32 {
        self.tiles[ob * self.k_tiles * TILE * TILE..].as_ptr()
    }
}

/// Whether this CPU converts with AVX-512 BF16 and permutes 16-bit lanes (AVX-512 BW).
pub fn available() -> bool {
    is_x86_feature_detected!("avx512bf16") && is_x86_feature_detected!("avx512bw")
}

/// Packs `m` (A or B of a product) with the k-segments `parts` into `packed`, padding the outer
/// dimension to `outer_blocks` tiles and k to whole tiles with zeros. Caller checks `available()`.
pub fn pack(m: Mat<'_>, side: Side, parts: &[Part], outer_blocks: usize, packed: &mut Packed) {
    let lines = Lines::of(m, side);
    assert!(outer_blocks * TILE >= lines.outer, "too few outer blocks");
    let k_blocks = lines.k.div_ceil(TILE_K);
    packed.k_tiles = parts.len() * k_blocks;
    // every tile is written in full: no clearing
    // and the buffer only grows (a shorter product leaves the tail unused, untouched)
    let len = outer_blocks * packed.k_tiles * TILE * TILE;
    if packed.tiles.len() < len {
        packed.tiles.resize(len, 0);
    }
    let mut tile = 0;
    for ob in 0..outer_blocks {
        for &part in parts {
            for kb in 0..k_blocks {
                let dst = &mut packed.tiles[tile * TILE * TILE..(tile + 1) * TILE * TILE];
                // SAFETY: `available()` was checked by the caller; `pair_block` reads only
                // elements inside `lines` (masked loads) and writes the 256 u32 of `dst`.
                unsafe { pair_block(lines, ob, kb, part, side, dst) };
                tile += 1;
            }
        }
    }
}

/// Writes the whole tile of outer block `ob`, k block `kb`: P[o][q] for A, P[q][o] for B.
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
unsafe fn pair_block(
    lines: Lines<'_>,
    ob: usize,
    kb: usize,
    part: Part,
    side: Side,
    dst: &mut [u32],
) {
    let o0 = ob * TILE;
    let k0 = kb * TILE_K;
    let outer = lines.outer.saturating_sub(o0).min(TILE);
    let ks = lines.k - k0;
    let mut v = [_mm512_setzero_si512(); TILE];
    let rows_of_p = lines.k_stride == 1 || lines.outer_stride != 1;
    if rows_of_p {
        // One line o: 32 consecutive k, i.e. row o of P.
        let mut gathered = [0.0f32; TILE_K];
        for (o, v) in v.iter_mut().enumerate().take(outer) {
            let src = if lines.k_stride == 1 {
                lines.data[(o0 + o) * lines.outer_stride + k0..].as_ptr()
            } else {
                for (p, g) in gathered.iter_mut().enumerate().take(ks.min(TILE_K)) {
                    *g = lines.at(o0 + o, k0 + p);
                }
                gathered.as_ptr()
            };
            let lo = _mm512_maskz_loadu_ps(mask(ks), src);
            let hi = _mm512_maskz_loadu_ps(mask(ks.saturating_sub(16)), src.wrapping_add(16));
            *v = convert(lo, hi, part);
        }
    } else if outer > 0 {
        // Contiguous along outer: for pair q, 16 lines at k = 2q and 2q + 1, i.e. column q of P.
        let lanes = mask(outer);
        for (q, v) in v.iter_mut().enumerate().take(ks.div_ceil(2)) {
            let line = |p: usize| match p < ks {
                true => _mm512_maskz_loadu_ps(
                    lanes,
                    lines.data[(k0 + p) * lines.k_stride + o0..].as_ptr(),
                ),
                false => _mm512_setzero_ps(),
            };
            *v = pairs_of(line(2 * q), line(2 * q + 1), part);
        }
    }
    // v holds rows of P (or its columns); A tiles are P, B tiles are P transposed
    if rows_of_p == (side == Side::B) {
        transpose(&mut v);
    }
    assert_eq!(dst.len(), TILE * TILE, "one tile");
    for (row, v) in v.iter().enumerate() {
        _mm512_storeu_si512(dst.as_mut_ptr().add(row * TILE) as *mut __m512i, *v);
    }
}

/// 16 pairs of bf16 parts: u32 lane j holds the `part` of `high[j]` in its upper 16 bits and of
/// `low[j]` in its lower 16 bits.
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
pub(crate) unsafe fn pairs_of(low: __m512, high: __m512, part: Part) -> __m512i {
    // 16-bit lane 2j takes low's value j (lane j of the conversion), lane 2j + 1 high's (16 + j)
    let interleave = _mm512_set_epi16(
        31, 15, 30, 14, 29, 13, 28, 12, 27, 11, 26, 10, 25, 9, 24, 8, 23, 7, 22, 6, 21, 5, 20, 4,
        19, 3, 18, 2, 17, 1, 16, 0,
    );
    _mm512_permutexvar_epi16(interleave, convert(low, high, part))
}

/// Transposes 16 x 16 u32 in registers: four butterfly stages, each swapping bit s of the row
/// index with bit s of the column index (s = 8, 4, 2, 1).
#[target_feature(enable = "avx512f")]
pub(crate) unsafe fn transpose(v: &mut [__m512i; TILE]) {
    for s in [8, 4, 2, 1] {
        // low row i (bit s clear) keeps its columns with bit s clear and takes row i + s's
        // columns c - s for c with bit s set; the high row the other way round
        let index = |high: bool| {
            let lanes: [i32; TILE] = std::array::from_fn(|c| match (c & s == 0, high) {
                (true, false) => c as i32,
                (false, false) => (TILE + c - s) as i32,
                (true, true) => (c + s) as i32,
                (false, true) => (TILE + c) as i32,
            });
            _mm512_loadu_si512(lanes.as_ptr() as *const __m512i)
        };
        let (low, high) = (index(false), index(true));
        for i in (0..TILE).filter(|i| i & s == 0) {
            let (a, b) = (v[i], v[i + s]);
            v[i] = _mm512_permutex2var_epi32(a, low, b);
            v[i + s] = _mm512_permutex2var_epi32(a, high, b);
        }
    }
}

/// 32 bf16 (as 16-bit lanes: `lo`'s 16 values, then `hi`'s) of the chosen part.
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
pub(crate) unsafe fn convert(lo: __m512, hi: __m512, part: Part) -> __m512i {
    let rounded: __m512i = std::mem::transmute(_mm512_cvtne2ps_pbh(hi, lo));
    if part == Part::Hi {
        return rounded;
    }
    // bf16 -> f32 is exact: the 16 bits become the top of the f32.
    let widen =
        |half: __m256i| _mm512_castsi512_ps(_mm512_slli_epi32(_mm512_cvtepu16_epi32(half), 16));
    let lo_hi = widen(_mm512_castsi512_si256(rounded));
    let hi_hi = widen(_mm512_extracti64x4_epi64::<1>(rounded));
    std::mem::transmute(_mm512_cvtne2ps_pbh(
        _mm512_sub_ps(hi, hi_hi),
        _mm512_sub_ps(lo, lo_hi),
    ))
}

/// The first `valid` of 16 lanes (all 16 from 16 on).
pub(crate) fn mask(valid: usize) -> __mmask16 {
    if valid >= 16 {
        0xffff
    } else {
        ((1u32 << valid) - 1) as __mmask16
    }
}

/// The AVX-512 BF16 conversion `pack` uses, applied to 16 values (for the test against [`round`]).
#[cfg(test)]
fn converted(x: [f32; 16]) -> [f32; 16] {
    assert!(available(), "this CPU has no AVX-512 BF16");
    // SAFETY: guarded by `available()`; loads 16 f32 from `x`.
    let bits: [u16; 32] = unsafe {
        let lanes = _mm512_loadu_ps(x.as_ptr());
        std::mem::transmute(convert(lanes, lanes, Part::Hi))
    };
    std::array::from_fn(|i| f32::from_bits((bits[i] as u32) << 16))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_is_to_nearest_even_with_subnormals_flushed() {
        let ulp = 2f32.powi(-7); // bf16 spacing in [1, 2)
        let tie = "tie goes to the even neighbour";
        assert_eq!(round(1.0 + ulp / 2.0), 1.0, "{tie}");
        assert_eq!(round(1.0 + 1.5 * ulp), 1.0 + 2.0 * ulp, "{tie}");
        assert_eq!(
            round(1.0 + ulp / 2.0 + 2f32.powi(-20)),
            1.0 + ulp,
            "above the tie rounds up"
        );
        assert_eq!(round(-3.0), -3.0);
        assert_eq!(round(f32::INFINITY), f32::INFINITY);
        assert_eq!(
            round(f32::MAX),
            f32::INFINITY,
            "rounds up past the largest bf16"
        );
        assert!(round(f32::NAN).is_nan());
        let subnormal = f32::MIN_POSITIVE / 4.0;
        assert_eq!(round(-subnormal).to_bits(), (-0.0f32).to_bits());
        assert_eq!(round(f32::MIN_POSITIVE), f32::MIN_POSITIVE);
        assert_eq!(part(subnormal, Part::Lo), 0.0);
        let x = 1.0 + 3.0 * 2f32.powi(-10);
        assert_eq!(
            part(x, Part::Hi) + part(x, Part::Lo),
            x,
            "hi + lo is x here"
        );
    }

    #[test]
    fn the_avx512_conversion_is_the_defined_rounding() {
        if !available() {
            eprintln!("skipped: this CPU has no AVX-512 BF16 (the AMX packing's conversion)");
            return;
        }
        let mut state = 0x9e37_79b9_u32;
        let mut specials = vec![
            0.0,
            -0.0,
            f32::MIN_POSITIVE / 3.0,
            f32::MAX,
            f32::NAN,
            -f32::INFINITY,
        ];
        for _ in 0..(1 << 16) {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            specials.push(f32::from_bits(state));
        }
        for chunk in specials.chunks_exact(16) {
            let x: [f32; 16] = chunk.try_into().unwrap();
            // NaN's payload is no part of the arithmetic: a NaN need only stay a NaN
            let bits = |v: f32| {
                if v.is_nan() {
                    f32::NAN.to_bits()
                } else {
                    v.to_bits()
                }
            };
            let ours = x.map(|v| bits(round(v)));
            assert_eq!(converted(x).map(bits), ours, "{x:?}");
        }
    }

    #[test]
    fn packing_lays_out_a_rows_and_b_columns_in_pairs() {
        if !available() {
            eprintln!("skipped: this CPU has no AVX-512 BF16");
            return;
        }
        // small integers are exact in bf16, so the tile holds them unchanged
        let (rows, cols) = (5, 3);
        let data: Vec<f32> = (0..rows * cols).map(|v| v as f32).collect();
        let m = Mat::new(&data, rows, cols);
        let value =
            |t: u32, high: bool| f32::from_bits(if high { t & 0xffff_0000 } else { t << 16 });
        for (view, side) in [
            (m, Side::A),
            (m.t(), Side::A),
            (m, Side::B),
            (m.t(), Side::B),
        ] {
            let mut packed = Packed::default();
            pack(view, side, &[Part::Hi], 1, &mut packed);
            let (outer, k) = match side {
                Side::A => (view.rows, view.cols),
                Side::B => (view.cols, view.rows),
            };
            for o in 0..TILE {
                for p in 0..TILE_K {
                    let (q, high) = (p / 2, p % 2 == 1);
                    let t = match side {
                        Side::A => packed.tiles[o * TILE + q],
                        Side::B => packed.tiles[q * TILE + o],
                    };
                    let expected = match (o < outer && p < k, side) {
                        (false, _) => 0.0,
                        (true, Side::A) => view.at(o, p),
                        (true, Side::B) => view.at(p, o),
                    };
                    assert_eq!(value(t, high), expected, "{side:?} o {o} k {p}");
                }
            }
        }
    }
}
