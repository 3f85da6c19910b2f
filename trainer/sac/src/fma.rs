//! Matrix products on 256-bit fused multiply-adds (AVX2 + FMA, which every x86-64 CPU this
//! project lands on has): a 6 x 16 register-blocked kernel over packed operands.
//!
//! Each output element is one chain c = fma(a_p, b_p, c) over p = 0, 1, ..., k - 1 from c = +0,
//! added to the output once when accumulating. In f32 that is the sum the AVX-512 kernel
//! computes, so f32 products have the same bits on CPUs with and without AVX-512. In bf16 the
//! operands are rounded while packing (`bf16::part`), every product is exact, and each fused
//! multiply-add is one rounded f32 add: the arithmetic `bf16` defines (AMX's tiles are used for
//! it only where a check shows they give these bits).
//! Threads split the 16-column panels of the output, never a sum.

use crate::bf16::{self, Part, Precision};
use crate::denormals::FlushToZero;
use crate::matmul::{for_column_ranges, store_block, Lines, Mat, OutPtr, Output, Side};
use std::arch::x86_64::*;
use std::cell::RefCell;

/// Rows of A per register block.
const MR: usize = 6;
/// Columns of B per register block (two 8-lane registers).
const NR: usize = 16;

/// What the kernel multiplies: the f32 operands as they are, or their bf16 parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Numerics {
    /// f32 operands (the AVX-512 kernel's bits).
    F32,
    /// bf16 operands at the given precision (the arithmetic of `bf16`), subnormals flushed.
    Bf16(Precision),
}

impl Numerics {
    /// The k-segments of A and of B: bf16 parts ([`Precision::parts`]), or None for the f32
    /// values themselves (one segment).
    pub(crate) fn parts(self) -> (Option<&'static [Part]>, Option<&'static [Part]>) {
        match self {
            Numerics::F32 => (None, None),
            Numerics::Bf16(precision) => {
                let (a, b) = precision.parts();
                (Some(a), Some(b))
            }
        }
    }
}

/// Segment `s` of an operand with k-segments `parts` (see [`Numerics::parts`]).
pub(crate) fn segment(parts: Option<&[Part]>, s: usize) -> Option<Part> {
    parts.map(|parts| parts[s])
}

/// How many k-segments an operand with `parts` has.
pub(crate) fn segment_count(parts: Option<&[Part]>) -> usize {
    parts.map_or(1, <[Part]>::len)
}

/// Whether this CPU runs the kernel (AVX2 and FMA).
pub fn available() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}

thread_local! {
    /// The packed operands of the last product on this thread (reused buffers).
    static PACKED: RefCell<(Vec<f32>, Vec<f32>)> = Default::default();
}

/// `out (+)= a b`, `out` dense row-major `a.rows x b.cols`. Caller checks `available()`.
pub fn matmul(
    out: &mut [f32],
    output: Output,
    a: Mat<'_>,
    b: Mat<'_>,
    numerics: Numerics,
    threads: usize,
) {
    let (m, n) = (a.rows, b.cols);
    assert!(
        out.len() >= m * n && b.rows == a.cols,
        "shapes checked by matmul_with"
    );
    assert!(available(), "this CPU has no AVX2 and FMA");
    let (parts_a, parts_b) = numerics.parts();
    PACKED.with_borrow_mut(|(pa, pb)| {
        let depth = pack(a, Side::A, parts_a, pa);
        pack(b, Side::B, parts_b, pb);
        let (pa, pb) = (&*pa, &*pb);
        let out = OutPtr(out.as_mut_ptr());
        for_column_ranges(n.div_ceil(NR), threads, |panels| {
            // bf16 flushes subnormals whatever the thread's mode, as the tiles do
            let _flush = (numerics != Numerics::F32).then(FlushToZero::enable);
            for panel in panels {
                // SAFETY: each range writes only its own panels' columns; shapes were asserted.
                unsafe { panel_of(out, output, (m, n, depth), pa, pb, panel) }
            }
        });
    });
}

