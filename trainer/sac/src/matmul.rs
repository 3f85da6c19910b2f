//! Dense row-major matrix products: in f32 the AVX-512 kernel of `avx512` where the CPU has it,
//! else the 256-bit FMA kernel of `fma` (the same bits), else the `gemm` crate (the kernels
//! candle uses on the CPU); in bf16 (the arithmetic `bf16` defines) on AMX tiles (`amx`), on
//! AVX-512 BF16's `vdpbf16ps` (`avx512_bf16`) or on the FMA kernel, the same bits on each. Which kernel a thread's products use is chosen per
//! thread ([`use_kernel`]), f32 by default.
//!
//! Every matrix here is a row-major `f32` slice; a transposed operand is the same slice read
//! with swapped strides, so no product ever copies or transposes a buffer.

pub use crate::bf16::Precision;
pub use crate::fma::Numerics;
use gemm::Parallelism;
use std::cell::Cell;
use std::sync::Arc;

/// The learner's worker threads: a rayon pool of its own (never rayon's global one, which other
/// code may have built first), whose threads flush subnormals to zero as the calling thread does
/// inside [`crate::Agent::update`] (see `denormals`). Products running on its threads split over
/// all of them; products anywhere else use the calling thread only.
///
/// The result does not depend on the thread count: both kernels split the output between
/// threads, never a sum.
#[derive(Clone, Debug, Default)]
pub struct Workers {
    pool: Option<Arc<rayon::ThreadPool>>,
}

impl Workers {
    /// Runs `f` on a pool of `threads` threads (started on the first call, and again when
    /// `threads` changes).
    pub fn install<R: Send>(&mut self, threads: usize, f: impl FnOnce() -> R + Send) -> R {
        let threads = threads.max(1);
        let pool = match &self.pool {
            Some(pool) if pool.current_num_threads() == threads => pool,
            _ => self.pool.insert(Arc::new(start_pool(threads))),
        };
        pool.install(f)
    }
}

fn start_pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("sac-learner-{i}"))
        .start_handler(move |_| {
            crate::denormals::enable_for_thread();
            POOL_THREADS.set(threads);
        })
        .build()
        .unwrap_or_else(|e| panic!("starting the learner's {threads} threads: {e}"))
}

/// How many threads the products use: the size of the [`Workers`] pool this thread belongs to,
/// else 1 (and 1 inside [`for_each_at_once`]).
pub fn threads() -> usize {
    match ALONE.get() {
        true => 1,
        false => POOL_THREADS.get(),
    }
}

/// Runs `f(k, item)` for every item: two items at once on two threads when the products may
/// use two or more (each with this thread's kernel and one thread for its own products), else
/// one after the other. The results are the same either way: each item's work does not change.
pub fn for_each_at_once<T: Send>(items: &mut [T], f: impl Fn(usize, &mut T) + Sync) {
    if items.len() != 2 || threads() < 2 {
        return items
            .iter_mut()
            .enumerate()
            .for_each(|(k, item)| f(k, item));
    }
    let kernel = kernel();
    let alone = |k: usize, item: &mut T| {
        let _products = use_kernel(kernel);
        let previous = ALONE.replace(true);
        f(k, item);
        ALONE.set(previous);
    };
    let (first, second) = items.split_at_mut(1);
    rayon::join(|| alone(0, &mut first[0]), || alone(1, &mut second[0]));
}

/// The output pointer of a product, shared by the kernels' threads, which write disjoint columns.
#[derive(Clone, Copy)]
pub(crate) struct OutPtr(pub(crate) *mut f32);
// SAFETY: each kernel's threads write disjoint sets of columns (see `avx512::matmul`, `amx::matmul`).
unsafe impl Send for OutPtr {}
unsafe impl Sync for OutPtr {}

/// Splits `blocks` column blocks of a product into at most `threads` contiguous ranges and runs
/// `run` on each, on rayon's threads (inline for one): the kernels' one way to share a product.
pub(crate) fn for_column_ranges(
    blocks: usize,
    threads: usize,
    run: impl Fn(std::ops::Range<usize>) + Sync,
) {
    let threads = threads.min(blocks).max(1);
    let per_thread = blocks.div_ceil(threads);
    let range = |t: usize| t * per_thread..((t + 1) * per_thread).min(blocks);
    if threads == 1 {
        return run(range(0));
    }
    rayon::scope(|s| {
        for t in 0..threads {
            let (run, range) = (&run, &range);
            s.spawn(move |_| run(range(t)));
        }
    });
}

