//! Dense row-major matrix products: the AVX-512 kernel of `avx512` where the CPU has it, else
//! the `gemm` crate (the kernels candle uses on the CPU).
//!
//! Every matrix here is a row-major `f32` slice; a transposed operand is the same slice read
//! with swapped strides, so no product ever copies or transposes a buffer.

use gemm::Parallelism;
use std::sync::atomic::{AtomicUsize, Ordering};

static THREADS: AtomicUsize = AtomicUsize::new(1);

/// Sets how many threads every following product may use (1 = the calling thread only).
///
/// The result does not depend on it: both kernels split the output between threads, never a sum.
/// The first call also starts the worker pool with flush-to-zero on (as the calling thread has
/// it inside [`crate::Agent::update`]; see `denormals`).
pub fn set_threads(threads: usize) {
    static WORKERS: std::sync::Once = std::sync::Once::new();
    WORKERS.call_once(|| {
        // Err only if another part of the process built rayon's global pool first.
        let _ = rayon::ThreadPoolBuilder::new()
            .start_handler(|_| crate::denormals::enable_for_thread())
            .build_global();
    });
    THREADS.store(threads.max(1), Ordering::Relaxed);
}

/// How many threads the products use.
pub fn threads() -> usize {
    THREADS.load(Ordering::Relaxed)
}

/// A read-only view of a row-major `rows x cols` matrix, possibly transposed or a column window.
#[derive(Clone, Copy)]
pub struct Mat<'a> {
    pub(crate) data: &'a [f32],
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) row_stride: usize,
    pub(crate) col_stride: usize,
}

impl<'a> Mat<'a> {
    /// The `rows x cols` row-major matrix stored in `data`.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Mat<'a> {
        assert!(data.len() >= rows * cols, "matrix buffer too small");
        Mat {
            data,
            rows,
            cols,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// The transpose, without moving data.
    pub fn t(self) -> Mat<'a> {
        Mat {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
        }
    }

    /// Element (i, j).
    pub fn at(&self, i: usize, j: usize) -> f32 {
        self.data[i * self.row_stride + j * self.col_stride]
    }
}

/// The product kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// This crate's AVX-512 kernel.
    Avx512,
    /// The `gemm` crate.
    Gemm,
}

/// The kernel `matmul` uses on this CPU.
pub fn kernel() -> Kernel {
    if crate::avx512::available() {
        Kernel::Avx512
    } else {
        Kernel::Gemm
    }
}

/// `out = beta_out * out + a * b` for row-major `out` (`a.rows x b.cols`), where `beta_out` is
/// 0 (overwrite) or 1 (accumulate).
pub fn matmul(out: &mut [f32], accumulate: bool, a: Mat<'_>, b: Mat<'_>) {
    matmul_with(kernel(), out, accumulate, a, b)
}

/// [`matmul`] with a chosen kernel (`Avx512` only where `kernel()` says so).
pub fn matmul_with(kernel: Kernel, out: &mut [f32], accumulate: bool, a: Mat<'_>, b: Mat<'_>) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(k, b.rows, "inner dimensions differ");
    assert!(out.len() >= m * n, "output buffer too small");
    let threads = threads();
    if kernel == Kernel::Avx512 {
        assert!(crate::avx512::available(), "this CPU has no AVX-512");
        return crate::avx512::matmul(out, accumulate, a, b, threads);
    }
    let parallelism = if threads > 1 {
        Parallelism::Rayon(threads)
    } else {
        Parallelism::None
    };
    // SAFETY: the asserts above keep every index gemm touches inside the three slices
    // (strides are those of dense row-major buffers of the asserted sizes, or their transposes).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.col_stride as isize,
            a.row_stride as isize,
            b.data.as_ptr(),
            b.col_stride as isize,
            b.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        c
    }

    #[test]
    fn products_and_transposes_match_the_definition() {
        for threads in [1, 2] {
            set_threads(threads);
            for (m, k, n) in [(5, 7, 3), (37, 70, 45), (256, 19, 256)] {
                check(Kernel::Gemm, m, k, n);
                if kernel() == Kernel::Avx512 {
                    check(Kernel::Avx512, m, k, n);
                }
            }
        }
        set_threads(1);
    }

    fn check(kernel: Kernel, m: usize, k: usize, n: usize) {
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let expected = naive(&a, &b, m, k, n);
        let mut c = vec![0.0; m * n];
        matmul_with(
            kernel,
            &mut c,
            false,
            Mat::new(&a, m, k),
            Mat::new(&b, k, n),
        );
        for (x, y) in c.iter().zip(&expected) {
            assert!((x - y).abs() < 1e-4, "{kernel:?} {m}x{k}x{n}: {x} vs {y}");
        }
        // (b^T a^T)^T = a b: compute c^T = b^T a^T into an n x m buffer.
        let mut ct = vec![0.0; n * m];
        matmul_with(
            kernel,
            &mut ct,
            false,
            Mat::new(&b, k, n).t(),
            Mat::new(&a, m, k).t(),
        );
        for i in 0..m {
            for j in 0..n {
                assert!((ct[j * m + i] - expected[i * n + j]).abs() < 1e-4);
            }
        }
        // Accumulating adds the product once more.
        matmul_with(kernel, &mut c, true, Mat::new(&a, m, k), Mat::new(&b, k, n));
        for (x, y) in c.iter().zip(&expected) {
            assert!((x - 2.0 * y).abs() < 2e-4);
        }
    }
}
