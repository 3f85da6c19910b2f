//! A bounds-checked cursor over a borrowed byte slice: every read either fits or is `Truncated`.

use crate::error::LoadError;

/// A little-endian `f32` as stored in the file (read with `f32::from_le_bytes`, any alignment).
pub type LeF32 = [u8; 4];

/// Reads sections front to back without copying.
#[derive(Clone)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    position: usize,
}

impl<'a> Reader<'a> {
    /// A cursor at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Reader<'a> {
        Reader { bytes, position: 0 }
    }

    /// The next `len` bytes.
    pub fn take(&mut self, len: usize) -> Result<&'a [u8], LoadError> {
        let truncated = LoadError::Truncated {
            needed: self.position.saturating_add(len),
            available: self.bytes.len(),
        };
        let rest = self.bytes.get(self.position..).ok_or(truncated)?;
        let taken = rest.get(..len).ok_or(truncated)?;
        self.position += len;
        Ok(taken)
    }

    /// The next `N` bytes as an array.
    pub fn array<const N: usize>(&mut self) -> Result<[u8; N], LoadError> {
        let bytes = self.take(N)?;
        <[u8; N]>::try_from(bytes).map_err(|_| LoadError::Truncated {
            needed: self.position,
            available: self.bytes.len(),
        })
    }

    /// The next `u16`.
    pub fn u16(&mut self) -> Result<u16, LoadError> {
        self.array().map(u16::from_le_bytes)
    }

    /// The next `u32`.
    pub fn u32(&mut self) -> Result<u32, LoadError> {
        self.array().map(u32::from_le_bytes)
    }

    /// The next `count` little-endian `f32` values, borrowed.
    pub fn f32s(&mut self, count: usize) -> Result<&'a [LeF32], LoadError> {
        let bytes = self.take(count.saturating_mul(4))?;
        Ok(bytes.as_chunks::<4>().0)
    }

    /// Bytes read so far.
    pub fn position(&self) -> usize {
        self.position
    }

    /// The bytes read between position `start` and now.
    pub fn since(&self, start: usize) -> &'a [u8] {
        self.bytes.get(start..self.position).unwrap_or(&[])
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.position)
    }
}

/// Decodes a stored `f32`.
#[inline(always)]
pub fn f32_at(value: &LeF32) -> f32 {
    f32::from_le_bytes(*value)
}
