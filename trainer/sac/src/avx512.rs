//! An AVX-512 single-precision matrix product for the small shapes SAC multiplies
//! (batch 256 by widths up to a few hundred, everything in L2): an 8 x 32 register-blocked
//! kernel that broadcasts A straight from its strided storage and streams B rows, packing a
//! 32-column panel of B only when its rows are not contiguous (a transposed weight).
//!
//! Why not `gemm` alone: on stable Rust its f32 kernels stop at AVX2 (its AVX-512 kernels need
//! its `nightly` feature), half this CPU's vector width. Each output element is one fixed-order
//! sum over k, whatever the thread count, so results are bit-reproducible.

use crate::matmul::{for_column_ranges, Mat, OutPtr, Output};
use std::arch::x86_64::*;

const MR: usize = 8;
const NR: usize = 32;

/// Whether this CPU runs the kernel.
pub fn available() -> bool {
    is_x86_feature_detected!("avx512f")
}

/// `out (+)= a b`, `out` dense row-major `a.rows x b.cols`. Caller checks `available()`.
///
/// Threads split the 32-column panels of B (and of `out`) between them; each packs its own
/// panels (when B's rows are not contiguous) and runs them over every MR-row band of A.
pub fn matmul(out: &mut [f32], output: Output, a: Mat<'_>, b: Mat<'_>, threads: usize) {
    let (m, n) = (a.rows, b.cols);
    assert!(
        out.len() >= m * n && b.rows == a.cols,
        "shapes checked by matmul_with"
    );
    let out = OutPtr(out.as_mut_ptr());
    for_column_ranges(n.div_ceil(NR), threads, |panels| {
        // SAFETY: each range writes only the columns of its own panels; the shapes were asserted.
        unsafe { panels_of(out, output, a, b, panels) }
    });
}

/// Columns `panels` (in units of NR) of `out (+)= a b`, over all rows.
unsafe fn panels_of(
    out: OutPtr,
    output: Output,
    a: Mat<'_>,
    b: Mat<'_>,
    panels: std::ops::Range<usize>,
) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    // the last band of fewer than MR rows is copied into a zero-padded MR x k block
    let full_bands = m / MR;
    let mut padded = vec![0.0; if m % MR == 0 { 0 } else { MR * k }];
    for ii in 0..m % MR {
        for p in 0..k {
            padded[ii * k + p] = a.at(full_bands * MR + ii, p);
        }
    }
    let mut packed = Vec::new();
    for jp in panels {
        let cols = NR.min(n - jp * NR);
        let (b_ptr, ldb) = if b.col_stride == 1 {
            (b.data[jp * NR..].as_ptr(), b.row_stride)
        } else {
            pack_panel(b, jp, &mut packed);
            (packed.as_ptr(), NR)
        };
        for band in 0..m.div_ceil(MR) {
            let (view, rows) = if band < full_bands {
                let ptr = a.data[band * MR * a.row_stride..].as_ptr();
                (
                    RowsOfA {
                        ptr,
                        row_stride: a.row_stride,
                        col_stride: a.col_stride,
                    },
                    MR,
                )
            } else {
                (
                    RowsOfA {
                        ptr: padded.as_ptr(),
                        row_stride: k,
                        col_stride: 1,
                    },
                    m % MR,
                )
            };
            let c = out.0.add(band * MR * n + jp * NR);
            kernel(k, view, rows, b_ptr, ldb, c, n, cols, output);
        }
    }
}

/// A view of MR readable rows of A for the kernel: pointer, row stride, column stride.
#[derive(Clone, Copy)]
struct RowsOfA {
    ptr: *const f32,
    row_stride: usize,
    col_stride: usize,
}

/// Columns jp*NR.. of B as a `k x NR` row-major panel, zero-padded on the right.
fn pack_panel(b: Mat<'_>, jp: usize, packed: &mut Vec<f32>) {
    let k = b.rows;
    let cols = NR.min(b.cols - jp * NR);
    packed.clear();
    packed.resize(k * NR, 0.0);
    // B(p, j) = data[p rs + j cs]; for a transposed row-major matrix rs = 1: walk j outer, p inner.
    for jj in 0..cols {
        let src = &b.data[(jp * NR + jj) * b.col_stride..];
        for p in 0..k {
            packed[p * NR + jj] = src[p * b.row_stride];
        }
    }
}

/// C[0..rows, 0..cols] (+)= A[0..MR, 0..k] B[0..k, 0..cols], with MR rows of A readable,
/// B rows at stride `ldb` (NR values readable per row, `cols` of them used) and C at stride `ldc`.
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel(
    k: usize,
    a: RowsOfA,
    rows: usize,
    b: *const f32,
    ldb: usize,
    c: *mut f32,
    ldc: usize,
    cols: usize,
    output: Output,
) {
    let masks = [lane_mask(cols), lane_mask(cols.saturating_sub(16))];
    let mut acc = [[_mm512_setzero_ps(); 2]; MR];
    // one pointer per row of A and one shared offset: base + index addressing, no per-row adds
    let a_rows: [*const f32; MR] = std::array::from_fn(|i| a.ptr.add(i * a.row_stride));
    let mut a_offset = 0;
    let mut b_row = b;
    for _ in 0..k {
        let b0 = _mm512_maskz_loadu_ps(masks[0], b_row);
        let b1 = _mm512_maskz_loadu_ps(masks[1], b_row.add(16));
        for (row, a_row) in acc.iter_mut().zip(&a_rows) {
            let ai = _mm512_set1_ps(*a_row.add(a_offset));
            row[0] = _mm512_fmadd_ps(ai, b0, row[0]);
            row[1] = _mm512_fmadd_ps(ai, b1, row[1]);
        }
        a_offset += a.col_stride;
        b_row = b_row.add(ldb);
    }
    for (i, row) in acc.iter().enumerate().take(rows) {
        let dst = c.add(i * ldc);
        for (half, (&v, &mask)) in row.iter().zip(&masks).enumerate() {
            if mask == 0 {
                continue;
            }
            let ptr = dst.add(16 * half);
            let v = match output {
                Output::Accumulate => _mm512_add_ps(v, _mm512_maskz_loadu_ps(mask, ptr)),
                Output::Overwrite => v,
            };
            _mm512_mask_storeu_ps(ptr, mask, v);
        }
    }
}

fn lane_mask(valid: usize) -> __mmask16 {
    if valid >= 16 {
        0xffff
    } else {
        ((1u32 << valid) - 1) as __mmask16
    }
}
