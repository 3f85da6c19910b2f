//! The optional names section: observations then actions, each a `u16` byte length and UTF-8
//! (without NUL bytes, so that C sees the whole name).

use crate::error::LoadError;
use crate::reader::Reader;

/// Walks `count` length-prefixed entries from `reader`, returning the section's bytes.
pub fn take_section<'a>(reader: &mut Reader<'a>, count: usize) -> Result<&'a [u8], LoadError> {
    let start = reader.position();
    for _ in 0..count {
        let len = reader.u16()?;
        reader.take(usize::from(len))?;
    }
    Ok(reader.since(start))
}

/// Checks every entry of a section from [`take_section`] is UTF-8 without NUL bytes.
pub fn validate(section: &[u8]) -> Result<(), LoadError> {
    let mut reader = Reader::new(section);
    let mut index = 0;
    while reader.remaining() > 0 {
        let len = reader.u16()?;
        let bytes = reader.take(usize::from(len))?;
        if bytes.contains(&0) || core::str::from_utf8(bytes).is_err() {
            return Err(LoadError::BadName { index });
        }
        index += 1;
    }
    Ok(())
}

/// The names of a section, in file order.
#[derive(Clone)]
pub struct Names<'a> {
    reader: Reader<'a>,
}

impl<'a> Names<'a> {
    /// Iterates a section that [`validate`] accepted.
    pub fn new(section: &'a [u8]) -> Names<'a> {
        Names {
            reader: Reader::new(section),
        }
    }
}

impl<'a> Iterator for Names<'a> {
    type Item = &'a str;

    fn next(&mut self) -> Option<&'a str> {
        let len = self.reader.u16().ok()?;
        let bytes = self.reader.take(usize::from(len)).ok()?;
        core::str::from_utf8(bytes).ok()
    }
}
