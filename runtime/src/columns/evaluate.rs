//! `act` and `act_batch` of a packed policy: the packed layers group by group (each group's
//! weights used for every observation of a block before the next group's), then the last layer
//! on a row kernel.
#![allow(unsafe_code)]

use super::group::PackedWeights;
use super::{blocks, group_of_size, groups, lane_order, Entries, GroupJob, Packed, BLOCK};
use crate::batch::{observation, Batch, BatchError};
use crate::dense::{Dense, Overflow, LANES};
use crate::error::ActError;
use crate::format::MAX_WIDTH;
use crate::kernel::Kernel;

/// What a block of B observations is computed in: two activation buffers of width W each, and
/// each observation's nonzero inputs (STEPS = W / 8).
struct Scratch<const B: usize, const W: usize, const STEPS: usize> {
    buffers: [[[f32; W]; B]; 2],
    entries: [Entries<STEPS>; B],
}

impl<const B: usize, const W: usize, const STEPS: usize> Scratch<B, W, STEPS> {
    /// Zeroed scratch.
    fn new() -> Self {
        Scratch {
            buffers: [[[0.0; W]; B]; 2],
            entries: [const { Entries::EMPTY }; B],
        }
    }
}

/// The widest policy the small scratch holds (4 KiB for one observation; any legal width: 16).
const NARROW: usize = 256;
/// Observations a batch block holds.
const BATCH: usize = 8;
/// Scratch for a batch block of a policy at most 256 wide: 8 x 4 KiB.
type Block = Scratch<BATCH, NARROW, { NARROW / LANES }>;

impl Packed<'_, '_> {
    /// [`crate::Policy::act`]'s result, on the fastest kernel this CPU runs for packed layers.
    pub fn act(&self, observation: &[f32], action: &mut [f32]) -> Result<(), ActError> {
        self.act_with(Kernel::best_batch(), observation, action)
    }

    /// [`Packed::act`] on a chosen kernel: AVX-512 registers for the packed layers on the
    /// AVX-512 kernel, plain arrays on the others; the last layer on `kernel` (same bits).
    #[cfg_attr(feature = "no-panic", no_panic::no_panic)]
    pub fn act_with(
        &self,
        kernel: Kernel,
        observation: &[f32],
        action: &mut [f32],
    ) -> Result<(), ActError> {
        self.policy.check_lengths(observation, action)?;
        match self.widest() <= NARROW {
            true => self.act_in::<NARROW, { NARROW / LANES }>(kernel, observation, action),
            false => self.act_in::<MAX_WIDTH, { MAX_WIDTH / LANES }>(kernel, observation, action),
        }
    }

    /// [`Packed::act_with`] in scratch for widths up to W (a frame of its own, so that a call
    /// needs only its own width's stack).
    #[inline(never)]
    fn act_in<const W: usize, const STEPS: usize>(
        &self,
        kernel: Kernel,
        observation: &[f32],
        action: &mut [f32],
    ) -> Result<(), ActError> {
        let scratch = &mut Scratch::<1, W, STEPS>::new();
        let [failed] = self.outputs(kernel, [Ok(observation)], scratch);
        if let Some(error) = failed {
            return Err(error);
        }
        let [_, [last]] = &scratch.buffers;
        self.policy.scale_actions(last, action)
    }

    /// The widest layer's width (inputs or outputs).
    fn widest(&self) -> usize {
        let widths = self.policy.layers().map(|l| l.inputs.max(l.outputs));
        widths.max().unwrap_or(0)
    }

    /// [`crate::Policy::act_batch`]'s result, in blocks of 8 observations on [`Packed::act`]'s
    /// kernel (each group of rows' weights read once per block); a policy wider than 256 runs
    /// `Policy::act_batch` itself.
    pub fn act_batch(
        &self,
        observations: &[f32],
        actions: &mut [f32],
        batch: Batch,
    ) -> Result<(), BatchError> {
        self.act_batch_with(Kernel::best_batch(), observations, actions, batch)
    }

