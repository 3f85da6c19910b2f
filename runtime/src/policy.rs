//! A validated policy borrowing its file's bytes, and `act()`: the SAC actor's mean action.
//!
//! ```text
//! x_0 = (obs - mean) / std                       (if the file normalises observations)
//! x_l = act_l(W_l x_(l-1) + b_l)                 l = 1..L, see `dense`
//! a   = (high/2 + low/2) + (high/2 - low/2) x_L  the affine map of [-1, 1] onto [low, high]
//!       (`ActionRange::to_input`), clamped to [low, high]
//! ```
//!
//! Any value on the way that is not finite is an error: `x_0` or a pre-activation
//! `W_l x_(l-1) + b_l` is `Overflow` (ReLU would turn a NaN into 0), `a` is `NonFiniteAction`.

use crate::action_range::ActionRange;
use crate::dense::Dense;
use crate::error::{ActError, LoadError};
use crate::format::{Activation, CHECKSUM, FLAG_NAMES, FLAG_NORMALISATION, MAX_LAYERS, MAX_WIDTH};
use crate::header::Header;
use crate::kernel::Kernel;
use crate::names::{self, Names};
use crate::reader::{f32_at, LeF32, Reader};

/// Per-observation normalisation `(obs - mean) / std`, borrowed from the file.
#[derive(Clone, Copy, Debug)]
pub struct Normalisation<'a> {
    /// Subtracted from each observation.
    pub mean: &'a [LeF32],
    /// Divides each centred observation.
    pub std: &'a [LeF32],
}

/// A policy file that passed every check; evaluating it needs no allocation and cannot panic.
#[derive(Clone, Copy, Debug)]
pub struct Policy<'a> {
    layer_count: usize,
    layers: [Dense<'a>; MAX_LAYERS],
    action_low: &'a [LeF32],
    action_high: &'a [LeF32],
    normalisation: Option<Normalisation<'a>>,
    names: Option<&'a [u8]>,
}

