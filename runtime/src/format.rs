//! The policy file format, version 1: the one definition that both the reader ([`crate::Policy`])
//! and the writer (`PolicyDef::encode`, feature `alloc`) follow.
//!
//! Everything is little-endian; `f32` values are IEEE-754 binary32. Sections, in file order:
//!
//! | section         | bytes                     | content                                                  |
//! |-----------------|---------------------------|----------------------------------------------------------|
//! | magic           | 4                         | `FPOL`                                                   |
//! | version         | 2 (`u16`)                 | [`FORMAT_VERSION`]                                       |
//! | flags           | 2 (`u16`)                 | [`FLAG_NORMALISATION`] \| [`FLAG_NAMES`]; other bits 0   |
//! | layer count `L` | 4 (`u32`)                 | 1 ..= [`MAX_LAYERS`]                                     |
//! | widths          | 4 (L + 1) (`u32`)         | `w0` = observation size, .., `wL` = action size; 1 ..= [`MAX_WIDTH`] |
//! | activations     | 4 L (`u32`)               | [`Activation`] code of each layer                        |
//! | action low      | 4 wL (`f32`)              | FMU input minimum of each action                         |
//! | action high     | 4 wL (`f32`)              | FMU input maximum of each action                         |
//! | obs mean        | 4 w0 (`f32`)              | only with [`FLAG_NORMALISATION`]                         |
//! | obs std         | 4 w0 (`f32`)              | only with [`FLAG_NORMALISATION`]                         |
//! | layer `l` weights | 4 w(l+1) w(l) (`f32`)   | row-major `[out][in]`, for l = 0 .. L                    |
//! | layer `l` bias  | 4 w(l+1) (`f32`)          | follows its layer's weights                              |
//! | names           | w0 + wL entries           | only with [`FLAG_NAMES`]: `u16` byte length + UTF-8, observations then actions |
//! | checksum        | 4 (`u32`)                 | CRC-32 ([`CHECKSUM`], the zlib/PNG one) of all bytes before it |

/// The first four bytes of every policy file.
pub const MAGIC: [u8; 4] = *b"FPOL";
/// The version of the format this crate reads and writes.
pub const FORMAT_VERSION: u16 = 1;
/// Flag bit: observation normalisation `(obs - mean) / std` is present.
pub const FLAG_NORMALISATION: u16 = 1 << 0;
/// Flag bit: observation and action names are present.
pub const FLAG_NAMES: u16 = 1 << 1;
/// Every flag bit this version knows.
pub const KNOWN_FLAGS: u16 = FLAG_NORMALISATION | FLAG_NAMES;
/// The most linear layers a policy may have.
pub const MAX_LAYERS: usize = 8;
/// The widest vector (observation, hidden or action) a policy may have.
pub const MAX_WIDTH: usize = 1024;
/// The checksum algorithm: CRC-32/ISO-HDLC (as zlib, PNG and gzip use).
pub const CHECKSUM: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Bytes in the fixed part of the header (magic, version, flags, layer count).
pub const HEADER_LEN: usize = 12;
/// Bytes in the trailing checksum.
pub const CHECKSUM_LEN: usize = 4;
/// The most bytes before the activations (header and `MAX_LAYERS + 1` widths): enough to know
/// every section's size, and so the file's length (see `Policy::max_len`).
pub const MAX_HEADER_LEN: usize = HEADER_LEN + 4 * (MAX_LAYERS + 1);
/// The longest name (its length is a `u16`).
pub const MAX_NAME_LEN: usize = u16::MAX as usize;
/// The largest legal policy file: every width `MAX_WIDTH`, `MAX_LAYERS` layers, normalisation,
/// and every name `MAX_NAME_LEN` bytes (167,823,444 bytes, 33.6 MB of them parameters).
pub const MAX_FILE_LEN: usize = MAX_HEADER_LEN
    + 4 * MAX_LAYERS
    + 2 * 4 * MAX_WIDTH
    + 2 * 4 * MAX_WIDTH
    + MAX_LAYERS * 4 * (MAX_WIDTH * MAX_WIDTH + MAX_WIDTH)
    + 2 * MAX_WIDTH * (2 + MAX_NAME_LEN)
    + CHECKSUM_LEN;

/// The nonlinearity applied after a layer's affine map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Activation {
    /// `y = x`: the SAC mean head before its squash.
    Identity = 0,
    /// `y = max(x, 0)`: hidden layers.
    Relu = 1,
    /// `y = tanh(x)` (`libm::tanhf`): the squash to `[-1, 1]`.
    Tanh = 2,
}

impl Activation {
    /// The activation with this file code, if any.
    pub fn from_code(code: u32) -> Option<Activation> {
        match code {
            0 => Some(Activation::Identity),
            1 => Some(Activation::Relu),
            2 => Some(Activation::Tanh),
            _ => None,
        }
    }

    /// This activation's file code.
    pub fn code(self) -> u32 {
        self as u32
    }

    /// A SAC actor's mean network, layer `layer` of `0..=last`: ReLU hidden layers, a tanh head.
    pub fn of_actor_layer(layer: usize, last: usize) -> Activation {
        if layer == last {
            Activation::Tanh
        } else {
            Activation::Relu
        }
    }
}
