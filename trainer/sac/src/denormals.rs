//! Flush-to-zero for the learner's float arithmetic.
//!
//! Adam's moments of a parameter whose gradient is zero (a dead ReLU unit) decay geometrically
//! (m ← 0.9 m, v ← 0.999 v) through the subnormal range, and x86 cores take a slow microcode path
//! for every subnormal operand: measured with `perf` on a Hopper run at step 300k, `Adam::step`
//! took 24% of the time. With MXCSR's FTZ (results) and DAZ (operands) bits set, subnormals are
//! zeros: a value below 2^-126 ≈ 1.2e-38 is far below anything the update can resolve. The
//! arithmetic stays deterministic; only the learner's threads are switched (physics in the FMU
//! and the exported runtime are not), and the previous mode comes back when the guard drops.

/// MXCSR bits: flush results to zero (FTZ, bit 15) and treat subnormal operands as zero (DAZ, bit 6).
#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = (1 << 15) | (1 << 6);

/// While alive, the calling thread flushes subnormals to zero; dropping it restores the mode.
#[must_use = "the mode is restored when the guard drops"]
pub struct FlushToZero {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

impl FlushToZero {
    /// Switches the calling thread to flush-to-zero.
    pub fn enable() -> FlushToZero {
        #[cfg(target_arch = "x86_64")]
        {
            let saved = read_mxcsr();
            write_mxcsr(saved | FTZ_DAZ);
            FlushToZero { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        FlushToZero {}
    }
}

impl Drop for FlushToZero {
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        write_mxcsr(self.saved);
    }
}

/// Switches the calling thread to flush-to-zero for good (the threads of the learner's pool, `matmul::Workers`).
pub fn enable_for_thread() {
    std::mem::forget(FlushToZero::enable());
}

#[cfg(target_arch = "x86_64")]
fn read_mxcsr() -> u32 {
    let mut value = 0u32;
    // SAFETY: stmxcsr stores the 32-bit control register into the pointed-to local.
    unsafe {
        std::arch::asm!("stmxcsr [{}]", in(reg) &mut value, options(nostack, preserves_flags))
    };
    value
}

#[cfg(target_arch = "x86_64")]
fn write_mxcsr(value: u32) {
    // SAFETY: ldmxcsr loads a control word read from MXCSR with only FTZ/DAZ changed, both
    // valid bits on every x86_64 CPU (DAZ since SSE2 steppings that x86_64 requires).
    unsafe {
        std::arch::asm!("ldmxcsr [{}]", in(reg) &value, options(nostack, readonly, preserves_flags))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subnormals_flush_inside_the_guard_only() {
        let tiny = std::hint::black_box(f32::MIN_POSITIVE);
        let half = std::hint::black_box(0.5f32);
        assert!((tiny * half).is_subnormal());
        {
            let _guard = FlushToZero::enable();
            assert_eq!(std::hint::black_box(tiny * half), 0.0);
            let subnormal = std::hint::black_box(f32::from_bits(1));
            assert_eq!(
                std::hint::black_box(subnormal * 2.0),
                0.0,
                "DAZ: operand read as 0"
            );
        }
        assert!(std::hint::black_box(tiny * half).is_subnormal());
    }
}
