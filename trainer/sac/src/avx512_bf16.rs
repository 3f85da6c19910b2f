//! Matrix products on AVX-512 BF16's `vdpbf16ps` (Zen 4, Sapphire Rapids, Cooper Lake): the
//! arithmetic `bf16` defines, two products per f32 lane and instruction, twice the products per
//! instruction of the FMA kernel's 256-bit `vfmadd`.
//!
//! `vdpbf16ps acc, a, b` adds to each f32 lane i the products of its bf16 pair, the high one
//! first: acc = fma(a[2i+1], b[2i+1], acc), then acc = fma(a[2i], b[2i], acc), each an exact
//! product added with one rounding to nearest even, subnormal operands read as zero and
//! subnormal results flushed, whatever MXCSR says (Intel's SDM; measured bit for bit on Zen 4,
//! `shared/cpu-facts.md`). So packing puts depth 2q in the high half of pair q and 2q + 1 in the
//! low half, and each output element is the FMA kernel's chain over depth 0, 1, 2, ... A depth
//! past the operand (an odd depth) pads A with -0 and B with +0: -0 · (+0) = -0, and
//! c + (-0) = c for every c, so the pad changes no sum, not even the sign of a zero.
//!
//! An 8 x 32 register block (16 accumulators of 16 lanes) over operands packed as pairs: A in
//! bands of 8 rows, B in panels of 32 columns, the depth running over the segments of
//! [`Precision::parts`] one after the other, as the FMA kernel's does. Like AMX's tiles, this
//! kernel is used for `bf16` only where a check at the first product gives the FMA kernel's
//! bits ([`sums_in_the_defined_order`]). Threads split the 32-column panels, never a sum.

pub use crate::bf16::Precision;
use crate::bf16::{self, Part};
use crate::denormals::FlushToZero;
use crate::matmul::{for_column_ranges, store_block, Lines, Mat, OutPtr, Output, Side};
use std::arch::x86_64::*;
use std::cell::RefCell;
use std::sync::OnceLock;

/// Rows of A per register block.
const MR: usize = 8;
/// Columns of B per register block (two 16-lane registers).
const NR: usize = 32;

/// bf16 bits of -0 and +0: A's and B's pad past the depth.
const NEGATIVE_ZERO: u16 = 0x8000;
const POSITIVE_ZERO: u16 = 0x0000;

/// One register block: c (MR x NR) = Σ_q over `pairs` packed pairs of a band of A and a panel of B.
type Block = unsafe fn(usize, *const u32, *const u32, &mut [f32; MR * NR]);

/// Whether this CPU has AVX-512F, AVX-512 BF16 and AVX-512 BW (the packing's 16-bit permutes).
pub fn available() -> bool {
    is_x86_feature_detected!("avx512f") && bf16::available()
}

/// Whether this CPU's `vdpbf16ps` computes the arithmetic `bf16` defines, checked once per
/// process: random products at both precisions, both outputs, an odd depth, subnormal
/// operands among them, against the FMA kernel bit for bit ([`bf16::gives_the_fma_bits`]).
pub fn sums_in_the_defined_order() -> bool {
    static FOLLOWS: OnceLock<bool> = OnceLock::new();
    *FOLLOWS
        .get_or_init(|| available() && crate::fma::available() && bf16::gives_the_fma_bits(matmul))
}

thread_local! {
    /// The packed operands of the last product on this thread (reused buffers).
    static PACKED: RefCell<(Vec<u32>, Vec<u32>)> = Default::default();
}

/// `out (+)= a b`, `out` dense row-major `a.rows x b.cols`. Caller checks `available()`.
pub fn matmul(
    out: &mut [f32],
    output: Output,
    a: Mat<'_>,
    b: Mat<'_>,
    precision: Precision,
    threads: usize,
) {
    assert!(available(), "this CPU has no AVX-512 BF16");
    product(out, output, (a, b), precision, threads, pairs_block);
}

