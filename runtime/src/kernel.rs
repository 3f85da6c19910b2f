//! Which implementation computes the layers' `act(W x + b)`. Every kernel follows the summation order of
//! [`crate::dense`] with one multiply and one add per term (never an FMA), so all of them give
//! the same bits; [`Kernel::best`] picks the fastest this CPU runs.
//!
//! The rule for choosing (no `std`, so no `is_x86_feature_detected!`): on x86-64 the AVX kernel
//! runs if the build already enables `avx` (e.g. `-C target-cpu=native`), or else if CPUID
//! reports AVX and OSXSAVE and XCR0 shows the OS saves the YMM registers; the AVX-512 kernel
//! likewise with `avx512f` (and `popcnt`), CPUID's AVX512F and POPCNT and XCR0's opmask and ZMM
//! state. Each answer is
//! computed once and cached in an atomic. Each kernel holds a token (`simd::Avx`,
//! `simd512::Avx512`) that only its check makes, which is what makes calling its
//! `#[target_feature]` code sound. Other targets run the scalar kernel (which the compiler
//! vectorises for their baseline SIMD, e.g. NEON).
//!
//! [`Kernel::best`] is AVX where the CPU has it, also on AVX-512 CPUs: timed on Zen 5 (`cargo
//! bench -p policy-ffi --bench act_table`, the runtime README's table), the AVX-512 kernel ties
//! it (half the multiplies and adds, but a shuffle per register, and both wait on L2).
//! For batches and for a packed policy ([`crate::Packed`], whose columns kernel is AVX-512 code),
//! [`Kernel::best_batch`] is AVX-512 where the CPU has it.

use crate::dense::{Dense, Overflow};

/// A `W x` implementation that this CPU can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Kernel(Kind);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    Avx(crate::simd::Avx),
    #[cfg(target_arch = "x86_64")]
    Avx512(crate::simd512::Avx512),
}

impl Kernel {
    /// Plain Rust, four rows at a time; runs everywhere.
    pub const SCALAR: Kernel = Kernel(Kind::Scalar);

    /// The AVX kernel (8 lanes in one 256-bit register, four rows at a time), if this CPU runs it.
    pub fn avx() -> Option<Kernel> {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx) = crate::simd::Avx::detect() {
            return Some(Kernel(Kind::Avx(avx)));
        }
        None
    }

    /// The AVX-512 kernel (two rows' 8 lanes in one 512-bit register, four rows at a time),
    /// if this CPU runs it.
    pub fn avx512() -> Option<Kernel> {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx512) = crate::simd512::Avx512::detect() {
            return Some(Kernel(Kind::Avx512(avx512)));
        }
        None
    }

    /// The fastest kernel this CPU runs, as far as measured (what [`crate::Policy::act`] uses).
    pub fn best() -> Kernel {
        Kernel::avx().unwrap_or(Kernel::SCALAR)
    }

    /// The fastest kernel for [`crate::Policy::act_batch`] and for [`crate::Packed`]: AVX-512
    /// where the CPU has it (batches in blocks of 16 lanes, 2.5x the rows path per Hopper
    /// observation on Zen 5; a packed policy's columns in 512-bit registers), else
    /// [`Kernel::best`].
    pub fn best_batch() -> Kernel {
        Kernel::avx512().unwrap_or(Kernel::best())
    }

    /// Every kernel this CPU runs, scalar first.
    pub fn available() -> impl Iterator<Item = Kernel> {
        [Some(Kernel::SCALAR), Kernel::avx(), Kernel::avx512()]
            .into_iter()
            .flatten()
    }

    /// `"scalar"`, `"avx"` or `"avx512"`.
    pub fn name(self) -> &'static str {
        match self.0 {
            Kind::Scalar => "scalar",
            #[cfg(target_arch = "x86_64")]
            Kind::Avx(_) => "avx",
            #[cfg(target_arch = "x86_64")]
            Kind::Avx512(_) => "avx512",
        }
    }

    /// The AVX-512 token of the AVX-512 kernel (for the batch kernel's 16 lanes).
    #[cfg(target_arch = "x86_64")]
    pub(crate) fn zmm(self) -> Option<crate::simd512::Avx512> {
        match self.0 {
            Kind::Avx512(avx512) => Some(avx512),
            _ => None,
        }
    }

    /// `y = act(W x + b)` for `layer`, in the lane order (see [`Dense::forward`]).
    #[inline(always)]
    pub(crate) fn forward(self, layer: &Dense, x: &[f32], y: &mut [f32], overflow: &mut Overflow) {
        match self.0 {
            Kind::Scalar => layer.forward_scalar(x, y, overflow),
            #[cfg(target_arch = "x86_64")]
            Kind::Avx(avx) => avx.forward(layer, x, y, overflow),
            #[cfg(target_arch = "x86_64")]
            Kind::Avx512(avx512) => avx512.forward(layer, x, y, overflow),
        }
    }
}
