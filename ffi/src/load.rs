//! Loading: bytes are validated before they are copied, files are read no further than the
//! largest policy their header allows (plus one byte, so that a longer file is
//! `POLICY_ERR_TRAILING_BYTES`), and every allocation is fallible.

use std::ffi::CStr;
use std::fs::File;
use std::io::{ErrorKind, Read};
use std::path::PathBuf;

use policy_runtime::format::{MAX_FILE_LEN, MAX_HEADER_LEN};
use policy_runtime::Policy;

use crate::handle::{self, PolicyHandle};
use crate::status::{policy_status, POLICY_ERR_IO, POLICY_ERR_OUT_OF_MEMORY, POLICY_OK};

/// Bytes read from a file per `read` call (on the stack of the caller's thread).
const READ_CHUNK: usize = 8192;

/// The caller's `len` bytes at `data`, or only the first `MAX_FILE_LEN + 1` of them: no policy
/// is longer, so those give the same verdict (a longer buffer is `TrailingBytes` either way)
/// without a slice longer than `isize::MAX`.
///
/// # Safety
/// `data` must be non-NULL and point to `len` readable bytes that outlive the returned slice.
pub unsafe fn caller_bytes<'a>(data: *const u8, len: usize) -> &'a [u8] {
    // SAFETY: passed on from the caller; the length only shrinks.
    unsafe { std::slice::from_raw_parts(data, len.min(MAX_FILE_LEN + 1)) }
}

/// Validates `bytes` where they are, then copies them into a new handle in `*out`.
pub fn from_bytes(bytes: &[u8], out: &mut *mut PolicyHandle) -> policy_status {
    // Nothing is allocated for bytes that are not a policy. The copy is parsed again by
    // `register`, since the caller's memory may change between the two.
    let policy = match Policy::parse(bytes) {
        Ok(policy) => policy,
        Err(error) => return error.code(),
    };
    let largest = policy.layers().max_by_key(|layer| layer.weights.len());
    let weights_at = largest.map_or(0, |layer| {
        layer.weights.as_ptr().addr() - bytes.as_ptr().addr()
    });
    match aligned_copy(bytes, weights_at) {
        Ok((copy, start)) => finish(handle::register(copy, start), out),
        Err(status) => status,
    }
}

/// A copy of `bytes` placed so that byte `aligned_at` of it lies on a cache line (the AVX
/// kernel streams the largest layer's weights about 15 % faster so, with no 32-byte load split
/// across two lines), and where in the buffer it starts.
fn aligned_copy(bytes: &[u8], aligned_at: usize) -> Result<(Vec<u8>, usize), policy_status> {
    const LINE: usize = 64;
    let mut copy: Vec<u8> = Vec::new();
    if copy.try_reserve_exact(bytes.len() + LINE - 1).is_err() {
        return Err(POLICY_ERR_OUT_OF_MEMORY);
    }
    let start = (LINE - (copy.as_ptr().addr() + aligned_at) % LINE) % LINE;
    copy.resize(start, 0);
    copy.extend_from_slice(bytes);
    Ok((copy, start))
}

/// Reads the file at `path` (bounded) into a new handle in `*out`.
pub fn from_file(path: &CStr, out: &mut *mut PolicyHandle) -> policy_status {
    match File::open(path_of(path))
        .map_err(|_| POLICY_ERR_IO)
        .and_then(read_bounded)
    {
        Ok(bytes) => from_bytes(&bytes, out),
        Err(status) => status,
    }
}

/// `POLICY_OK` with the handle in `*out`, or the error status.
fn finish(
    handle: Result<*mut PolicyHandle, policy_status>,
    out: &mut *mut PolicyHandle,
) -> policy_status {
    match handle {
        Ok(handle) => {
            *out = handle;
            POLICY_OK
        }
        Err(status) => status,
    }
}

/// The file's bytes: its header first, which bounds the rest (`/dev/zero` stops there as
/// `BadMagic`), then at most one byte more than the longest file that header allows.
fn read_bounded(mut file: File) -> Result<Vec<u8>, policy_status> {
    let mut header = [0u8; MAX_HEADER_LEN];
    let header_len = read_some(&mut file, &mut header)?;
    let header = header.get(..header_len).unwrap_or(&[]);
    let limit = Policy::max_len(header).map_err(|error| error.code())? + 1;
    let size_hint = file.metadata().map_or(0, |m| m.len());
    let first = usize::try_from(size_hint)
        .unwrap_or(limit)
        .clamp(header_len, limit);
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(first)
        .map_err(|_| POLICY_ERR_OUT_OF_MEMORY)?;
    bytes.extend_from_slice(header);
    let mut chunk = [0u8; READ_CHUNK];
    while bytes.len() < limit {
        let want = (limit - bytes.len()).min(READ_CHUNK);
        let got = read_some(&mut file, &mut chunk[..want])?;
        if got == 0 {
            break;
        }
        bytes
            .try_reserve(got)
            .map_err(|_| POLICY_ERR_OUT_OF_MEMORY)?;
        bytes.extend_from_slice(&chunk[..got]);
    }
    Ok(bytes)
}

/// Fills `buffer` from `file` as far as it goes (fewer bytes only at the end of the file).
fn read_some(file: &mut File, buffer: &mut [u8]) -> Result<usize, policy_status> {
    let mut filled = 0;
    while filled < buffer.len() {
        match file.read(&mut buffer[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(error) if error.kind() == ErrorKind::Interrupted => {}
            Err(_) => return Err(POLICY_ERR_IO),
        }
    }
    Ok(filled)
}

/// The path a C string names (its bytes, on Unix).
#[cfg(unix)]
fn path_of(path: &CStr) -> PathBuf {
    use std::os::unix::ffi::OsStrExt;
    PathBuf::from(std::ffi::OsStr::from_bytes(path.to_bytes()))
}

/// The path a C string names (as UTF-8, elsewhere).
#[cfg(not(unix))]
fn path_of(path: &CStr) -> PathBuf {
    PathBuf::from(path.to_string_lossy().into_owned())
}