impl<'a> Policy<'a> {
    /// Parses and validates a policy file: every size bounded, the CRC-32 verified, every
    /// parameter finite. Borrows `bytes`; allocates nothing.
    #[cfg_attr(feature = "no-panic", no_panic::no_panic)]
    pub fn parse(bytes: &'a [u8]) -> Result<Policy<'a>, LoadError> {
        let mut reader = Reader::new(bytes);
        let header = Header::read(&mut reader)?;
        let (flags, layer_count, widths) = (header.flags, header.layer_count, header.widths);
        let observation_size = header.observation_size();
        let action_size = header.action_size();
        let mut activation_codes = [0u32; MAX_LAYERS];
        for code in activation_codes.iter_mut().take(layer_count) {
            *code = reader.u32()?;
        }
        let action_low = reader.f32s(action_size)?;
        let action_high = reader.f32s(action_size)?;
        let normalisation = if flags & FLAG_NORMALISATION != 0 {
            Some(Normalisation {
                mean: reader.f32s(observation_size)?,
                std: reader.f32s(observation_size)?,
            })
        } else {
            None
        };
        let mut layers = [Dense::EMPTY; MAX_LAYERS];
        for (layer, io) in layers.iter_mut().zip(widths.windows(2)).take(layer_count) {
            let (inputs, outputs) = (io[0], io[1]);
            layer.inputs = inputs;
            layer.outputs = outputs;
            layer.weights = reader.f32s(inputs * outputs)?;
            layer.bias = reader.f32s(outputs)?;
        }
        let names = if flags & FLAG_NAMES != 0 {
            let count = observation_size + action_size;
            Some(names::take_section(&mut reader, count)?)
        } else {
            None
        };
        verify_checksum(reader)?;

        let mut policy = Policy {
            layer_count,
            layers,
            action_low,
            action_high,
            normalisation,
            names,
        };
        policy.validate(&activation_codes)?;
        Ok(policy)
    }

    /// The most bytes a policy file starting with `prefix` can have (its exact length when it
    /// has no names): a reader can bound its reads by it after the first
    /// [`MAX_HEADER_LEN`](crate::format::MAX_HEADER_LEN) bytes. Errors as `parse` would give them
    /// for the header (`Truncated` if `prefix` ends inside it).
    pub fn max_len(prefix: &[u8]) -> Result<usize, LoadError> {
        Header::read(&mut Reader::new(prefix)).map(|header| header.max_file_len())
    }

    /// The content checks, once the structure and the checksum are known good: activation codes
    /// (stored into the layers), finite parameters, action ranges, normalisation, UTF-8 names.
    fn validate(&mut self, activation_codes: &[u32; MAX_LAYERS]) -> Result<(), LoadError> {
        let layers = self.layers.iter_mut().take(self.layer_count);
        for (index, (layer, &code)) in layers.zip(activation_codes).enumerate() {
            layer.activation = Activation::from_code(code)
                .ok_or(LoadError::UnknownActivation { layer: index, code })?;
            let parameters = layer.weights.iter().chain(layer.bias);
            if let Some(parameter) = parameters.map(f32_at).position(|v| !v.is_finite()) {
                return Err(LoadError::NonFiniteParameter {
                    layer: index,
                    index: parameter,
                });
            }
        }
        for (index, (low, high)) in self.action_ranges().enumerate() {
            if !(low.is_finite() && high.is_finite() && low <= high) {
                return Err(LoadError::BadActionRange { index });
            }
        }
        if let Some(n) = self.normalisation {
            let pairs = n.mean.iter().map(f32_at).zip(n.std.iter().map(f32_at));
            for (index, (mean, std)) in pairs.enumerate() {
                if !(mean.is_finite() && std.is_finite() && std > 0.0) {
                    return Err(LoadError::BadNormalisation { index });
                }
            }
        }
        match self.names {
            Some(section) => names::validate(section),
            None => Ok(()),
        }
    }

    /// The mean action for `observation`, written to `action` (lengths and finiteness checked first;
    /// after an error `action` holds unspecified values). Every action lies in its `[low, high]`.
    /// Runs [`Kernel::best`]; every kernel gives the same bits.
    #[cfg_attr(feature = "no-panic", no_panic::no_panic)]
    pub fn act(&self, observation: &[f32], action: &mut [f32]) -> Result<(), ActError> {
        self.act_with(Kernel::best(), observation, action)
    }

    /// [`Policy::act`] with a chosen kernel (for tests and benchmarks: the bits are the same).
    #[cfg_attr(feature = "no-panic", no_panic::no_panic)]
    pub fn act_with(
        &self,
        kernel: Kernel,
        observation: &[f32],
        action: &mut [f32],
    ) -> Result<(), ActError> {
        self.check_lengths(observation, action)?;
        if let Some(index) = observation.iter().position(|v| !v.is_finite()) {
            return Err(ActError::NonFiniteObservation { index });
        }
        let (mut front, mut back) = ([0.0f32; MAX_WIDTH], [0.0f32; MAX_WIDTH]);
        let (mut x, mut y) = (&mut front, &mut back);
        self.normalise(observation, x)?;
        for (stage, layer) in (1..).zip(self.layers()) {
            layer
                .forward(kernel, x, y)
                .map_err(|index| ActError::Overflow { stage, index })?;
            core::mem::swap(&mut x, &mut y);
        }
        self.scale_actions(x, action)
    }

    /// `action = ActionRange::to_input(x_L)` per action, or the first that is not finite.
    #[inline(always)]
    pub(crate) fn scale_actions(&self, x: &[f32], action: &mut [f32]) -> Result<(), ActError> {
        let ranges = self.action_ranges();
        for (index, ((a, &x), (low, high))) in
            action.iter_mut().zip(x.iter()).zip(ranges).enumerate()
        {
            *a = ActionRange { low, high }
                .to_input(x)
                .ok_or(ActError::NonFiniteAction { index })?;
        }
        Ok(())
    }

    /// `observation` and `action` have the policy's sizes.
    pub(crate) fn check_lengths(
        &self,
        observation: &[f32],
        action: &[f32],
    ) -> Result<(), ActError> {
        let expected = self.observation_size();
        if observation.len() != expected {
            return Err(ActError::ObservationLength {
                expected,
                found: observation.len(),
            });
        }
        let expected = self.action_size();
        if action.len() != expected {
            return Err(ActError::ActionLength {
                expected,
                found: action.len(),
            });
        }
        Ok(())
    }

    /// `x_0`: the observation, normalised if the file says so (stage 0 of `Overflow`).
    pub(crate) fn normalise(&self, observation: &[f32], x: &mut [f32]) -> Result<(), ActError> {
        let Some(n) = self.normalisation else {
            for (x, obs) in x.iter_mut().zip(observation) {
                *x = *obs;
            }
            return Ok(());
        };
        let stats = n.mean.iter().zip(n.std);
        for (index, ((x, obs), (mean, std))) in x.iter_mut().zip(observation).zip(stats).enumerate()
        {
            *x = (obs - f32_at(mean)) / f32_at(std);
            if !x.is_finite() {
                return Err(ActError::Overflow { stage: 0, index });
            }
        }
        Ok(())
    }

    /// Values in an observation.
    pub fn observation_size(&self) -> usize {
        self.layers[0].inputs
    }

    /// Values in an action.
    pub fn action_size(&self) -> usize {
        self.layers().last().map_or(0, |layer| layer.outputs)
    }

    /// How many linear layers.
    pub fn layer_count(&self) -> usize {
        self.layer_count
    }

    /// The linear layers, input first.
    pub fn layers(&self) -> impl Iterator<Item = &Dense<'a>> {
        self.layers.iter().take(self.layer_count)
    }

    /// `(low, high)` of each action: the FMU input range that tanh's `[-1, 1]` maps onto.
    pub fn action_ranges(&self) -> impl Iterator<Item = (f32, f32)> + 'a {
        self.action_low
            .iter()
            .map(f32_at)
            .zip(self.action_high.iter().map(f32_at))
    }

    /// The observation normalisation, if the file has one.
    pub fn normalisation(&self) -> Option<Normalisation<'a>> {
        self.normalisation
    }

    /// The observation names (FMU variables), if the file has them.
    pub fn observation_names(&self) -> Option<impl Iterator<Item = &'a str>> {
        let count = self.observation_size();
        self.names.map(|section| Names::new(section).take(count))
    }

    /// The action names (FMU variables), if the file has them.
    pub fn action_names(&self) -> Option<impl Iterator<Item = &'a str>> {
        let skip = self.observation_size();
        self.names.map(|section| Names::new(section).skip(skip))
    }
}

/// Reads the trailing CRC-32 and checks it covers exactly the bytes read so far.
fn verify_checksum(mut reader: Reader) -> Result<(), LoadError> {
    let body = reader.since(0);
    let stored = reader.u32()?;
    if reader.remaining() != 0 {
        return Err(LoadError::TrailingBytes {
            extra: reader.remaining(),
        });
    }
    let computed = CHECKSUM.checksum(body);
    // Fuzzing builds (`cargo fuzz` sets `cfg(fuzzing)`) skip this one check so that mutated
    // inputs reach the validation and `act()` behind it.
    if stored != computed && !cfg!(fuzzing) {
        return Err(LoadError::ChecksumMismatch { stored, computed });
    }
    Ok(())
}