/// [`matmul`] with each register block computed by `block`.
fn product(
    out: &mut [f32],
    output: Output,
    (a, b): (Mat<'_>, Mat<'_>),
    precision: Precision,
    threads: usize,
    block: Block,
) {
    let (m, n) = (a.rows, b.cols);
    assert!(
        out.len() >= m * n && b.rows == a.cols,
        "shapes checked by matmul_with"
    );
    let (parts_a, parts_b) = precision.parts();
    PACKED.with_borrow_mut(|(pa, pb)| {
        let pairs = pack(a, Side::A, parts_a, pa);
        pack(b, Side::B, parts_b, pb);
        let (pa, pb) = (&*pa, &*pb);
        let out = OutPtr(out.as_mut_ptr());
        for_column_ranges(n.div_ceil(NR), threads, |panels| {
            // the add into an accumulated output flushes, as the FMA kernel's does
            let _flush = FlushToZero::enable();
            for panel in panels {
                let b = pb[panel * pairs * NR..].as_ptr();
                let cols = NR.min(n - panel * NR);
                let mut c = [0.0f32; MR * NR];
                for band in 0..m.div_ceil(MR) {
                    // SAFETY: the packed band and panel hold `pairs` pairs of MR and NR lanes;
                    // each range writes only its own panels' columns; shapes were asserted.
                    unsafe {
                        block(pairs, pa[band * pairs * MR..].as_ptr(), b, &mut c);
                        let rows = MR.min(m - band * MR);
                        let start = band * MR * n + panel * NR;
                        store_block(out, output, n, start, (&c, NR), (rows, cols));
                    }
                }
            }
        });
    });
}

/// Packs A (bands of MR rows) or B (panels of NR columns) as pairs along the depth: the u32 of
/// line `lane` of a block at pair q holds the bf16 of depth 2q in its high half and 2q + 1 in its
/// low half, at [block][q][lane]. Each segment of `parts` is its own run of ceil(k / 2) pairs,
/// an odd k ending in the side's pad (whose product -0 changes no sum, so the order of sums is
/// the segments' depths one after the other). Lines past the operand are zero. Returns the
/// pair count of all segments together.
fn pack(m: Mat<'_>, side: Side, parts: &[Part], packed: &mut Vec<u32>) -> usize {
    let lines = Lines::of(m, side);
    let layout = Layout {
        width: match side {
            Side::A => MR,
            Side::B => NR,
        },
        pad: match side {
            Side::A => NEGATIVE_ZERO,
            Side::B => POSITIVE_ZERO,
        },
        segment_pairs: lines.k.div_ceil(2),
        pairs: parts.len() * lines.k.div_ceil(2),
    };
    packed.clear();
    packed.resize(
        lines.outer.div_ceil(layout.width) * layout.pairs * layout.width,
        0,
    );
    if lines.outer == 0 || lines.k == 0 {
        return layout.pairs;
    }
    for (segment, &part) in parts.iter().enumerate() {
        let first = segment * layout.segment_pairs;
        // SAFETY: `matmul` asserted `available()`; both read only elements of `lines` and
        // write only inside `packed`, sized above for every block.
        unsafe {
            // a `Mat` has a unit stride along its rows or its columns
            match lines.k_stride == 1 {
                true => pack_along_k(lines, part, layout, first, packed),
                false => pack_along_outer(lines, part, layout, first, packed),
            }
        }
    }
    layout.pairs
}

/// Where a side's packed pairs go.
#[derive(Clone, Copy)]
struct Layout {
    /// Lines per block (MR or NR).
    width: usize,
    /// The bf16 bits past an odd depth.
    pad: u16,
    /// Pairs per segment, ceil(k / 2).
    segment_pairs: usize,
    /// Pairs per block, all segments.
    pairs: usize,
}

