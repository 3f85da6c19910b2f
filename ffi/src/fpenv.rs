//! The floating-point environment around every call: the caller's control register is saved,
//! the default one (round to nearest, no flush-to-zero, denormals kept, every exception masked)
//! is set, and the caller's is put back afterwards, even on a panic. So a host that runs with
//! FTZ/DAZ (common in real-time loops), another rounding mode or unmasked exceptions gets the
//! same bits, and no trap, from `policy_act` as every other host; and its own mode is untouched
//! (the status flags raised inside the call are discarded with the rest of the register).
//!
//! x86-64: MXCSR (`stmxcsr` / `ldmxcsr`). AArch64: FPCR (`mrs` / `msr`). Other targets: nothing
//! is changed (their arithmetic follows the caller's mode). The register is written only when it
//! differs from the default. The `asm!` blocks are not `nomem`, so the compiler keeps every
//! load of the caller's data after the first and every store of results before the second.

/// Runs `f` under the default floating-point environment, then restores the caller's.
pub fn with_default_environment<T>(f: impl FnOnce() -> T) -> T {
    let saved = register::read();
    let _restore = (saved != register::DEFAULT).then(|| {
        register::write(register::DEFAULT);
        Restore(saved)
    });
    f()
}

/// Puts the caller's control register back when dropped.
struct Restore(register::Value);

impl Drop for Restore {
    fn drop(&mut self) {
        register::write(self.0);
    }
}

#[cfg(target_arch = "x86_64")]
mod register {
    use std::arch::asm;

    /// MXCSR.
    pub(super) type Value = u32;
    /// MXCSR's reset value: all six exceptions masked, round to nearest, FTZ and DAZ off.
    pub(super) const DEFAULT: Value = 0x1f80;

    pub(super) fn read() -> Value {
        let mut value: Value = 0;
        // SAFETY: stores the 32-bit MXCSR into `value`.
        unsafe { asm!("stmxcsr [{}]", in(reg) &mut value, options(nostack, preserves_flags)) };
        value
    }

    pub(super) fn write(value: Value) {
        // SAFETY: loads a valid MXCSR (the caller's own, or the reset value).
        unsafe { asm!("ldmxcsr [{}]", in(reg) &value, options(nostack, preserves_flags)) };
    }
}

#[cfg(target_arch = "aarch64")]
mod register {
    use std::arch::asm;

    /// FPCR.
    pub(super) type Value = u64;
    /// FPCR all zero: round to nearest, FZ/FZ16/AH/FIZ off, no default NaN, no traps.
    pub(super) const DEFAULT: Value = 0;

    pub(super) fn read() -> Value {
        let value: Value;
        // SAFETY: reads FPCR.
        unsafe { asm!("mrs {}, fpcr", out(reg) value, options(nostack, preserves_flags)) };
        value
    }

    pub(super) fn write(value: Value) {
        // SAFETY: writes a valid FPCR (the caller's own, or all zero).
        unsafe { asm!("msr fpcr, {}", in(reg) value, options(nostack, preserves_flags)) };
    }
}

#[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
mod register {
    /// Nothing to save on this target.
    pub(super) type Value = ();
    pub(super) const DEFAULT: Value = ();

    pub(super) fn read() -> Value {}

    pub(super) fn write(_: Value) {}
}
