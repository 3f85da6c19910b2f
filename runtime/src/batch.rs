//! `act_batch`: the policy on n observations at once, the same bits as n calls of `act`.
//!
//! Two ways through a block of observations, both only reordering `act`'s operations:
//! - rows ([`BATCH_BLOCK`] observations): in each layer, every block of rows (as many as keep
//!   about 16 KiB of weights, so they stay in L1) is computed for all observations of the block
//!   before the next rows are read, each output by the kernel code of `act` (a layer restricted
//!   to some rows, `Dense::rows`, has the whole layer's bits);
//! - lanes (16 observations, the AVX-512 kernel, policies at most [`WIDE_BLOCK_WIDTH`] wide):
//!   each observation in one lane of a 512-bit register through every layer (`crate::across`),
//!   each weight read once per block and broadcast; 2.5x the rows' speed on Zen 5.
//!
//! Either way the activations of a block live on the stack (64 KiB). A packed policy
//! (`crate::columns`) has its own batch path, faster again on AVX-512 CPUs.

use crate::dense::Dense;
use crate::error::ActError;
use crate::format::MAX_WIDTH;
use crate::kernel::Kernel;
use crate::policy::Policy;

/// Observations evaluated together by rows (their activations: 2 x 8 x 4 KiB).
pub const BATCH_BLOCK: usize = 8;

/// The widest layer a block of 16 lanes holds (its activations: 2 x 16 x 512 f32, 64 KiB).
pub(crate) const WIDE_BLOCK_WIDTH: usize = 512;

/// Weights per block of rows read for a whole block of observations (16 KiB of f32).
const WEIGHTS_PER_ROW_BLOCK: usize = 4096;

/// Where a batch's observations and actions lie: row i of each at `i * stride` floats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Batch {
    /// Observations (and actions) in the batch.
    pub rows: usize,
    /// Floats from one observation to the next (at least the observation size).
    pub observation_stride: usize,
    /// Floats from one action to the next (at least the action size).
    pub action_stride: usize,
}

/// The first observation of a batch that `act` would refuse, and why.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BatchError {
    /// Its row in the batch.
    pub row: usize,
    /// What `act` would return for it (a length error for a row the buffers do not hold).
    pub error: ActError,
}

