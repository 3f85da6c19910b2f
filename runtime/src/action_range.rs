//! The one home of the action map: an FMU input's range `[low, high]` and the affine map of the
//! agent's action `a ∈ [-1, 1]` onto it.
//!
//! ```text
//! u = (high/2 + low/2) + (high/2 - low/2) a   f32: what a policy file applies (`Policy::act`)
//! u = low + (a + 1)/2 (high - low)            f64: what training applies (fmu-env's `FmuEnv::step`)
//! ```
//!
//! The same map in two roundings, each kept because bits depend on it: the f32 one is the shipped
//! policies' arithmetic (their golden evaluations), the f64 one is every training run's. On
//! ranges whose ends and half-width are exact in both (as `[-1, 1]` and `[-2, 2]`) the two agree
//! bit for bit for every `a` with `|a| >= 2^-29` (`a + 1` exact in f64). Nothing inverts the map:
//! a host holding FMU values steps in FMU units (`FmuEnv::step_inputs`).

/// An FMU input's range: the value the action -1 maps to, and the value +1 maps to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActionRange<T> {
    /// FMU input value of the action -1.
    pub low: T,
    /// FMU input value of the action +1.
    pub high: T,
}

impl ActionRange<f32> {
    /// The policy file's map: `(high/2 + low/2) + (high/2 - low/2) x` clamped to `[low, high]`
    /// (rounding may overshoot by an ulp; an unbounded head saturates); None when not finite.
    #[inline]
    pub fn to_input(self, x: f32) -> Option<f32> {
        let (half_low, half_high) = (0.5 * self.low, 0.5 * self.high);
        let scaled = (half_high + half_low) + (half_high - half_low) * x;
        scaled
            .is_finite()
            .then(|| scaled.max(self.low).min(self.high))
    }
}

impl ActionRange<f64> {
    /// The training env's map: `a` clipped to `[-1, 1]`, then `low + (a + 1)/2 (high - low)`.
    #[inline]
    pub fn to_input(self, a: f64) -> f64 {
        let a = a.clamp(-1.0, 1.0);
        self.low + (a + 1.0) * 0.5 * (self.high - self.low)
    }
}

#[cfg(test)]
mod tests {
    use super::ActionRange;

    /// The two roundings agree on the shipped FMUs' ranges: on -1 to 1 in steps of 2^-12, and on
    /// 4096 values with full 24-bit mantissas (where `low + (x + 1)/2 (high - low)` in f32 would
    /// round `x + 1`).
    #[test]
    fn f32_and_f64_maps_agree_on_the_shipped_ranges() {
        for (low, high) in [(-1.0f32, 1.0f32), (-2.0, 2.0)] {
            let (narrow, wide) = (
                ActionRange { low, high },
                ActionRange {
                    low: f64::from(low),
                    high: f64::from(high),
                },
            );
            let grid = (-4096..=4096).map(|k| k as f32 / 4096.0);
            let full = (1..=4096).map(|k| libm::sinf(k as f32 * 0.618_034));
            for a in grid.chain(full) {
                let u = narrow.to_input(a).unwrap();
                assert_eq!(
                    f64::from(u),
                    wide.to_input(f64::from(a)),
                    "{low} {high} {a}"
                );
            }
        }
    }

    /// The f64 map keeps training's rounding, `low + (a + 1)/2 (high - low)`: on [0, 0.1] this
    /// action gives ...9a, where the f32 map's order would give ...a0 (a run's bits depend on it).
    #[test]
    fn f64_map_keeps_the_training_rounding() {
        let range = ActionRange {
            low: 0.0f64,
            high: 0.1,
        };
        let a = f64::from(f32::from_bits(0xbf6d_264b));
        assert_eq!(range.to_input(a).to_bits(), 0x3f6e_2921_9999_999a);
    }

    /// Both maps send -1, 0 and 1 to low, the midpoint and high, and keep within the range.
    #[test]
    fn ends_and_midpoint() {
        let narrow = ActionRange {
            low: 0.0f32,
            high: 3.0,
        };
        let wide = ActionRange {
            low: 0.0f64,
            high: 3.0,
        };
        assert_eq!(
            [-1.0, 0.0, 1.0, 7.0].map(|x| narrow.to_input(x).unwrap()),
            [0.0, 1.5, 3.0, 3.0]
        );
        assert_eq!(
            [-1.0, 0.0, 1.0, -7.0].map(|a| wide.to_input(a)),
            [0.0, 1.5, 3.0, 0.0]
        );
        assert_eq!(narrow.to_input(f32::NAN), None);
        assert_eq!(narrow.to_input(f32::INFINITY), None);
    }
}
