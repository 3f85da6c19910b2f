//! `uint32_t` status codes: 0 is success; 1..=13 are the runtime's `LoadError` codes, 20..=24 its
//! `ActError` codes (`code()` of each), 30.. errors of the C ABI itself.

/// Success.
pub const POLICY_OK: u32 = 0;
/// The file ends before the structure it declares does.
pub const POLICY_ERR_TRUNCATED: u32 = 1;
/// The file does not start with the magic bytes `FPOL`.
pub const POLICY_ERR_BAD_MAGIC: u32 = 2;
/// The file's format version is not the one this library reads.
pub const POLICY_ERR_UNSUPPORTED_VERSION: u32 = 3;
/// The file's CRC-32 does not match its bytes.
pub const POLICY_ERR_CHECKSUM_MISMATCH: u32 = 4;
/// The file sets flag bits this version does not know.
pub const POLICY_ERR_UNKNOWN_FLAGS: u32 = 5;
/// The layer count is 0 or above the runtime's maximum.
pub const POLICY_ERR_BAD_LAYER_COUNT: u32 = 6;
/// A layer width is 0 or above the runtime's maximum.
pub const POLICY_ERR_BAD_LAYER_WIDTH: u32 = 7;
/// A layer has an unknown activation code.
pub const POLICY_ERR_UNKNOWN_ACTIVATION: u32 = 8;
/// A weight or bias is NaN or infinite.
pub const POLICY_ERR_NON_FINITE_PARAMETER: u32 = 9;
/// An observation mean or std is invalid.
pub const POLICY_ERR_BAD_NORMALISATION: u32 = 10;
/// An action range is invalid.
pub const POLICY_ERR_BAD_ACTION_RANGE: u32 = 11;
/// A name is not UTF-8 or contains a NUL byte.
pub const POLICY_ERR_BAD_NAME: u32 = 12;
/// Bytes follow the checksum.
pub const POLICY_ERR_TRAILING_BYTES: u32 = 13;
/// The observation length is not the policy's observation size.
pub const POLICY_ERR_OBSERVATION_LENGTH: u32 = 20;
/// The action length is not the policy's action size.
pub const POLICY_ERR_ACTION_LENGTH: u32 = 21;
/// An observation value is NaN or infinite.
pub const POLICY_ERR_NON_FINITE_OBSERVATION: u32 = 22;
/// An action came out infinite or NaN: the map of an unsquashed (identity) head onto the action
/// range overflowed.
pub const POLICY_ERR_NON_FINITE_ACTION: u32 = 23;
/// A value inside the network (the normalised observation, or any layer's `W x + b`) is infinite
/// or NaN: finite observations so large that the arithmetic overflows, e.g. all `FLT_MAX`.
pub const POLICY_ERR_OVERFLOW: u32 = 24;
/// The handle argument is NULL.
pub const POLICY_ERR_NULL_HANDLE: u32 = 30;
/// A pointer argument other than the handle is NULL.
pub const POLICY_ERR_NULL_ARGUMENT: u32 = 31;
/// The handle is not a live one from `policy_load_*` (already freed, or never created).
pub const POLICY_ERR_INVALID_HANDLE: u32 = 32;
/// The policy file could not be read.
pub const POLICY_ERR_IO: u32 = 33;
/// The caller's buffer is too small (the needed length was still written).
pub const POLICY_ERR_BUFFER_TOO_SMALL: u32 = 34;
/// The policy file carries no names.
pub const POLICY_ERR_NO_NAMES: u32 = 35;
/// The index is not below the observation or action size.
pub const POLICY_ERR_INDEX_OUT_OF_RANGE: u32 = 36;
/// The library panicked (a bug, or a broken contract the ABI cannot check); the call had no
/// effect and nothing was printed.
pub const POLICY_ERR_PANIC: u32 = 37;
/// An allocation failed (or, on a 32-bit target, 2^32 - 1 handles were created); nothing was
/// loaded.
pub const POLICY_ERR_OUT_OF_MEMORY: u32 = 38;

/// A static, NUL-terminated description of a status code.
pub fn message(status: u32) -> &'static str {
    match status {
        POLICY_OK => "ok\0",
        POLICY_ERR_TRUNCATED => "policy file truncated\0",
        POLICY_ERR_BAD_MAGIC => "not a policy file (bad magic bytes)\0",
        POLICY_ERR_UNSUPPORTED_VERSION => "unsupported policy format version\0",
        POLICY_ERR_CHECKSUM_MISMATCH => "policy file checksum mismatch\0",
        POLICY_ERR_UNKNOWN_FLAGS => "policy file sets unknown flags\0",
        POLICY_ERR_BAD_LAYER_COUNT => "layer count out of range\0",
        POLICY_ERR_BAD_LAYER_WIDTH => "layer width out of range\0",
        POLICY_ERR_UNKNOWN_ACTIVATION => "unknown activation code\0",
        POLICY_ERR_NON_FINITE_PARAMETER => "non-finite weight or bias\0",
        POLICY_ERR_BAD_NORMALISATION => "invalid observation normalisation\0",
        POLICY_ERR_BAD_ACTION_RANGE => "invalid action range\0",
        POLICY_ERR_BAD_NAME => "name is not valid UTF-8 or contains a NUL byte\0",
        POLICY_ERR_TRAILING_BYTES => "unexpected bytes after the checksum\0",
        POLICY_ERR_OBSERVATION_LENGTH => "observation length does not match the policy\0",
        POLICY_ERR_ACTION_LENGTH => "action length does not match the policy\0",
        POLICY_ERR_NON_FINITE_OBSERVATION => "observation value is not finite\0",
        POLICY_ERR_NON_FINITE_ACTION => {
            "action is not finite (the map onto its range overflowed)\0"
        }
        POLICY_ERR_OVERFLOW => "a value inside the network is not finite (overflow)\0",
        POLICY_ERR_NULL_HANDLE => "handle is NULL\0",
        POLICY_ERR_NULL_ARGUMENT => "pointer argument is NULL\0",
        POLICY_ERR_INVALID_HANDLE => "handle is not live (freed or never created)\0",
        POLICY_ERR_IO => "policy file could not be read\0",
        POLICY_ERR_BUFFER_TOO_SMALL => "buffer too small\0",
        POLICY_ERR_NO_NAMES => "policy file carries no names\0",
        POLICY_ERR_INDEX_OUT_OF_RANGE => "index out of range\0",
        POLICY_ERR_PANIC => "internal error (panic)\0",
        POLICY_ERR_OUT_OF_MEMORY => "out of memory\0",
        _ => "unknown status code\0",
    }
}
