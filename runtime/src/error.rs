//! Errors as values: why a policy file was rejected, why `act()` refused its arguments.
//!
//! Both enums are generated from one table, [`for_each_error!`](crate::for_each_error): each
//! error is written once, with its doc, its message, its stable numeric code (`code()`, also the
//! C ABI's status) and its C constant, which `policy-ffi` generates from the same table.

/// The runtime's errors, one entry each: calls `$then! { $($before)* TABLE }`, where TABLE is
/// two `enum NAME { ... }` blocks whose entries read
/// `/// doc  #[error("display")]  Variant { fields } = code, C_CONSTANT, "short message";`.
///
/// The runtime expands it into `LoadError`, `ActError` and their `code()`; `policy-ffi` into
/// its status constants, `policy_status_message` and the header (the callback pattern of
/// wasmtime's `foreach_builtin_function!`). Codes and short messages are part of the C ABI:
/// never change one, only add.
#[macro_export]
macro_rules! for_each_error {
    ($then:ident { $($before:tt)* }) => {
        $then! {
            $($before)*
            /// Why a byte buffer is not a valid policy file.
            enum LoadError {
                /// The file ends before the structure it declares does.
                #[error("policy file truncated: needs at least {needed} bytes, has {available}")]
                Truncated { needed: usize, available: usize }
                    = 1, POLICY_ERR_TRUNCATED, "policy file truncated";
                /// The file does not start with the magic bytes `FPOL`.
                #[error("not a policy file: bad magic bytes {found:02x?}")]
                BadMagic { found: [u8; 4] }
                    = 2, POLICY_ERR_BAD_MAGIC, "not a policy file (bad magic bytes)";
                /// The file's format version is not the one this runtime reads.
                #[error("unsupported policy format version {found} (this runtime reads version {supported})")]
                UnsupportedVersion { found: u16, supported: u16 }
                    = 3, POLICY_ERR_UNSUPPORTED_VERSION, "unsupported policy format version";
                /// The file's CRC-32 does not match its bytes.
                #[error("policy file checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")]
                ChecksumMismatch { stored: u32, computed: u32 }
                    = 4, POLICY_ERR_CHECKSUM_MISMATCH, "policy file checksum mismatch";
                /// The file sets flag bits this version does not know.
                #[error("unknown flag bits {flags:#06x}")]
                UnknownFlags { flags: u16 }
                    = 5, POLICY_ERR_UNKNOWN_FLAGS, "policy file sets unknown flags";
                /// The layer count is 0 or above the runtime's maximum (`format::MAX_LAYERS`).
                #[error("layer count {count} out of range 1..={max}")]
                BadLayerCount { count: u32, max: usize }
                    = 6, POLICY_ERR_BAD_LAYER_COUNT, "layer count out of range";
                /// A layer width is 0 or above the runtime's maximum (`format::MAX_WIDTH`).
                #[error("width {index} is {width}, out of range 1..={max}")]
                BadLayerWidth { index: usize, width: u32, max: usize }
                    = 7, POLICY_ERR_BAD_LAYER_WIDTH, "layer width out of range";
                /// A layer has an unknown activation code.
                #[error("layer {layer} has unknown activation code {code}")]
                UnknownActivation { layer: usize, code: u32 }
                    = 8, POLICY_ERR_UNKNOWN_ACTIVATION, "unknown activation code";
                /// A weight or bias is NaN or infinite.
                #[error("layer {layer} has a non-finite weight or bias (NaN or infinity) at parameter {index}")]
                NonFiniteParameter { layer: usize, index: usize }
                    = 9, POLICY_ERR_NON_FINITE_PARAMETER, "non-finite weight or bias";
                /// An observation mean is not finite, or a std is not finite and positive.
                #[error("observation {index} has invalid normalisation (mean must be finite, std finite and > 0)")]
                BadNormalisation { index: usize }
                    = 10, POLICY_ERR_BAD_NORMALISATION, "invalid observation normalisation";
                /// An action range is not finite or has low > high.
                #[error("action {index} has an invalid range (low and high must be finite, low <= high)")]
                BadActionRange { index: usize }
                    = 11, POLICY_ERR_BAD_ACTION_RANGE, "invalid action range";
                /// A name is not valid UTF-8, or contains a NUL byte (C would see a shorter string).
                #[error("name {index} is not valid UTF-8 or contains a NUL byte")]
                BadName { index: usize }
                    = 12, POLICY_ERR_BAD_NAME, "name is not valid UTF-8 or contains a NUL byte";
                /// Bytes follow the checksum.
                #[error("{extra} unexpected bytes after the checksum")]
                TrailingBytes { extra: usize }
                    = 13, POLICY_ERR_TRAILING_BYTES, "unexpected bytes after the checksum";
            }
            /// Why `act()` refused its arguments.
            enum ActError {
                /// The observation length is not the policy's observation size.
                #[error("observation has {found} values, the policy expects {expected}")]
                ObservationLength { expected: usize, found: usize }
                    = 20, POLICY_ERR_OBSERVATION_LENGTH, "observation length does not match the policy";
                /// The action length is not the policy's action size.
                #[error("action buffer has room for {found} values, the policy writes {expected}")]
                ActionLength { expected: usize, found: usize }
                    = 21, POLICY_ERR_ACTION_LENGTH, "action length does not match the policy";
                /// An observation value is NaN or infinite.
                #[error("observation {index} is not finite")]
                NonFiniteObservation { index: usize }
                    = 22, POLICY_ERR_NON_FINITE_OBSERVATION, "observation value is not finite";
                /// An action came out infinite or NaN: the map of an unsquashed (identity) head onto the
                /// action range overflowed.
                #[error("action {index} is not finite: the map onto the action range overflowed")]
                NonFiniteAction { index: usize }
                    = 23, POLICY_ERR_NON_FINITE_ACTION, "action is not finite (the map onto its range overflowed)";
                /// A value inside the network (`stage` 0: the normalised observation, stage `l` in
                /// 1..=L: layer `l`'s `W x + b`) is infinite or NaN: finite observations so large that
                /// the arithmetic overflows, e.g. all `FLT_MAX` (`f32::MAX`).
                #[error("the network overflowed: value {index} of stage {stage} is not finite")]
                Overflow { stage: usize, index: usize }
                    = 24, POLICY_ERR_OVERFLOW, "a value inside the network is not finite (overflow)";
            }
        }
    };
}

/// Expands `for_each_error!`'s table into the error enums and their `code()`.
macro_rules! define_errors {
    ($(
        $(#[doc = $doc:literal])*
        enum $name:ident {$(
            $(#[doc = $variant_doc:literal])*
            #[error($display:literal)]
            $variant:ident { $($field:ident: $type:ty),* }
                = $code:literal, $c_name:ident, $message:literal;
        )*}
    )*) => {$(
        $(#[doc = $doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
        // The fields are named for what they hold; the display message says how it is wrong.
        #[allow(missing_docs)]
        pub enum $name {$(
            $(#[doc = $variant_doc])*
            #[error($display)]
            $variant { $($field: $type),* },
        )*}

        impl $name {
            /// The stable numeric code of this error (also the C ABI status).
            pub fn code(&self) -> u32 {
                match self {
                    $(Self::$variant { .. } => $code,)*
                }
            }
        }
    )*};
}

for_each_error!(define_errors {});