/// Writes the top-left `rows x cols` of a register block `c` (rows `c_cols` apart) into the
/// output (rows `n` apart) from element `start` on, overwriting or adding as `output` says.
///
/// # Safety
/// The window lies inside the output, and no other thread writes it meanwhile.
pub(crate) unsafe fn store_block(
    out: OutPtr,
    output: Output,
    n: usize,
    start: usize,
    (c, c_cols): (&[f32], usize),
    (rows, cols): (usize, usize),
) {
    for (i, c_row) in c.chunks_exact(c_cols).take(rows).enumerate() {
        let dst = std::slice::from_raw_parts_mut(out.0.add(start + i * n), cols);
        match output {
            Output::Accumulate => dst.iter_mut().zip(c_row).for_each(|(d, &v)| *d += v),
            Output::Overwrite => dst.copy_from_slice(&c_row[..cols]),
        }
    }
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

/// An operand's role in `C = A B`, which decides how a kernel lays it out when packing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// A: its rows are the lines.
    A,
    /// B: its columns are the lines.
    B,
}

/// An operand seen as `outer x k` lines: A's rows, or B's columns, each a sequence over k.
#[derive(Clone, Copy)]
pub(crate) struct Lines<'a> {
    pub(crate) data: &'a [f32],
    pub(crate) outer: usize,
    pub(crate) k: usize,
    pub(crate) outer_stride: usize,
    pub(crate) k_stride: usize,
}

impl<'a> Lines<'a> {
    /// `m` as the lines of its role `side`.
    pub(crate) fn of(m: Mat<'a>, side: Side) -> Lines<'a> {
        let (outer, k, outer_stride, k_stride) = match side {
            Side::A => (m.rows, m.cols, m.row_stride, m.col_stride),
            Side::B => (m.cols, m.rows, m.col_stride, m.row_stride),
        };
        Lines {
            data: m.data,
            outer,
            k,
            outer_stride,
            k_stride,
        }
    }

    /// Element p of line o.
    pub(crate) fn at(&self, o: usize, p: usize) -> f32 {
        self.data[o * self.outer_stride + p * self.k_stride]
    }
}

/// The product kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// This crate's AVX-512 f32 kernel.
    Avx512,
    /// The `gemm` crate (f32; its own order of sums).
    Gemm,
    /// This crate's 256-bit FMA kernel (`fma`), in f32 or bf16.
    Fma(Numerics),
    /// AMX tiles with bf16 operands (`amx`), at the given precision.
    Amx(Precision),
    /// AVX-512 BF16's `vdpbf16ps` (`avx512_bf16`), at the given precision.
    Avx512Bf16(Precision),
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let precision = |p: &Precision| match p {
            Precision::Bf16 => "bf16",
            Precision::Bf16x3 => "bf16x3",
        };
        match self {
            Kernel::Avx512 => f.write_str("AVX-512 f32"),
            Kernel::Gemm => f.write_str("gemm crate f32"),
            Kernel::Fma(Numerics::F32) => f.write_str("FMA f32"),
            Kernel::Fma(Numerics::Bf16(p)) => write!(f, "FMA {}", precision(p)),
            Kernel::Amx(p) => write!(f, "AMX {}", precision(p)),
            Kernel::Avx512Bf16(p) => write!(f, "AVX-512 BF16 {}", precision(p)),
        }
    }
}

/// This machine's CPU model as `/proc/cpuinfo` names it, and its vector features that decide
/// the kernels (AVX-512F, AVX-512 BF16, AMX-BF16, AVX2 + FMA).
pub fn cpu_description() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            let line = info.lines().find(|l| l.starts_with("model name"))?;
            Some(line.split_once(':')?.1.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let features = [
        ("AVX-512F", crate::avx512::available()),
        ("AVX-512 BF16", crate::bf16::available()),
        ("AMX-BF16", crate::amx::available()),
        ("AVX2+FMA", crate::fma::available()),
    ];
    let has: Vec<&str> = features.iter().filter(|f| f.1).map(|f| f.0).collect();
    format!("{model} ({})", has.join(", "))
}

