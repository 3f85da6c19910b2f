//! An AVX-512 single-precision matrix product for the small shapes SAC multiplies
//! (batch 256 by widths up to a few hundred, everything in L2): an 8 x 32 register-blocked
//! kernel that broadcasts A straight from its strided storage and streams B rows, packing B into
//! 32-column panels only when its rows are not contiguous (a transposed weight).
//!
//! Why not `gemm` alone: on stable Rust its f32 kernels stop at AVX2 (its AVX-512 kernels need
//! its `nightly` feature), half this CPU's vector width. Each output element is one fixed-order
//! sum over k, whatever the thread count, so results are bit-reproducible.

use crate::matmul::Mat;
use std::arch::x86_64::*;
use std::cell::RefCell;

const MR: usize = 8;
const NR: usize = 32;

/// Whether this CPU runs the kernel.
pub fn available() -> bool {
    is_x86_feature_detected!("avx512f")
}

thread_local! {
    static PACKED_B: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// `out (+)= a b`, `out` dense row-major `a.rows x b.cols`. Caller checks `available()`.
pub fn matmul(out: &mut [f32], accumulate: bool, a: Mat<'_>, b: Mat<'_>, threads: usize) {
    if b.col_stride == 1 {
        return matmul_b_rows(out, accumulate, a, b.data, b.row_stride, b.cols, threads);
    }
    PACKED_B.with_borrow_mut(|packed| {
        pack_b(b, packed);
        // panel jp starts at jp * k * NR; as one matrix, B(p, j) sits at (j / NR) k NR + p NR + j % NR
        matmul_packed(out, accumulate, a, packed, b.rows, b.cols, threads)
    })
}

/// B given row by row (row stride `ldb`): panels are read in place.
fn matmul_b_rows(
    out: &mut [f32],
    acc: bool,
    a: Mat<'_>,
    b: &[f32],
    ldb: usize,
    n: usize,
    threads: usize,
) {
    let k = a.cols;
    assert!(k == 0 || b.len() >= (k - 1) * ldb + n, "B buffer too small");
    tiles(out, a, n, threads, |c, a_rows, a_view, jp| {
        let cols = NR.min(n - jp * NR);
        // SAFETY: B rows p < k hold n >= jp*NR + cols values at stride ldb (asserted above).
        unsafe {
            kernel(
                k,
                a_view,
                a_rows,
                b.as_ptr().add(jp * NR),
                ldb,
                c,
                n,
                cols,
                acc,
            )
        }
    });
}

/// B packed by `pack_b`.
fn matmul_packed(
    out: &mut [f32],
    acc: bool,
    a: Mat<'_>,
    packed: &[f32],
    k: usize,
    n: usize,
    threads: usize,
) {
    tiles(out, a, n, threads, |c, a_rows, a_view, jp| {
        let cols = NR.min(n - jp * NR);
        let panel = &packed[jp * k * NR..(jp + 1) * k * NR];
        // SAFETY: the panel holds k rows of NR values.
        unsafe { kernel(k, a_view, a_rows, panel.as_ptr(), NR, c, n, cols, acc) }
    });
}

/// A view of up to MR rows of A for the kernel: pointer, row stride, column stride.
#[derive(Clone, Copy)]
struct RowsOfA {
    ptr: *const f32,
    row_stride: usize,
    col_stride: usize,
}

/// Runs `tile(c, rows, a_rows, jp)` over every MR x NR output tile, splitting whole MR-row
/// bands between `threads`; a last band shorter than MR is copied into a zero-padded panel.
fn tiles<F>(out: &mut [f32], a: Mat<'_>, n: usize, threads: usize, tile: F)
where
    F: Fn(&mut [f32], usize, RowsOfA, usize) + Sync,
{
    let (m, k) = (a.rows, a.cols);
    let n_panels = n.div_ceil(NR);
    let band = |out_rows: &mut [f32], first_row: usize| {
        let rows_here = out_rows.len() / n;
        let mut padded = Vec::new();
        for ib in (0..rows_here).step_by(MR) {
            let rows = MR.min(rows_here - ib);
            let i0 = first_row + ib;
            let view = if rows == MR {
                RowsOfA {
                    ptr: a.data[i0 * a.row_stride..].as_ptr(),
                    row_stride: a.row_stride,
                    col_stride: a.col_stride,
                }
            } else {
                padded.clear();
                padded.resize(MR * k, 0.0);
                for ii in 0..rows {
                    for p in 0..k {
                        padded[ii * k + p] = a.at(i0 + ii, p);
                    }
                }
                RowsOfA {
                    ptr: padded.as_ptr(),
                    row_stride: k,
                    col_stride: 1,
                }
            };
            for jp in 0..n_panels {
                tile(&mut out_rows[ib * n + jp * NR..], rows, view, jp);
            }
        }
    };
    let m_bands = m.div_ceil(MR);
    let threads = threads.min(m_bands).max(1);
    if threads == 1 {
        return band(&mut out[..m * n], 0);
    }
    let rows_per_thread = m_bands.div_ceil(threads) * MR;
    rayon::scope(|s| {
        for (t, chunk) in out[..m * n].chunks_mut(rows_per_thread * n).enumerate() {
            let band = &band;
            s.spawn(move |_| band(chunk, t * rows_per_thread));
        }
    });
}

// SAFETY (Send/Sync of the raw view): it only reads A, which outlives the scope.
unsafe impl Send for RowsOfA {}
unsafe impl Sync for RowsOfA {}

/// B as panels of `k x NR`, zero-padded on the right: panel jp holds columns jp*NR...
fn pack_b(b: Mat<'_>, packed: &mut Vec<f32>) {
    let (k, n) = (b.rows, b.cols);
    let n_panels = n.div_ceil(NR);
    packed.clear();
    packed.resize(n_panels * k * NR, 0.0);
    // B(p, j) = data[p rs + j cs]; for a transposed row-major matrix rs = 1, so walk j outer, p inner.
    for j in 0..n {
        let (panel, jj) = (j / NR, j % NR);
        let dst = &mut packed[panel * k * NR + jj..];
        let src = &b.data[j * b.col_stride..];
        for p in 0..k {
            dst[p * NR] = src[p * b.row_stride];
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
    c: &mut [f32],
    ldc: usize,
    cols: usize,
    accumulate: bool,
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
        let dst = c.as_mut_ptr().add(i * ldc);
        for (half, (&v, &mask)) in row.iter().zip(&masks).enumerate() {
            if mask == 0 {
                continue;
            }
            let ptr = dst.add(16 * half);
            let v = if accumulate {
                _mm512_add_ps(v, _mm512_maskz_loadu_ps(mask, ptr))
            } else {
                v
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