    /// [`Packed::act_batch`] on a chosen kernel (see [`Packed::act_with`]).
    pub fn act_batch_with(
        &self,
        kernel: Kernel,
        observations: &[f32],
        actions: &mut [f32],
        batch: Batch,
    ) -> Result<(), BatchError> {
        if self.widest() > NARROW {
            // one observation at a time would be slower than the policy's own batch paths
            // (15-512-512-3 on Zen 5: 6.05 against 4.61 µs per observation in lanes)
            return self
                .policy
                .act_batch_with(kernel, observations, actions, batch);
        }
        self.policy.check_strides(batch)?;
        self.in_blocks(kernel, (observations, actions), batch)
    }

    /// The batch in blocks of 8 rows, each in the same scratch (a frame of its own, so that the
    /// other batch paths' buffers do not add to its stack).
    #[inline(never)]
    fn in_blocks(
        &self,
        kernel: Kernel,
        (observations, actions): (&[f32], &mut [f32]),
        batch: Batch,
    ) -> Result<(), BatchError> {
        let scratch = &mut Block::new();
        let mut start = 0;
        while start < batch.rows {
            let rows = start..batch.rows.min(start + BATCH);
            self.batch_block(
                kernel,
                rows.clone(),
                (observations, actions),
                batch,
                scratch,
            )?;
            start = rows.end;
        }
        Ok(())
    }

    /// Rows `rows` (at most B) of the batch through every layer, in `scratch`.
    fn batch_block<const B: usize, const W: usize, const STEPS: usize>(
        &self,
        kernel: Kernel,
        rows: core::ops::Range<usize>,
        (observations, actions): (&[f32], &mut [f32]),
        batch: Batch,
        scratch: &mut Scratch<B, W, STEPS>,
    ) -> Result<(), BatchError> {
        let size = self.policy.observation_size();
        let rows_in = |lane: usize| {
            let row = rows.start + lane;
            match row < rows.end {
                true => observation(observations, row, batch.observation_stride, size),
                false => Err(0),
            }
        };
        let mut failed = self.outputs(kernel, core::array::from_fn(rows_in), scratch);
        let ([_, last], actions_in) = (&scratch.buffers, self.policy.action_size());
        let copy = |lane: usize, out: &mut [f32]| {
            let last = last.get(lane).into_iter().flatten().take(actions_in);
            for (out, value) in out.iter_mut().zip(last) {
                *out = *value;
            }
        };
        self.policy
            .write_actions(rows, &mut failed, copy, actions, batch)
    }

    /// `x_0` of each observation into `front` (in lane order for a packed first layer), through
    /// `back` (natural order); each observation's error as `act` gives it.
    fn inputs<const B: usize, const W: usize>(
        &self,
        observations: [Result<&[f32], usize>; B],
        [front, back]: &mut [[[f32; W]; B]; 2],
    ) -> [Option<ActError>; B] {
        let lanes_first = self.policy.layer_count() > 1;
        let n = self.policy.observation_size();
        let mut failed = [None; B];
        let buffers = front.iter_mut().zip(back.iter_mut());
        for ((observation, failed), (x, natural)) in
            observations.into_iter().zip(&mut failed).zip(buffers)
        {
            *failed = self.policy.input(observation, natural).err();
            match lanes_first {
                true => copy_in(lane_order(n), natural, x),
                false => copy_in(0..n, natural, x),
            }
        }
        failed
    }

    /// The last layer's outputs for B observations (`Err(found)`: the buffer holds only `found`
    /// of its floats), into `scratch.buffers[1]`; each observation's error as `act` gives it.
    fn outputs<const B: usize, const W: usize, const STEPS: usize>(
        &self,
        kernel: Kernel,
        observations: [Result<&[f32], usize>; B],
        scratch: &mut Scratch<B, W, STEPS>,
    ) -> [Option<ActError>; B] {
        let mut failed = self.inputs(observations, &mut scratch.buffers);
        let packed = self.policy.layer_count().saturating_sub(1);
        let [front, back] = &mut scratch.buffers;
        let (mut x, mut y) = (front, back);
        let layers = self.policy.layers().zip(self.starts);
        for (stage, (layer, start)) in (1..).zip(layers).take(packed) {
            let floats = self.floats.get(start..).unwrap_or(&[]);
            let weights = PackedWeights {
                layer: *layer,
                floats,
            };
            forward_packed(
                kernel,
                weights,
                (&*x, &mut *y),
                &mut scratch.entries,
                &mut failed,
                stage,
            );
            core::mem::swap(&mut x, &mut y);
        }
        let last = self
            .policy
            .layers()
            .nth(packed)
            .copied()
            .unwrap_or(Dense::EMPTY);
        let stage = packed + 1;
        for ((x, y), failed) in x.iter().zip(y.iter_mut()).zip(&mut failed) {
            if failed.is_none() {
                *failed = last
                    .forward(kernel, x, y)
                    .err()
                    .map(|index| ActError::Overflow { stage, index });
            }
        }
        if packed % 2 == 1 {
            // the last layer's outputs are in `front`: move them to `back`
            let [front, back] = &mut scratch.buffers;
            core::mem::swap(front, back);
        }
        failed
    }
}