/// The f32 kernel on this CPU: AVX-512 where the CPU has it, else the FMA kernel (the same
/// bits), else the `gemm` crate.
pub fn f32_kernel() -> Kernel {
    if crate::avx512::available() {
        Kernel::Avx512
    } else if crate::fma::available() {
        Kernel::Fma(Numerics::F32)
    } else {
        Kernel::Gemm
    }
}

/// The environment variable that forces the bf16 kernel: `amx`, `avx512bf16` or `fma` (unset:
/// the fastest).
pub const BF16_KERNEL_VAR: &str = "SAC_BF16_KERNEL";

/// The bf16 kernel at `precision` on this CPU: the fastest it has (AMX, else AVX-512 BF16, else
/// FMA), or the one [`BF16_KERNEL_VAR`] names; or why this machine cannot run it. Every one gives
/// the same bits: AMX and AVX-512 BF16 qualify only where their check at start passes.
pub fn bf16_kernel(precision: Precision) -> Result<Kernel, String> {
    let amx = || {
        match (crate::amx::available(), crate::amx::sums_in_the_defined_order()) {
        (true, true) => Ok(Kernel::Amx(precision)),
        (true, false) => Err("AMX tiles that sum in the order bf16 defines (this machine's tiles gave other bits than the FMA kernel on the check at start)"),
        (false, _) => Err("AMX-BF16 tiles (CPUID AMX-TILE and AMX-BF16, AVX-512 BF16, the tile state enabled by the OS and granted by Linux)"),
    }
    };
    let avx512_bf16 = || {
        use crate::avx512_bf16::{available, sums_in_the_defined_order};
        match (available(), sums_in_the_defined_order()) {
        (true, true) => Ok(Kernel::Avx512Bf16(precision)),
        (true, false) => Err("a vdpbf16ps that sums in the order bf16 defines (this machine's gave other bits than the FMA kernel on the check at start)"),
        (false, _) => Err("AVX-512F and AVX-512 BF16 (vdpbf16ps)"),
    }
    };
    let fma = || match crate::fma::available() {
        true => Ok(Kernel::Fma(Numerics::Bf16(precision))),
        false => Err("AVX2 and FMA"),
    };
    let forced = std::env::var(BF16_KERNEL_VAR).ok();
    let chosen = match forced.as_deref() {
        None | Some("") => amx().or_else(|_| avx512_bf16()).or_else(|_| fma()),
        Some("amx") => amx(),
        Some("avx512bf16") => avx512_bf16(),
        Some("fma") => fma(),
        Some(other) => {
            return Err(format!(
                "{BF16_KERNEL_VAR}={other:?}: the bf16 kernels are amx, avx512bf16 and fma"
            ))
        }
    };
    chosen.map_err(|needs| match forced {
        Some(name) => {
            format!("{BF16_KERNEL_VAR}={name} needs {needs}, which this machine does not give")
        }
        None => format!("bf16 needs {needs}, which this machine does not give"),
    })
}

thread_local! {
    /// The kernel chosen for this thread's products by [`use_kernel`] (none: [`f32_kernel`]).
    static CHOSEN: Cell<Option<Kernel>> = const { Cell::new(None) };
    /// Whether this thread runs one of [`for_each_at_once`]'s items (its products: 1 thread).
    static ALONE: Cell<bool> = const { Cell::new(false) };
    /// The size of the [`Workers`] pool this thread belongs to (1: none).
    static POOL_THREADS: Cell<usize> = const { Cell::new(1) };
}

/// The kernel `matmul` uses on this thread now.
pub fn kernel() -> Kernel {
    CHOSEN.get().unwrap_or_else(f32_kernel)
}

/// While alive, `matmul` on this thread uses `kernel`; dropping it restores the previous choice.
#[must_use = "the previous kernel comes back when the guard drops"]
pub struct KernelGuard {
    previous: Option<Kernel>,
}

/// Chooses the kernel of this thread's products until the guard drops.
pub fn use_kernel(kernel: Kernel) -> KernelGuard {
    KernelGuard {
        previous: CHOSEN.replace(Some(kernel)),
    }
}

impl Drop for KernelGuard {
    fn drop(&mut self) {
        CHOSEN.set(self.previous);
    }
}

/// What a product does with the values already in its output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// `out = a b`.
    Overwrite,
    /// `out += a b`.
    Accumulate,
}