/// [`pack`]'s segment `part` (its pairs from `first` on) for lines that are neighbours along the
/// outer dimension (unit outer stride): for each pair, 16 lines at a time from the rows of its
/// two depths, converted together.
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
unsafe fn pack_along_outer(
    lines: Lines<'_>,
    part: Part,
    layout: Layout,
    first: usize,
    packed: &mut [u32],
) {
    let at_depth = |p: usize, o: usize, mask| match p < lines.k {
        true => _mm512_maskz_loadu_ps(mask, lines.data[p * lines.k_stride + o..].as_ptr()),
        false => _mm512_setzero_ps(),
    };
    let pad = _mm512_set1_epi32(layout.pad as i32);
    for o in (0..lines.outer).step_by(16) {
        let valid = bf16::mask((lines.outer - o).min(16));
        let (block, lane) = (o / layout.width, o % layout.width);
        for q in 0..layout.segment_pairs {
            let mut v = bf16::pairs_of(
                at_depth(2 * q + 1, o, valid),
                at_depth(2 * q, o, valid),
                part,
            );
            if 2 * q + 1 == lines.k {
                v = _mm512_or_si512(v, pad);
            }
            let at = (block * layout.pairs + first + q) * layout.width + lane;
            store_lanes(packed, at, v, valid, layout);
        }
    }
}

/// [`pack`]'s segment `part` (its pairs from `first` on) for lines contiguous along the depth:
/// 16 lines x 32 depths converted line by line, then transposed in registers so that each
/// pair's 16 lines lie in one register.
#[target_feature(enable = "avx512f,avx512bw,avx512bf16")]
unsafe fn pack_along_k(
    lines: Lines<'_>,
    part: Part,
    layout: Layout,
    first: usize,
    packed: &mut [u32],
) {
    for o in (0..lines.outer).step_by(16) {
        let valid = bf16::mask((lines.outer - o).min(16));
        let (block, lane) = (o / layout.width, o % layout.width);
        for k0 in (0..lines.k).step_by(32) {
            let depths = (lines.k - k0).min(32);
            let mut v = [_mm512_setzero_si512(); 16];
            for (line, v) in v.iter_mut().enumerate().take(lines.outer - o) {
                let src = lines.data[(o + line) * lines.outer_stride + k0..].as_ptr();
                let low = _mm512_maskz_loadu_ps(bf16::mask(depths), src);
                // (masked: past a short line's end nothing is read; the address may lie outside it)
                let high = _mm512_maskz_loadu_ps(
                    bf16::mask(depths.saturating_sub(16)),
                    src.wrapping_add(16),
                );
                // the conversion's u32 lane q holds depth 2q low and 2q + 1 high: swap
                *v = _mm512_rol_epi32::<16>(bf16::convert(low, high, part));
            }
            bf16::transpose(&mut v);
            if depths % 2 == 1 {
                // the last pair's low half is the pad (zero so far) in every line
                v[depths / 2] =
                    _mm512_or_si512(v[depths / 2], _mm512_set1_epi32(layout.pad as i32));
            }
            for (q, v) in v.iter().enumerate().take(depths.div_ceil(2)) {
                let at = (block * layout.pairs + first + k0 / 2 + q) * layout.width + lane;
                store_lanes(packed, at, *v, valid, layout);
            }
        }
    }
}

/// Stores the `valid` lanes of 16 consecutive lines' u32 at `at`: in one panel of NR lines, or
/// split over two bands of MR lines (the second band's pair lies `pairs` x MR further on).
#[target_feature(enable = "avx512f")]
unsafe fn store_lanes(packed: &mut [u32], at: usize, v: __m512i, valid: __mmask16, layout: Layout) {
    let mut store = |at: usize, v: __m512i, valid: __mmask16| {
        _mm512_mask_storeu_epi32(packed[at..].as_mut_ptr() as *mut i32, valid, v)
    };
    match layout.width {
        NR => store(at, v, valid),
        _ => {
            store(at, v, valid & 0xff);
            if valid >> MR != 0 {
                let upper_half_down = _mm512_shuffle_i64x2::<0b01_00_11_10>(v, v);
                store(at + layout.pairs * MR, upper_half_down, valid >> MR);
            }
        }
    }
}

