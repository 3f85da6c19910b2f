//! An observation's nonzero inputs to one layer, lane by lane: what the columns kernel
//! iterates over instead of every input.

use crate::dense::LANES;
use crate::kernel::Kernel;

/// The nonzero inputs of a layer, lane by lane: lane k's j-th nonzero input (its position and
/// value) at `[k][j]`, for j < `steps`; a lane with fewer is padded with (0, +0), a product that
/// leaves its sum unchanged. The invariant that makes `group`'s unchecked reads of the weights
/// sound: `positions[k][..steps]` are all below `inputs` (only `fill` writes them).
pub(crate) struct Entries<const STEPS: usize> {
    /// The layer's inputs (positions lie below).
    pub(super) inputs: usize,
    /// Steps in use: the most nonzero inputs of a lane.
    pub(super) steps: usize,
    /// Each lane's nonzero inputs.
    pub(super) lengths: [usize; LANES],
    /// Lane k's positions, `[k][..lengths[k]]` real, then pads up to `steps`.
    pub(super) positions: [[u32; STEPS]; LANES],
    /// Their values.
    pub(super) values: [[f32; STEPS]; LANES],
}

impl<const STEPS: usize> Entries<STEPS> {
    /// No entries.
    pub(super) const EMPTY: Self = Entries {
        inputs: 0,
        steps: 0,
        lengths: [0; LANES],
        positions: [[0; STEPS]; LANES],
        values: [[0.0; STEPS]; LANES],
    };

    /// The inputs `x[..n]` (lane order) that are not ±0, without a branch per input; on the
    /// AVX-512 kernel 16 at a time (`simd512`'s compress, the whole fill in one AVX-512
    /// function).
    #[inline(always)]
    pub(super) fn fill(&mut self, kernel: Kernel, x: &[f32], n: usize) {
        #[cfg(target_arch = "x86_64")]
        if let Some(avx512) = kernel.zmm() {
            return avx512.fill_entries(self, x, n);
        }
        let _ = kernel;
        self.fill_with(x, n, compress_nonzero);
    }

    /// [`Entries::fill`] with `compress(inputs, first, lane)` writing the positions (from
    /// `first`) and values of the nonzero `inputs` to the front of `lane`; how many.
    #[inline(always)]
    pub(crate) fn fill_with(
        &mut self,
        x: &[f32],
        n: usize,
        mut compress: impl FnMut(&[f32], usize, Lane<STEPS>) -> usize,
    ) {
        debug_assert!(
            n <= x.len() && n <= LANES * STEPS,
            "the scratch holds the layer"
        );
        let n = n.min(x.len()).min(LANES * STEPS);
        let mut lengths = [0usize; LANES];
        let (mut lane_start, lanes) = (0, self.positions.iter_mut().zip(&mut self.values));
        for (k, (lane, length)) in lanes.zip(&mut lengths).enumerate() {
            let lane_end = lane_start + (n + LANES - 1 - k) / LANES;
            let inputs = x.get(lane_start..lane_end).unwrap_or(&[]);
            *length = compress(inputs, lane_start, lane);
            lane_start = lane_end;
        }
        self.inputs = n;
        self.lengths = lengths;
        self.steps = lengths.iter().copied().max().unwrap_or(0).min(STEPS);
        let lanes = self.positions.iter_mut().zip(&mut self.values);
        for ((positions, values), length) in lanes.zip(lengths) {
            // 16 at a time (one register each; a call of memset costs more than these few)
            for pad in (length..self.steps).step_by(16) {
                zero_from(positions, pad);
                zero_from(values, pad);
            }
        }
    }
}

/// `lane[at..at + 16]` (or to its end) set to zero, as one 16-wide store where it fits.
#[inline(always)]
fn zero_from<T: Copy + Default, const STEPS: usize>(lane: &mut [T; STEPS], at: usize) {
    match lane
        .get_mut(at..)
        .and_then(|rest| rest.first_chunk_mut::<16>())
    {
        Some(chunk) => *chunk = [T::default(); 16],
        None => lane.get_mut(at..).unwrap_or(&mut []).fill(T::default()),
    }
}

/// One lane's positions and values.
pub(crate) type Lane<'l, const STEPS: usize> = (&'l mut [u32; STEPS], &'l mut [f32; STEPS]);

/// Writes the positions (from `first`) and values of the nonzero `inputs` to the front of
/// `lane` (which holds them all: `inputs.len() <= STEPS`); how many.
#[inline(always)]
fn compress_nonzero<const STEPS: usize>(
    inputs: &[f32],
    first: usize,
    (positions, values): Lane<STEPS>,
) -> usize {
    let mut length = 0;
    for (p, value) in (first..).zip(inputs) {
        // written at the next slot, kept only if nonzero
        if let (Some(position), Some(slot)) = (positions.get_mut(length), values.get_mut(length)) {
            (*position, *slot) = (p as u32, *value);
        }
        length += usize::from(*value != 0.0);
    }
    length
}