/// Packs A (bands of MR rows, each `depth x MR`) or B (panels of NR columns, each `depth x NR`)
/// with the k-segments `parts` one after the other, zero-padded to whole bands or panels.
/// Returns the packed depth (segments x k).
fn pack(m: Mat<'_>, side: Side, parts: Option<&[Part]>, packed: &mut Vec<f32>) -> usize {
    let lines = Lines::of(m, side);
    let width = match side {
        Side::A => MR,
        Side::B => NR,
    };
    let depth = segment_count(parts) * lines.k;
    packed.clear();
    packed.resize(lines.outer.div_ceil(width) * width * depth, 0.0);
    if lines.outer == 0 || lines.k == 0 {
        return depth;
    }
    let span = (lines.outer - 1) * lines.outer_stride + (lines.k - 1) * lines.k_stride + 1;
    CONVERTED.with_borrow_mut(|converted| {
        for s in 0..segment_count(parts) {
            // a bf16 part is converted first in the operand's own layout (one contiguous,
            // vectorised pass), then laid out like f32
            let data = match segment(parts, s) {
                None => &lines.data[..span],
                Some(part) => {
                    converted.clear();
                    converted.extend(lines.data[..span].iter().map(|&x| bf16::part(x, part)));
                    &converted[..]
                }
            };
            let lines = Lines { data, ..lines };
            // SAFETY: `available()` was checked by `matmul`.
            unsafe {
                match side {
                    Side::A => fill::<MR>(lines, (depth, s), packed),
                    Side::B => fill::<NR>(lines, (depth, s), packed),
                }
            }
        }
    });
    depth
}

thread_local! {
    /// One operand's bf16 part in its own layout (a reused buffer).
    static CONVERTED: RefCell<Vec<f32>> = Default::default();
}

/// Segment `s` of every block of `W` lanes: each element at [block][s k + p][lane].
#[target_feature(enable = "avx2,fma")]
unsafe fn fill<const W: usize>(lines: Lines<'_>, (depth, s): (usize, usize), packed: &mut [f32]) {
    let (k, data) = (lines.k, lines.data);
    for block in 0..lines.outer.div_ceil(W) {
        let lanes = W.min(lines.outer - block * W);
        let dst = &mut packed[(block * depth + s * k) * W..][..k * W];
        let first = block * W * lines.outer_stride;
        if lines.outer_stride == 1 {
            // the block's lanes are neighbours in memory: one short run per p
            for (p, row) in dst.chunks_exact_mut(W).enumerate() {
                let src = &data[first + p * lines.k_stride..][..lanes];
                let row: &mut [f32; W] = row.try_into().expect("chunks of W");
                match lanes == W {
                    true => row.copy_from_slice(src), // a fixed-size move, not a call
                    false => row[..lanes].copy_from_slice(src),
                }
            }
        } else if lines.k_stride == 1 {
            // each lane's line is contiguous along k
            fill_transposed::<W>(&data[first..], (lanes, lines.outer_stride, k), dst);
        } else {
            for lane in 0..lanes {
                let line = first + lane * lines.outer_stride;
                let rows = dst.chunks_exact_mut(W);
                let src = (0..k).map(|p| data[line + p * lines.k_stride]);
                rows.zip(src).for_each(|(row, x)| row[lane] = x);
            }
        }
    }
}

/// One block of `lanes` lines, line `l` at `data[l * stride..][..k]`, into `dst` as [p][lane]:
/// eight lines by eight k at a time through an 8 x 8 register transpose, the last k % 8 one by one.
#[target_feature(enable = "avx2,fma")]
unsafe fn fill_transposed<const W: usize>(
    data: &[f32],
    (lanes, stride, k): (usize, usize, usize),
    dst: &mut [f32],
) {
    let whole = k - k % 8;
    for group in (0..W).step_by(8) {
        let (stored, loaded) = ((W - group).min(8), lanes.saturating_sub(group).min(8));
        let index = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(stored as i32), index);
        for p0 in (0..whole).step_by(8) {
            let mut rows = [_mm256_setzero_ps(); 8]; // padding lanes stay zero
            for (l, row) in rows.iter_mut().enumerate().take(loaded) {
                *row = _mm256_loadu_ps(data[(group + l) * stride + p0..][..8].as_ptr());
            }
            let columns = transpose8(rows);
            for (j, column) in columns.into_iter().enumerate() {
                let at = &mut dst[(p0 + j) * W + group..][..stored];
                _mm256_maskstore_ps(at.as_mut_ptr(), mask, column);
            }
        }
    }
    for lane in 0..lanes {
        for p in whole..k {
            dst[p * W + lane] = data[lane * stride + p];
        }
    }
}

