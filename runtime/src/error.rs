//! Errors as values: why a policy file was rejected, why `act()` refused its arguments.
//!
//! Each variant has a stable numeric code (`code()`), which the C ABI returns as its status.

/// Why a byte buffer is not a valid policy file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LoadError {
    /// The buffer ends before the structure it declares does.
    #[error("policy file truncated: needs at least {needed} bytes, has {available}")]
    Truncated { needed: usize, available: usize },
    /// The first four bytes are not `FPOL`.
    #[error("not a policy file: bad magic bytes {found:02x?}")]
    BadMagic { found: [u8; 4] },
    /// The format version is not the one this runtime reads.
    #[error("unsupported policy format version {found} (this runtime reads version {supported})")]
    UnsupportedVersion { found: u16, supported: u16 },
    /// The stored CRC-32 does not match the bytes.
    #[error("policy file checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")]
    ChecksumMismatch { stored: u32, computed: u32 },
    /// Flag bits this version does not know are set.
    #[error("unknown flag bits {flags:#06x}")]
    UnknownFlags { flags: u16 },
    /// The layer count is 0 or above `MAX_LAYERS`.
    #[error("layer count {count} out of range 1..={max}")]
    BadLayerCount { count: u32, max: usize },
    /// A vector width is 0 or above `MAX_WIDTH`.
    #[error("width {index} is {width}, out of range 1..={max}")]
    BadLayerWidth {
        index: usize,
        width: u32,
        max: usize,
    },
    /// A layer's activation code is unknown.
    #[error("layer {layer} has unknown activation code {code}")]
    UnknownActivation { layer: usize, code: u32 },
    /// A weight or bias is NaN or infinite.
    #[error(
        "layer {layer} has a non-finite weight or bias (NaN or infinity) at parameter {index}"
    )]
    NonFiniteParameter { layer: usize, index: usize },
    /// An observation mean is not finite, or a std is not finite and positive.
    #[error(
        "observation {index} has invalid normalisation (mean must be finite, std finite and > 0)"
    )]
    BadNormalisation { index: usize },
    /// An action range is not finite or has low > high.
    #[error("action {index} has an invalid range (low and high must be finite, low <= high)")]
    BadActionRange { index: usize },
    /// A name is not valid UTF-8, or contains a NUL byte (C would see a shorter string).
    #[error("name {index} is not valid UTF-8 or contains a NUL byte")]
    BadName { index: usize },
    /// Bytes follow the checksum.
    #[error("{extra} unexpected bytes after the checksum")]
    TrailingBytes { extra: usize },
}

impl LoadError {
    /// The stable numeric code of this error (also the C ABI status).
    pub fn code(&self) -> u32 {
        match self {
            LoadError::Truncated { .. } => 1,
            LoadError::BadMagic { .. } => 2,
            LoadError::UnsupportedVersion { .. } => 3,
            LoadError::ChecksumMismatch { .. } => 4,
            LoadError::UnknownFlags { .. } => 5,
            LoadError::BadLayerCount { .. } => 6,
            LoadError::BadLayerWidth { .. } => 7,
            LoadError::UnknownActivation { .. } => 8,
            LoadError::NonFiniteParameter { .. } => 9,
            LoadError::BadNormalisation { .. } => 10,
            LoadError::BadActionRange { .. } => 11,
            LoadError::BadName { .. } => 12,
            LoadError::TrailingBytes { .. } => 13,
        }
    }
}

/// Why `act()` refused its arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ActError {
    /// The observation slice has the wrong length.
    #[error("observation has {found} values, the policy expects {expected}")]
    ObservationLength { expected: usize, found: usize },
    /// The action slice has the wrong length.
    #[error("action buffer has room for {found} values, the policy writes {expected}")]
    ActionLength { expected: usize, found: usize },
    /// An observation value is NaN or infinite.
    #[error("observation {index} is not finite")]
    NonFiniteObservation { index: usize },
    /// An action came out infinite or NaN: the affine map onto `[low, high]` of an identity
    /// (unsquashed) head overflowed.
    #[error("action {index} is not finite: the map onto the action range overflowed")]
    NonFiniteAction { index: usize },
    /// A value inside the network is infinite or NaN: stage 0 is the normalised observation,
    /// stage `l` (1..=L) the pre-activation `W_l x + b_l` of layer `l`. Finite inputs and
    /// parameters get here only by overflow (e.g. observations near `f32::MAX`).
    #[error("the network overflowed: value {index} of stage {stage} is not finite")]
    Overflow { stage: usize, index: usize },
}

impl ActError {
    /// The stable numeric code of this error (also the C ABI status).
    pub fn code(&self) -> u32 {
        match self {
            ActError::ObservationLength { .. } => 20,
            ActError::ActionLength { .. } => 21,
            ActError::NonFiniteObservation { .. } => 22,
            ActError::NonFiniteAction { .. } => 23,
            ActError::Overflow { .. } => 24,
        }
    }
}