/// c (MR x NR) = Σ_q a[q] ⊗ b[q] over `pairs` packed pairs, one `vdpbf16ps` chain per element.
#[target_feature(enable = "avx512f,avx512bf16")]
unsafe fn pairs_block(pairs: usize, a: *const u32, b: *const u32, c: &mut [f32; MR * NR]) {
    let bh = |v: __m512i| std::mem::transmute::<__m512i, __m512bh>(v);
    let mut acc = [[_mm512_setzero_ps(); 2]; MR];
    for q in 0..pairs {
        let b = b.add(q * NR);
        let b0 = bh(_mm512_loadu_si512(b as *const __m512i));
        let b1 = bh(_mm512_loadu_si512(b.add(16) as *const __m512i));
        for (i, row) in acc.iter_mut().enumerate() {
            let ai = bh(_mm512_set1_epi32(*a.add(q * MR + i) as i32));
            row[0] = _mm512_dpbf16_ps(row[0], ai, b0);
            row[1] = _mm512_dpbf16_ps(row[1], ai, b1);
        }
    }
    for (i, row) in acc.iter().enumerate() {
        _mm512_storeu_ps(c.as_mut_ptr().add(i * NR), row[0]);
        _mm512_storeu_ps(c.as_mut_ptr().add(i * NR + 16), row[1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matmul::tests::{cases, reference, Operands, Values};
    use crate::matmul::{Numerics, Workers};

    /// `vdpbf16ps` as Intel's SDM documents it and Zen 4 measured: per lane, the high bf16 of
    /// the pair first, each an exact product added with one rounding, subnormal results flushed.
    /// It runs on any CPU, so the packing and the order are checked where the instruction is not.
    unsafe fn documented_block(pairs: usize, a: *const u32, b: *const u32, c: &mut [f32; MR * NR]) {
        let flush = |x: f32| match x.is_subnormal() {
            true => 0.0f32.copysign(x),
            false => x,
        };
        let halves = |pair: u32| [pair & 0xffff_0000, pair << 16].map(f32::from_bits);
        c.fill(0.0);
        for q in 0..pairs {
            for (i, row) in c.chunks_exact_mut(NR).enumerate() {
                let a = halves(*a.add(q * MR + i));
                for (j, acc) in row.iter_mut().enumerate() {
                    let b = halves(*b.add(q * NR + j));
                    *acc = flush(a[0].mul_add(b[0], *acc));
                    *acc = flush(a[1].mul_add(b[1], *acc));
                }
            }
        }
    }

    /// The kernel's product with `block` against the arithmetic's reference, bit for bit, on
    /// the update's shapes and layouts, both precisions, outputs and thread counts.
    fn gives_the_reference_bits(block: Block) {
        let mut workers = Workers::default();
        for threads in [1, 2] {
            workers.install(threads, || {
                for (shape, layout) in cases() {
                    for values in [Values::Random, Values::Tiny] {
                        let operands = Operands::new(shape, layout, values);
                        let (a, b) = operands.views();
                        for precision in [Precision::Bf16, Precision::Bf16x3] {
                            for output in [Output::Overwrite, Output::Accumulate] {
                                let (mut ours, mut theirs) =
                                    (operands.c0.clone(), operands.c0.clone());
                                product(&mut ours, output, (a, b), precision, threads, block);
                                let numerics = Numerics::Bf16(precision);
                                reference(numerics, &mut theirs, output, a, b);
                                let bits = |c: &[f32]| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                                assert!(bits(&ours) == bits(&theirs), "{threads} threads {shape:?} {layout:?} {values:?} {precision:?} {output:?}");
                            }
                        }
                    }
                }
            });
        }
    }

    /// Whether this CPU packs (the packing converts with AVX-512 BF16); says so when it does not.
    fn packs_here(test: &str) -> bool {
        if !available() {
            eprintln!("{test} skipped: this CPU has no AVX-512 BF16 (vdpbf16ps, and the packing's conversion)");
        }
        available()
    }

    #[test]
    fn the_packed_pairs_in_the_documented_order_give_the_reference_bits() {
        if packs_here("the packing against the documented vdpbf16ps") {
            gives_the_reference_bits(documented_block);
        }
    }

    #[test]
    fn vdpbf16ps_gives_the_reference_bits() {
        if !packs_here("vdpbf16ps against the reference") {
            return;
        }
        gives_the_reference_bits(pairs_block);
        assert!(sums_in_the_defined_order(), "the check at start agrees");
    }

    #[test]
    fn an_odd_depth_keeps_a_negative_zero_sum() {
        // 2^-70 · 2^-60 underflows to -0 (flushed), then -0 + -0 stays -0; a +0 pad after the
        // third product would make it +0
        let a = [-2f32.powi(-70), 0.0, 0.0];
        let b = [2f32.powi(-60), -1.0, -1.0];
        let (a, b) = (Mat::new(&a, 1, 3), Mat::new(&b, 3, 1));
        if !packs_here("the odd depth's -0 sum") {
            return;
        }
        for block in [documented_block, pairs_block] {
            let mut c = [1.0f32];
            product(&mut c, Output::Overwrite, (a, b), Precision::Bf16, 1, block);
            assert_eq!(c[0].to_bits(), (-0.0f32).to_bits());
        }
    }

    #[test]
    fn packing_puts_the_even_depth_in_the_high_half_and_pads_by_side() {
        if !packs_here("the packing's layout") {
            return;
        }
        // small integers are exact in bf16; 3 x 5 with k = 5: pairs (0, 1), (2, 3), (4, pad)
        let data: Vec<f32> = (1..=15).map(|v| v as f32).collect();
        let m = Mat::new(&data, 3, 5);
        let bits = |x: f32| (x.to_bits() >> 16) as u16;
        let mut packed = vec![];
        assert_eq!(pack(m, Side::A, &[Part::Hi], &mut packed), 3);
        assert_eq!(packed.len(), 3 * MR, "one band of MR rows");
        let pair = |high: u16, low: u16| (high as u32) << 16 | low as u32;
        assert_eq!(packed[MR + 1], pair(bits(8.0), bits(9.0)), "row 1, pair 1");
        assert_eq!(
            packed[2 * MR + 2],
            pair(bits(15.0), NEGATIVE_ZERO),
            "row 2's pad"
        );
        assert_eq!(packed[2 * MR + 3], 0, "no row 3");
        // as B (k = 3 rows, 5 columns): column j's depths are rows 0, 1, 2
        assert_eq!(pack(m, Side::B, &[Part::Hi], &mut packed), 2);
        assert_eq!(packed[4], pair(bits(5.0), bits(10.0)), "column 4, pair 0");
        assert_eq!(
            packed[NR + 4],
            pair(bits(15.0), POSITIVE_ZERO),
            "column 4's pad"
        );
        // bf16x3's segments hi, hi, lo: each its own 3 pairs, each odd end padded
        let parts = [Part::Hi, Part::Hi, Part::Lo];
        assert_eq!(pack(m, Side::A, &parts, &mut packed), 9);
        assert_eq!(
            packed[3 * MR],
            pair(bits(1.0), bits(2.0)),
            "segment 1, pair 0"
        );
        assert_eq!(
            packed[5 * MR],
            pair(bits(5.0), NEGATIVE_ZERO),
            "segment 1's pad"
        );
        assert_eq!(
            packed[8 * MR],
            pair(0, NEGATIVE_ZERO),
            "the lo part of 5, then the pad"
        );
        // two bands: row 9 of a 10 x 5 operand lies in band 1, lane 1
        let data: Vec<f32> = (1..=50).map(|v| v as f32).collect();
        assert_eq!(
            pack(Mat::new(&data, 10, 5), Side::A, &[Part::Hi], &mut packed),
            3
        );
        assert_eq!(
            packed[3 * MR + 1],
            pair(bits(46.0), bits(47.0)),
            "band 1, row 9, pair 0"
        );
    }
}