/// `out = a b` or `out += a b` (as `output` says) for row-major `out` (`a.rows x b.cols`).
pub fn matmul(out: &mut [f32], output: Output, a: Mat<'_>, b: Mat<'_>) {
    matmul_with(kernel(), out, output, a, b)
}

/// [`matmul`] with a chosen kernel (`Avx512`, `Fma`, `Amx` and `Avx512Bf16` only where the CPU
/// has them).
pub fn matmul_with(kernel: Kernel, out: &mut [f32], output: Output, a: Mat<'_>, b: Mat<'_>) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(k, b.rows, "inner dimensions differ");
    assert!(out.len() >= m * n, "output buffer too small");
    let threads = threads();
    match kernel {
        Kernel::Avx512 => {
            assert!(crate::avx512::available(), "this CPU has no AVX-512");
            return crate::avx512::matmul(out, output, a, b, threads);
        }
        Kernel::Amx(precision) => {
            return crate::amx::matmul(out, output, a, b, precision, threads);
        }
        Kernel::Avx512Bf16(precision) => {
            return crate::avx512_bf16::matmul(out, output, a, b, precision, threads);
        }
        Kernel::Fma(numerics) => {
            return crate::fma::matmul(out, output, a, b, numerics, threads);
        }
        Kernel::Gemm => {}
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
            output == Output::Accumulate,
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
pub(crate) mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every kernel this machine runs.
    fn kernels() -> Vec<Kernel> {
        let mut kernels = vec![Kernel::Gemm];
        match crate::avx512::available() {
            true => kernels.push(Kernel::Avx512),
            false => eprintln!("the AVX-512 f32 kernel not checked: this CPU has no AVX-512F"),
        }
        let precisions = [Precision::Bf16, Precision::Bf16x3];
        match crate::fma::available() {
            true => kernels.extend(
                [Numerics::F32]
                    .into_iter()
                    .chain(precisions.map(Numerics::Bf16))
                    .map(Kernel::Fma),
            ),
            false => eprintln!("the FMA kernel not checked: this CPU has no AVX2 and FMA"),
        }
        match crate::amx::available() {
            true => kernels.extend(precisions.map(Kernel::Amx)),
            false => eprintln!("the AMX bf16 kernel not checked: this machine has no AMX-BF16"),
        }
        match crate::avx512_bf16::available() {
            true => kernels.extend(precisions.map(Kernel::Avx512Bf16)),
            false => eprintln!("the AVX-512 BF16 kernel not checked: this CPU has no AVX-512 BF16"),
        }
        kernels
    }

    /// The largest error a kernel may make in one output element c = c0 + Σ_p a_p b_p over k
    /// terms, given S = Σ_p |a_p b_p| and |c0| (c0 = 0 unless accumulating). Derived, not fitted:
    ///
    /// - f32 (u = 2^-24, γ_n = n u / (1 - n u)): k products and k + 1 sums, each rounded once
    ///   (or fused), in some fixed order: |ĉ - c| ≤ γ_{k+1} (S + |c0|) (Higham, Accuracy and
    ///   Stability of Numerical Algorithms, §3.1).
    /// - bf16 (v = 2^-8): each operand is rounded to 8 significant bits, a' = a(1 + α), |α| ≤ v;
    ///   the product of two bf16 is exact in f32; the tile sums k of them in f32 and the result
    ///   is added to c0 once more: |ĉ - c| ≤ (2v + v²) S + γ_{k+1} ((1 + v)² S + |c0|).
    /// - bf16x3: a = hi + lo + r with |hi| ≤ (1 + v)|a|, |lo| ≤ v(1 + v)|a|, |r| ≤ v²|a|; the
    ///   three products hi·hi + hi·lo + lo·hi drop hi_a r_b + lo_a lo_b + lo_a r_b + r_a b, at
    ///   most v²((1 + v) + (1 + v)² + v(1 + v) + 1) |ab|; the 3k exact terms, at most
    ///   (1 + v)²(1 + 2v)|ab| each, are summed in f32: |ĉ - c| ≤ v²(…) S + γ_{3k+1}((1 + v)²(1 + 2v) S + |c0|).
    ///
    /// The tile flushes subnormal sums to zero: at most 2^-126 per sum more (the test data stay
    /// far from that range). The f64 reference itself is within γ_{k+1} at u = 2^-53 of c.
    fn bound(kernel: Kernel, k: usize, s: f64, c0: f64) -> f64 {
        let gamma = |n: usize, u: f64| n as f64 * u / (1.0 - n as f64 * u);
        let (u, v) = (2f64.powi(-24), 2f64.powi(-8));
        let reference = gamma(k + 1, 2f64.powi(-53)) * (s + c0);
        let flushes = (3 * k + 1) as f64 * 2f64.powi(-126);
        let own = match numerics(kernel) {
            Numerics::F32 => gamma(k + 1, u) * (s + c0),
            Numerics::Bf16(Precision::Bf16) => {
                (2.0 * v + v * v) * s + gamma(k + 1, u) * ((1.0 + v).powi(2) * s + c0)
            }
            Numerics::Bf16(Precision::Bf16x3) => {
                let dropped = v * v * ((1.0 + v) + (1.0 + v).powi(2) + v * (1.0 + v) + 1.0);
                let terms = (1.0 + v).powi(2) * (1.0 + 2.0 * v);
                dropped * s + gamma(3 * k + 1, u) * (terms * s + c0)
            }
        };
        own + reference + flushes
    }

    /// Operand values: random in [-1, 1], or all 1 + 3·2^-10 (bf16 rounds every one down by
    /// the same 3·2^-10, so bf16's error grows like k, not like √k, and reaches its bound's order).
    #[derive(Clone, Copy, Debug)]
    pub(crate) enum Values {
        Random,
        Biased,
        /// Random magnitudes from 2^-140 to 2^4 (subnormal operands, products and sums among them).
        Tiny,
    }

    /// A `rows x cols` operand stored row-major, or stored transposed and viewed back (`t`).
    pub(crate) fn operand(
        rows: usize,
        cols: usize,
        transposed: bool,
        values: Values,
        rng: &mut ChaCha8Rng,
    ) -> (Vec<f32>, bool) {
        let data = (0..rows * cols)
            .map(|_| match values {
                Values::Random => rng.random_range(-1.0..1.0),
                Values::Biased => 1.0 + 3.0 * 2f32.powi(-10),
                Values::Tiny => {
                    let x: f32 = rng.random_range(-1.0..1.0);
                    x * 2f32.powi(rng.random_range(-70..2)) * 2f32.powi(rng.random_range(-70..2))
                }
            })
            .collect();
        (data, transposed)
    }

    /// One bits case's operands, drawn from the case's own seed: A and B as stored, and the
    /// output's values before the product.
    pub(crate) struct Operands {
        shape: (usize, usize, usize),
        layout: (bool, bool),
        a: Vec<f32>,
        b: Vec<f32>,
        /// The output before the product.
        pub(crate) c0: Vec<f32>,
    }

    impl Operands {
        /// The operands of `shape` (m, k, n) stored in `layout` with `values`.
        pub(crate) fn new(
            shape @ (m, k, n): (usize, usize, usize),
            layout: (bool, bool),
            values: Values,
        ) -> Operands {
            let mut rng = ChaCha8Rng::seed_from_u64((m * 7 + k * 13 + n) as u64);
            let a = operand(m, k, layout.0, values, &mut rng).0;
            let b = operand(k, n, layout.1, values, &mut rng).0;
            let c0 = operand(m, n, false, values, &mut rng).0;
            Operands {
                shape,
                layout,
                a,
                b,
                c0,
            }
        }

        /// A (m x k) and B (k x n) as the product reads them.
        pub(crate) fn views(&self) -> (Mat<'_>, Mat<'_>) {
            let (m, k, n) = self.shape;
            (
                view(&self.a, m, k, self.layout.0),
                view(&self.b, k, n, self.layout.1),
            )
        }
    }

    pub(crate) fn view(data: &[f32], rows: usize, cols: usize, transposed: bool) -> Mat<'_> {
        match transposed {
            false => Mat::new(data, rows, cols),
            true => Mat::new(data, cols, rows).t(),
        }
    }

    /// The largest |ĉ - c| / bound over the output, for one product `c0 (+)= a b`.
    fn worst_ratio(
        kernel: Kernel,
        (m, k, n): (usize, usize, usize),
        layout: (bool, bool),
        output: Output,
        values: Values,
    ) -> f64 {
        let mut rng = ChaCha8Rng::seed_from_u64((m * 7 + k * 13 + n) as u64);
        let (a, ta) = operand(m, k, layout.0, values, &mut rng);
        let (b, tb) = operand(k, n, layout.1, values, &mut rng);
        let (a, b) = (view(&a, m, k, ta), view(&b, k, n, tb));
        let c0: Vec<f32> = (0..m * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut c = c0.clone();
        matmul_with(kernel, &mut c, output, a, b);
        let mut worst = 0.0f64;
        for i in 0..m {
            for j in 0..n {
                let terms = (0..k).map(|p| a.at(i, p) as f64 * b.at(p, j) as f64);
                let start = match output {
                    Output::Accumulate => c0[i * n + j] as f64,
                    Output::Overwrite => 0.0,
                };
                let exact = start + terms.clone().sum::<f64>();
                let s = terms.map(f64::abs).sum::<f64>();
                let error = (c[i * n + j] as f64 - exact).abs();
                worst = worst.max(error / bound(kernel, k, s, start.abs()));
            }
        }
        worst
    }

    /// The shapes of an update (batch 256, hidden 256, Hopper's 15 + 3 inputs, 6 actor outputs,
    /// 1 critic output), plus odd sizes.
    const SHAPES: [(usize, usize, usize); 9] = [
        (256, 18, 256),
        (256, 256, 256),
        (256, 256, 1),
        (256, 256, 6),
        (6, 256, 256),
        (256, 6, 256),
        (5, 7, 3),
        (37, 70, 45),
        (1, 15, 256),
    ];

    /// (A transposed, B transposed) as `mlp` multiplies: forward x W^T, weight gradient dz^T x,
    /// input gradient dz W, both.
    const LAYOUTS: [(bool, bool); 4] = [(false, true), (true, false), (false, false), (true, true)];

    /// Every shape in every layout.
    pub(crate) fn cases() -> impl Iterator<Item = ((usize, usize, usize), (bool, bool))> {
        SHAPES.into_iter().flat_map(|s| LAYOUTS.map(|l| (s, l)))
    }

    /// [`SHAPES`] in [`LAYOUTS`], 1 and 2 threads.
    #[test]
    fn every_kernel_is_within_its_derived_error_bound_of_an_f64_reference() {
        let mut workers = Workers::default();
        for kernel in kernels() {
            for threads in [1, 2] {
                workers.install(threads, || {
                    for (shape, layout) in cases() {
                        for output in [Output::Overwrite, Output::Accumulate] {
                            for values in [Values::Random, Values::Biased] {
                                let ratio = worst_ratio(kernel, shape, layout, output, values);
                                assert!(ratio <= 1.0, "{kernel:?} {shape:?} {layout:?} {output:?} {values:?}: error {ratio:.3} x the bound");
                            }
                        }
                    }
                });
            }
        }
    }

    /// The arithmetic a kernel computes.
    fn numerics(kernel: Kernel) -> Numerics {
        match kernel {
            Kernel::Gemm | Kernel::Avx512 => Numerics::F32,
            Kernel::Fma(numerics) => numerics,
            Kernel::Amx(precision) | Kernel::Avx512Bf16(precision) => Numerics::Bf16(precision),
        }
    }

    /// The defined arithmetic one element at a time (`bf16`'s module docs): over the segments of
    /// k in order, c = fma(a_p, b_p, c) from +0 (one rounding), bf16 flushing subnormal sums;
    /// then added to the output once when accumulating.
    pub(crate) fn reference(
        numerics: Numerics,
        out: &mut [f32],
        output: Output,
        a: Mat<'_>,
        b: Mat<'_>,
    ) {
        use crate::fma::{segment, segment_count};
        let (parts_a, parts_b) = numerics.parts();
        let value =
            |x: f32, part: Option<crate::bf16::Part>| part.map_or(x, |p| crate::bf16::part(x, p));
        let flush = |x: f32| match numerics != Numerics::F32 && x.is_subnormal() {
            true => 0.0f32.copysign(x),
            false => x,
        };
        for i in 0..a.rows {
            for j in 0..b.cols {
                let mut c = 0.0f32;
                for s in 0..segment_count(parts_a) {
                    let (sa, sb) = (segment(parts_a, s), segment(parts_b, s));
                    for p in 0..a.cols {
                        c = flush(value(a.at(i, p), sa).mul_add(value(b.at(p, j), sb), c));
                    }
                }
                let o = &mut out[i * b.cols + j];
                *o = match output {
                    Output::Accumulate => flush(*o + c),
                    Output::Overwrite => c,
                };
            }
        }
    }

    #[test]
    fn every_kernel_but_gemm_gives_the_reference_bits_on_the_updates_shapes() {
        let mut workers = Workers::default();
        if crate::amx::available() && !crate::amx::sums_in_the_defined_order() {
            eprintln!("AMX's tiles do not sum in the defined order on this machine: bf16 runs on the FMA kernel here (see amx::sums_in_the_defined_order)");
        }
        if crate::avx512_bf16::available() && !crate::avx512_bf16::sums_in_the_defined_order() {
            eprintln!("vdpbf16ps does not sum in the defined order on this machine (see avx512_bf16's own test, which fails)");
        }
        let interchangeable = |k: &Kernel| match k {
            Kernel::Gemm => false,
            Kernel::Amx(_) => crate::amx::sums_in_the_defined_order(),
            Kernel::Avx512Bf16(_) => crate::avx512_bf16::sums_in_the_defined_order(),
            _ => true,
        };
        let kernels = kernels().into_iter().filter(interchangeable);
        for (kernel, threads) in kernels.flat_map(|k| [(k, 1), (k, 2)]) {
            workers.install(threads, || {
                for (shape, layout) in cases() {
                    for values in [Values::Random, Values::Tiny] {
                        let operands = Operands::new(shape, layout, values);
                        let (a, b) = operands.views();
                        for output in [Output::Overwrite, Output::Accumulate] {
                            let (mut ours, mut theirs) = (operands.c0.clone(), operands.c0.clone());
                            matmul_with(kernel, &mut ours, output, a, b);
                            reference(numerics(kernel), &mut theirs, output, a, b);
                            let bits = |c: &[f32]| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                            assert!(bits(&ours) == bits(&theirs), "{kernel:?} {threads} threads {shape:?} {layout:?} {values:?} {output:?}");
                        }
                    }
                }
            });
        }
    }

    #[test]
    fn the_bounds_tell_the_precisions_apart() {
        let kernel = |precision| bf16_kernel(precision).expect("a bf16 kernel on this CPU");
        // bf16's error on biased operands is far outside bf16x3's bound (and f32's), so the
        // bound test above would catch a bf16x3 that dropped its low parts.
        let shape = (64, 256, 64);
        let bf16 = worst_ratio(
            kernel(Precision::Bf16),
            shape,
            (false, true),
            Output::Overwrite,
            Values::Biased,
        );
        let as_x3 = bf16 * bound(kernel(Precision::Bf16), 256, 256.0, 0.0)
            / bound(kernel(Precision::Bf16x3), 256, 256.0, 0.0);
        assert!(
            bf16 > 0.1 && as_x3 > 10.0,
            "bf16 error {bf16:.3} of its bound, {as_x3:.1} of bf16x3's"
        );
    }

    #[test]
    fn the_learners_threads_flush_subnormals_whoever_built_rayons_global_pool() {
        // rayon's global pool built first, as other code in the process may, without flush-to-zero
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build_global();
        let underflows = || std::hint::black_box(f32::MIN_POSITIVE) * std::hint::black_box(0.5);
        assert!(rayon::broadcast(|_| underflows().is_subnormal())
            .iter()
            .all(|&s| s));
        let mut workers = Workers::default();
        for threads in [1, 2] {
            let flushed = workers.install(threads, || rayon::broadcast(|_| underflows() == 0.0));
            assert_eq!(flushed, vec![true; threads], "{threads} threads");
        }
        assert!(
            underflows().is_subnormal(),
            "the calling thread is left as it was"
        );
    }

    #[test]
    fn products_are_the_same_bits_with_one_or_two_threads() {
        let mut workers = Workers::default();
        for kernel in kernels() {
            let mut run = |threads| {
                let a: Vec<f32> = (0..256 * 256).map(|i| (i as f32 * 0.37).sin()).collect();
                let mut c = vec![0.0; 256 * 256];
                workers.install(threads, || {
                    assert_eq!(
                        super::threads(),
                        threads,
                        "the pool's products use its threads"
                    );
                    let (a, b) = (Mat::new(&a, 256, 256), Mat::new(&a, 256, 256).t());
                    matmul_with(kernel, &mut c, Output::Overwrite, a, b);
                });
                c
            };
            assert_eq!(run(1), run(2), "{kernel:?}");
        }
        assert_eq!(threads(), 1, "products outside the pool use this thread");
    }
}