/// The transpose of eight rows of eight: element j of row i becomes element i of row j.
#[target_feature(enable = "avx2,fma")]
unsafe fn transpose8(r: [__m256; 8]) -> [__m256; 8] {
    // t: rows 2q and 2q + 1 interleaved (columns 0 1 | 4 5 from unpacklo, 2 3 | 6 7 from unpackhi)
    let t = [
        _mm256_unpacklo_ps(r[0], r[1]),
        _mm256_unpackhi_ps(r[0], r[1]),
        _mm256_unpacklo_ps(r[2], r[3]),
        _mm256_unpackhi_ps(r[2], r[3]),
        _mm256_unpacklo_ps(r[4], r[5]),
        _mm256_unpackhi_ps(r[4], r[5]),
        _mm256_unpacklo_ps(r[6], r[7]),
        _mm256_unpackhi_ps(r[6], r[7]),
    ];
    // s: one column of four rows in each 128-bit half (columns j | j + 4)
    let s = [
        _mm256_shuffle_ps::<0x44>(t[0], t[2]),
        _mm256_shuffle_ps::<0xEE>(t[0], t[2]),
        _mm256_shuffle_ps::<0x44>(t[1], t[3]),
        _mm256_shuffle_ps::<0xEE>(t[1], t[3]),
        _mm256_shuffle_ps::<0x44>(t[4], t[6]),
        _mm256_shuffle_ps::<0xEE>(t[4], t[6]),
        _mm256_shuffle_ps::<0x44>(t[5], t[7]),
        _mm256_shuffle_ps::<0xEE>(t[5], t[7]),
    ];
    [
        _mm256_permute2f128_ps::<0x20>(s[0], s[4]),
        _mm256_permute2f128_ps::<0x20>(s[1], s[5]),
        _mm256_permute2f128_ps::<0x20>(s[2], s[6]),
        _mm256_permute2f128_ps::<0x20>(s[3], s[7]),
        _mm256_permute2f128_ps::<0x31>(s[0], s[4]),
        _mm256_permute2f128_ps::<0x31>(s[1], s[5]),
        _mm256_permute2f128_ps::<0x31>(s[2], s[6]),
        _mm256_permute2f128_ps::<0x31>(s[3], s[7]),
    ]
}

/// Output columns of panel `panel`, over all row bands.
unsafe fn panel_of(
    out: OutPtr,
    output: Output,
    (m, n, depth): (usize, usize, usize),
    pa: &[f32],
    pb: &[f32],
    panel: usize,
) {
    let mut c = [0.0f32; MR * NR];
    let b = pb[panel * depth * NR..].as_ptr();
    let cols = NR.min(n - panel * NR);
    for band in 0..m.div_ceil(MR) {
        block(depth, pa[band * depth * MR..].as_ptr(), b, &mut c);
        let rows = MR.min(m - band * MR);
        let start = band * MR * n + panel * NR;
        store_block(out, output, n, start, (&c, NR), (rows, cols));
    }
}

/// c (MR x NR) = Σ_p a[p] ⊗ b[p] over `depth` packed steps, one fused chain per element.
#[target_feature(enable = "avx2,fma")]
unsafe fn block(depth: usize, a: *const f32, b: *const f32, c: &mut [f32; MR * NR]) {
    let mut acc = [[_mm256_setzero_ps(); 2]; MR];
    for p in 0..depth {
        let b0 = _mm256_loadu_ps(b.add(p * NR));
        let b1 = _mm256_loadu_ps(b.add(p * NR + 8));
        for (i, row) in acc.iter_mut().enumerate() {
            let ai = _mm256_broadcast_ss(&*a.add(p * MR + i));
            row[0] = _mm256_fmadd_ps(ai, b0, row[0]);
            row[1] = _mm256_fmadd_ps(ai, b1, row[1]);
        }
    }
    for (i, row) in acc.iter().enumerate() {
        _mm256_storeu_ps(c.as_mut_ptr().add(i * NR), row[0]);
        _mm256_storeu_ps(c.as_mut_ptr().add(i * NR + 8), row[1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_by_register_transposes_lays_out_what_the_element_loop_does() {
        if !available() {
            eprintln!("skipped: this CPU has no AVX2 and FMA");
            return;
        }
        // lines of 19 k (two whole groups of 8 and a tail of 3), 23 apart: a full block of 16
        // lanes, a partial one of 11, A's 6 and a partial 5; into a zeroed buffer, as `pack` does
        let data: Vec<f32> = (1..=40 * 23).map(|i| i as f32).collect();
        let (k, stride) = (19, 23);
        for (width, lanes) in [(NR, 16), (NR, 11), (MR, 6), (MR, 5)] {
            let mut ours = vec![0.0; k * width];
            // SAFETY: available() was checked.
            unsafe {
                match width {
                    NR => fill_transposed::<NR>(&data, (lanes, stride, k), &mut ours),
                    _ => fill_transposed::<MR>(&data, (lanes, stride, k), &mut ours),
                }
            }
            let element = |p: usize, lane: usize| match lane < lanes {
                true => data[lane * stride + p],
                false => 0.0,
            };
            for (i, x) in ours.iter().enumerate() {
                let (p, lane) = (i / width, i % width);
                assert_eq!(
                    *x,
                    element(p, lane),
                    "width {width} lanes {lanes}: p {p} lane {lane}"
                );
            }
        }
    }
}
