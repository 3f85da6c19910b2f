//! The part of a policy file that fixes every section's size (magic, version, flags, layer
//! count, widths), and the longest file such a header allows.

use crate::error::LoadError;
use crate::format::{
    CHECKSUM_LEN, FLAG_NAMES, FLAG_NORMALISATION, FORMAT_VERSION, HEADER_LEN, KNOWN_FLAGS, MAGIC,
    MAX_LAYERS, MAX_NAME_LEN, MAX_WIDTH,
};
use crate::reader::Reader;

/// A checked header: known version and flags, every count and width in range.
pub struct Header {
    /// The flag bits (only known ones).
    pub flags: u16,
    /// `L`, 1 ..= `MAX_LAYERS`.
    pub layer_count: usize,
    /// `w0 .. wL`, each 1 ..= `MAX_WIDTH`; unused entries 0.
    pub widths: [usize; MAX_LAYERS + 1],
}

impl Header {
    /// Reads and checks magic, version, flags, layer count and widths.
    pub fn read(reader: &mut Reader) -> Result<Header, LoadError> {
        let found = reader.array::<4>()?;
        if found != MAGIC {
            return Err(LoadError::BadMagic { found });
        }
        let version = reader.u16()?;
        if version != FORMAT_VERSION {
            return Err(LoadError::UnsupportedVersion {
                found: version,
                supported: FORMAT_VERSION,
            });
        }
        let flags = reader.u16()?;
        if flags & !KNOWN_FLAGS != 0 {
            return Err(LoadError::UnknownFlags { flags });
        }
        let (layer_count, widths) = read_widths(reader)?;
        Ok(Header {
            flags,
            layer_count,
            widths,
        })
    }

    /// `w0`.
    pub fn observation_size(&self) -> usize {
        self.widths[0]
    }

    /// `wL`.
    pub fn action_size(&self) -> usize {
        self.widths.get(self.layer_count).copied().unwrap_or(0)
    }

    /// The longest file with this header: its exact length if it has no names, else the length
    /// with every name `MAX_NAME_LEN` bytes long (every term is bounded, so nothing overflows).
    pub fn max_file_len(&self) -> usize {
        let (layers, observations, actions) = (
            self.layer_count,
            self.observation_size(),
            self.action_size(),
        );
        let mut len = HEADER_LEN + 4 * (layers + 1) + 4 * layers + 2 * 4 * actions;
        if self.flags & FLAG_NORMALISATION != 0 {
            len += 2 * 4 * observations;
        }
        for io in self.widths.windows(2).take(layers) {
            len += 4 * (io[0] * io[1] + io[1]);
        }
        if self.flags & FLAG_NAMES != 0 {
            len += (observations + actions) * (2 + MAX_NAME_LEN);
        }
        len + CHECKSUM_LEN
    }
}

/// The layer count and the `L + 1` widths, each bounded.
fn read_widths(reader: &mut Reader) -> Result<(usize, [usize; MAX_LAYERS + 1]), LoadError> {
    let count = reader.u32()?;
    let layer_count = usize::try_from(count).unwrap_or(usize::MAX);
    if layer_count == 0 || layer_count > MAX_LAYERS {
        return Err(LoadError::BadLayerCount {
            count,
            max: MAX_LAYERS,
        });
    }
    let mut widths = [0usize; MAX_LAYERS + 1];
    for (index, slot) in widths.iter_mut().take(layer_count + 1).enumerate() {
        let width = reader.u32()?;
        *slot = usize::try_from(width).unwrap_or(usize::MAX);
        if *slot == 0 || *slot > MAX_WIDTH {
            return Err(LoadError::BadLayerWidth {
                index,
                width,
                max: MAX_WIDTH,
            });
        }
    }
    Ok((layer_count, widths))
}