/// `x[p] = natural[i]` for the p-th input i of `order`.
#[inline(always)]
fn copy_in(order: impl Iterator<Item = usize>, natural: &[f32], x: &mut [f32]) {
    for (x, i) in x.iter_mut().zip(order) {
        *x = natural.get(i).copied().unwrap_or(0.0);
    }
}

/// A packed layer for the observations of a block not yet failed, group by group (each group's
/// weights used for every observation before the next), in AVX-512 registers on the AVX-512
/// kernel, else on arrays; an observation whose pre-activation is not finite fails with `act`'s
/// error.
#[inline(always)]
fn forward_packed<const B: usize, const W: usize, const STEPS: usize>(
    kernel: Kernel,
    weights: PackedWeights,
    (x, y): (&[[f32; W]; B], &mut [[f32; W]; B]),
    entries: &mut [Entries<STEPS>; B],
    failed: &mut [Option<ActError>; B],
    stage: usize,
) {
    let layer = weights.layer;
    for ((x, entries), failed) in x.iter().zip(entries.iter_mut()).zip(&*failed) {
        if failed.is_none() {
            entries.fill(kernel, x, layer.inputs);
        }
    }
    let mut finite = [true; B];
    for group in groups(blocks(layer.outputs)) {
        let group_weights = weights.group(group);
        let live = y.iter_mut().zip(&*entries).zip(&mut finite).zip(&*failed);
        for (((y, entries), finite), _) in live.filter(|(_, failed)| failed.is_none()) {
            let rows = group.0 * BLOCK..layer.outputs.min(W);
            let y = y.get_mut(rows).unwrap_or(&mut []);
            let (weights, bias) = group_weights;
            let job = GroupJob {
                size: group.1,
                weights,
                bias,
                entries,
                activation: layer.activation,
                y,
            };
            *finite &= group_on(kernel, job);
        }
    }
    for ((x, finite), failed) in x.iter().zip(finite).zip(failed) {
        if failed.is_none() && !finite {
            let index = first_overflow(&layer, x);
            *failed = Some(ActError::Overflow { stage, index });
        }
    }
}

/// [`group_of_size`] on `kernel`'s registers.
#[inline(always)]
fn group_on<const STEPS: usize>(kernel: Kernel, job: GroupJob<STEPS>) -> bool {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx512) = kernel.zmm() {
        return avx512.columns_group(job);
    }
    let _ = kernel;
    // SAFETY: the array operations are plain Rust.
    unsafe { group_of_size::<[f32; BLOCK], STEPS>(job) }
}

/// The first output of `layer` whose pre-activation is not finite, for inputs `x` in lane order:
/// the scalar kernel's answer, on the inputs put back in natural order.
#[cold]
#[inline(never)]
fn first_overflow(layer: &Dense, x: &[f32]) -> usize {
    let mut natural = [0.0f32; MAX_WIDTH];
    for (i, x) in lane_order(layer.inputs).zip(x) {
        if let Some(slot) = natural.get_mut(i) {
            *slot = *x;
        }
    }
    let mut overflow = Overflow::NONE;
    // exactly the layer's inputs, as `Dense::forward` passes them (the last n mod 8 go to lanes)
    overflow.find(layer, 0, natural.get(..layer.inputs).unwrap_or(&[]));
    let first = overflow.result().err();
    debug_assert!(
        first.is_some(),
        "the scalar kernel finds the packed layer's overflow"
    );
    first.unwrap_or(0)
}
