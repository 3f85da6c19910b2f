//! Safe extraction of an FMU (a zip archive) into a temporary folder.
//!
//! Every entry is checked before anything is written: names that are absolute or climb out with
//! `..` and symbolic links are refused, and the declared uncompressed sizes must add up to at most
//! [`MAX_UNCOMPRESSED_BYTES`]. While extracting, the bytes actually written are counted against the
//! same limit, so an archive that lies about its sizes is stopped too.

use std::fs::File;
use std::io::{Read, Write};
use std::path::Path;

use tempfile::TempDir;

use crate::EnvError;

/// Most bytes an FMU may unpack to (all entries together).
pub const MAX_UNCOMPRESSED_BYTES: u64 = 1 << 30;

/// Most entries an FMU archive may have.
pub const MAX_ENTRIES: usize = 100_000;

/// Extracts the FMU at `path` into a fresh temporary folder, which is removed when dropped.
pub fn extract(path: &Path) -> Result<TempDir, EnvError> {
    let file = File::open(path).map_err(|source| EnvError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| EnvError::NotZip {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    check_entries(&mut archive)?;

    let dir = tempfile::Builder::new()
        .prefix("fmu-env-")
        .tempdir()
        .map_err(|e| EnvError::Extract(format!("cannot create a temporary folder: {e}")))?;
    let mut budget = MAX_UNCOMPRESSED_BYTES;
    for index in 0..archive.len() {
        let mut entry = archive.by_index(index).map_err(extract_error)?;
        // check_entries has verified every name, so this cannot be None.
        let Some(relative) = entry.enclosed_name() else {
            return Err(unsafe_entry(entry.name()));
        };
        let target = dir.path().join(relative);
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(|e| EnvError::Extract(e.to_string()))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| EnvError::Extract(e.to_string()))?;
        }
        let mut out = File::create(&target).map_err(|e| EnvError::Extract(e.to_string()))?;
        let written = copy_limited(&mut entry, &mut out, budget)?;
        budget -= written;
    }
    Ok(dir)
}

/// Refuses the archive if any entry is unsafe or the declared total size is over the limit.
fn check_entries(archive: &mut zip::ZipArchive<File>) -> Result<(), EnvError> {
    if archive.len() > MAX_ENTRIES {
        return Err(EnvError::Extract(format!(
            "the archive has {} entries, more than the {MAX_ENTRIES} allowed",
            archive.len()
        )));
    }
    let mut declared: u64 = 0;
    for index in 0..archive.len() {
        let entry = archive.by_index_raw(index).map_err(extract_error)?;
        if !is_contained(entry.name()) || entry.enclosed_name().is_none() {
            return Err(unsafe_entry(entry.name()));
        }
        if entry.is_symlink() {
            return Err(EnvError::UnsafeEntry {
                entry: entry.name().to_owned(),
                reason: "is a symbolic link",
            });
        }
        declared = declared.saturating_add(entry.size());
    }
    if declared > MAX_UNCOMPRESSED_BYTES {
        return Err(EnvError::ArchiveTooLarge {
            declared,
            limit: MAX_UNCOMPRESSED_BYTES,
        });
    }
    Ok(())
}

/// A relative name without `..` components, drive letters or NUL bytes. (The zip crate's
/// `enclosed_name` alone would accept `/etc/x` as `etc/x`; an FMU has no business with either.)
fn is_contained(name: &str) -> bool {
    let components: Vec<&str> = name.split(['/', '\\']).collect();
    !name.starts_with(['/', '\\'])
        && !name.contains('\0')
        && !components[0].contains(':')
        && !components.contains(&"..")
}

/// Copies at most `budget` bytes; more is an [`EnvError::ArchiveTooLarge`].
fn copy_limited(from: &mut impl Read, to: &mut File, budget: u64) -> Result<u64, EnvError> {
    let mut limited = from.take(budget + 1);
    let mut buffer = [0u8; 64 * 1024];
    let mut written = 0u64;
    loop {
        let n = limited
            .read(&mut buffer)
            .map_err(|e| EnvError::Extract(e.to_string()))?;
        if n == 0 {
            return Ok(written);
        }
        written += n as u64;
        if written > budget {
            return Err(EnvError::ArchiveTooLarge {
                declared: MAX_UNCOMPRESSED_BYTES - budget + written,
                limit: MAX_UNCOMPRESSED_BYTES,
            });
        }
        to.write_all(&buffer[..n])
            .map_err(|e| EnvError::Extract(e.to_string()))?;
    }
}

fn unsafe_entry(name: &str) -> EnvError {
    EnvError::UnsafeEntry {
        entry: name.to_owned(),
        reason: "is an absolute path or leaves the archive with `..`",
    }
}

fn extract_error(e: zip::result::ZipError) -> EnvError {
    EnvError::Extract(e.to_string())
}
