//! Which implementation computes the layers' `act(W x + b)`. Every kernel follows the summation order of
//! [`crate::dense`] with one multiply and one add per term (never an FMA), so all of them give
//! the same bits; [`Kernel::best`] picks the fastest this CPU runs.
//!
//! The rule for choosing (no `std`, so no `is_x86_feature_detected!`): on x86-64 the AVX kernel
//! runs if the build already enables `avx` (e.g. `-C target-cpu=native`), or else if CPUID
//! reports AVX and OSXSAVE and XCR0 shows the OS saves the YMM registers; the answer is computed
//! once and cached in an atomic. The AVX kernel holds a `simd::Avx` token that only that check
//! makes, which is what makes calling the `#[target_feature(enable = "avx")]` code sound. Other targets run the
//! scalar kernel (which the compiler vectorises for their baseline SIMD, e.g. NEON).

use crate::dense::{Dense, Overflow};

/// A `W x` implementation that this CPU can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Kernel(Kind);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    Avx(crate::simd::Avx),
}

impl Kernel {
    /// Plain Rust, four rows at a time; runs everywhere.
    pub const SCALAR: Kernel = Kernel(Kind::Scalar);

    /// The AVX kernel (8 lanes in one 256-bit register, eight rows at a time), if this CPU runs it.
    pub fn avx() -> Option<Kernel> {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx) = crate::simd::Avx::detect() {
            return Some(Kernel(Kind::Avx(avx)));
        }
        None
    }

    /// The fastest kernel this CPU runs (what [`crate::Policy::act`] uses).
    pub fn best() -> Kernel {
        Kernel::avx().unwrap_or(Kernel::SCALAR)
    }

    /// Every kernel this CPU runs, scalar first.
    pub fn available() -> impl Iterator<Item = Kernel> {
        [Some(Kernel::SCALAR), Kernel::avx()].into_iter().flatten()
    }

    /// `"scalar"` or `"avx"`.
    pub fn name(self) -> &'static str {
        match self.0 {
            Kind::Scalar => "scalar",
            #[cfg(target_arch = "x86_64")]
            Kind::Avx(_) => "avx",
        }
    }

    /// `y = act(W x + b)` for `layer`, in the lane order (see [`Dense::forward`]).
    #[inline(always)]
    pub(crate) fn forward(self, layer: &Dense, x: &[f32], y: &mut [f32], overflow: &mut Overflow) {
        match self.0 {
            Kind::Scalar => layer.forward_scalar(x, y, overflow),
            #[cfg(target_arch = "x86_64")]
            Kind::Avx(avx) => avx.forward(layer, x, y, overflow),
        }
    }
}