impl Policy<'_> {
    /// The actions for `batch.rows` observations, row i read from `observations[i * stride..]`
    /// and written to `actions[i * stride..]`: the bits of `act` on each row. On error, the rows
    /// before [`BatchError::row`] hold their actions, the others unspecified values.
    pub fn act_batch(
        &self,
        observations: &[f32],
        actions: &mut [f32],
        batch: Batch,
    ) -> Result<(), BatchError> {
        self.act_batch_with(Kernel::best_batch(), observations, actions, batch)
    }

    /// [`Policy::act_batch`] with a chosen kernel (the bits are the same).
    pub fn act_batch_with(
        &self,
        kernel: Kernel,
        observations: &[f32],
        actions: &mut [f32],
        batch: Batch,
    ) -> Result<(), BatchError> {
        self.check_strides(batch)?;
        #[cfg(target_arch = "x86_64")]
        if let Some(avx512) = kernel.zmm() {
            if self
                .layers()
                .all(|l| l.inputs.max(l.outputs) <= WIDE_BLOCK_WIDTH)
            {
                return self.act_batch_in_lanes(avx512, observations, actions, batch);
            }
        }
        let mut start = 0;
        while start < batch.rows {
            let end = batch.rows.min(start + BATCH_BLOCK);
            self.block(kernel, (start, end), observations, actions, batch)?;
            start = end;
        }
        Ok(())
    }

    /// The batch's strides hold an observation and an action (else row 0's length error).
    pub(crate) fn check_strides(&self, batch: Batch) -> Result<(), BatchError> {
        let (observation_size, action_size) = (self.observation_size(), self.action_size());
        let first_row = |error| BatchError { row: 0, error };
        if batch.observation_stride < observation_size {
            let found = batch.observation_stride;
            return Err(first_row(ActError::ObservationLength {
                expected: observation_size,
                found,
            }));
        }
        if batch.action_stride < action_size {
            let found = batch.action_stride;
            return Err(first_row(ActError::ActionLength {
                expected: action_size,
                found,
            }));
        }
        Ok(())
    }

    /// Rows `start..end` (at most `BATCH_BLOCK`) of the batch (a frame of its own: its 64 KiB of
    /// activations are not added to the lanes path's).
    #[inline(never)]
    fn block(
        &self,
        kernel: Kernel,
        (start, end): (usize, usize),
        observations: &[f32],
        actions: &mut [f32],
        batch: Batch,
    ) -> Result<(), BatchError> {
        let (mut front, mut back) = (
            [[0.0f32; MAX_WIDTH]; BATCH_BLOCK],
            [[0.0f32; MAX_WIDTH]; BATCH_BLOCK],
        );
        // each row's first error, as `act` would meet it (stage by stage, output by output)
        let mut failed: [Option<ActError>; BATCH_BLOCK] = [None; BATCH_BLOCK];
        let size = self.observation_size();
        for ((row, x), failed) in (start..end).zip(front.iter_mut()).zip(failed.iter_mut()) {
            *failed = self
                .input(
                    observation(observations, row, batch.observation_stride, size),
                    x,
                )
                .err();
        }
        let (mut x, mut y) = (&mut front, &mut back);
        for (stage, layer) in (1..).zip(self.layers()) {
            forward_block(
                kernel,
                layer,
                stage,
                (&*x, &mut *y),
                &mut failed[..end - start],
            );
            core::mem::swap(&mut x, &mut y);
        }
        let last = |lane: usize, out: &mut [f32]| {
            for (out, x) in out.iter_mut().zip(&x[lane]) {
                *out = *x;
            }
        };
        self.write_actions(start..end, &mut failed, last, actions, batch)
    }

    /// The actions of rows `rows` from their last layer's outputs (`last(lane, out)` writes
    /// those of the block's lane into `out`), until the first row that failed: its error.
    pub(crate) fn write_actions(
        &self,
        rows: core::ops::Range<usize>,
        failed: &mut [Option<ActError>],
        last: impl Fn(usize, &mut [f32]),
        actions: &mut [f32],
        batch: Batch,
    ) -> Result<(), BatchError> {
        let (action_size, mut outputs) = (self.action_size(), [0.0f32; MAX_WIDTH]);
        for ((lane, row), failed) in rows.enumerate().zip(failed.iter_mut()) {
            if failed.is_none() {
                last(lane, &mut outputs);
                let at = row.saturating_mul(batch.action_stride);
                *failed = match actions.get_mut(at..).and_then(|a| a.get_mut(..action_size)) {
                    Some(action) => self.scale_actions(&outputs, action).err(),
                    None => Some(ActError::ActionLength {
                        expected: action_size,
                        found: actions.len().saturating_sub(at),
                    }),
                };
            }
            if let Some(error) = *failed {
                return Err(BatchError { row, error });
            }
        }
        Ok(())
    }

    /// `x_0` of one observation (`Err(found)`: the buffer holds only `found` of its floats), as `act` checks it.
    pub(crate) fn input(
        &self,
        observation: Result<&[f32], usize>,
        x: &mut [f32],
    ) -> Result<(), ActError> {
        let expected = self.observation_size();
        let observation =
            observation.map_err(|found| ActError::ObservationLength { expected, found })?;
        if let Some(index) = observation.iter().position(|v| !v.is_finite()) {
            return Err(ActError::NonFiniteObservation { index });
        }
        self.normalise(observation, x)
    }
}

/// Row `row` of the observations, or how many floats are left from its start.
pub(crate) fn observation(
    observations: &[f32],
    row: usize,
    stride: usize,
    size: usize,
) -> Result<&[f32], usize> {
    let at = row.saturating_mul(stride);
    let rest = observations.get(at..).unwrap_or(&[]);
    rest.get(..size).ok_or(rest.len())
}

/// `y_b = act(W x_b + b)` for every row b of the block not yet failed, a block of the layer's
/// outputs at a time; a row whose pre-activation is not finite fails with `act`'s error.
fn forward_block(
    kernel: Kernel,
    layer: &Dense,
    stage: usize,
    (x, y): (
        &[[f32; MAX_WIDTH]; BATCH_BLOCK],
        &mut [[f32; MAX_WIDTH]; BATCH_BLOCK],
    ),
    failed: &mut [Option<ActError>],
) {
    let rows_per_block = (WEIGHTS_PER_ROW_BLOCK / layer.inputs.max(1)).max(8);
    let mut first = 0;
    while first < layer.outputs {
        let rows = layer.rows(first, first + rows_per_block);
        for ((x, y), failed) in x.iter().zip(y.iter_mut()).zip(failed.iter_mut()) {
            if failed.is_some() {
                continue;
            }
            if let Err(index) = rows.forward(kernel, x, y.get_mut(first..).unwrap_or(&mut [])) {
                *failed = Some(ActError::Overflow {
                    stage,
                    index: first + index,
                });
            }
        }
        first += rows_per_block;
    }
}
