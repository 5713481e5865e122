//! Reading input files (scene files, meshes, material libraries) safely: only regular files,
//! each kind under a size cap, so a device (`/dev/zero`), a FIFO with no writer or a huge file
//! named by mistake gives a clear error instead of reading without end or blocking.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// Largest mesh file read (OBJ, PLY): 4 GiB, some 90 M triangles of OBJ text.
pub const MAX_MESH_BYTES: u64 = 4 << 30;
/// Largest scene file or material library read (the TOML parser holds some 35 bytes per byte
/// of a scene file).
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// The bytes of `path`, a regular file (or a link to one) of at most `max` bytes; `what` names
/// the kind of file in errors ("OBJ file", "scene file", ...).
pub fn read_checked(path: &Path, what: &str, max: u64) -> Result<Vec<u8>> {
    let (file, len) = open_checked(path, what, max)?;
    read_opened(path, &file, len, what, max)
}

/// The bytes of `file`, opened by [`open_checked`] (`len` is the size it gave), read from its
/// start: whole, at most `max` bytes.
pub fn read_opened(
    path: &Path,
    file: &std::fs::File,
    len: u64,
    what: &str,
    max: u64,
) -> Result<Vec<u8>> {
    #[cfg(unix)]
    if len >= PARALLEL_READ_MIN {
        return read_halves(file, len).map_err(|e| read_error(path, what, e));
    }
    // The cap holds even if the file grows while it is read.
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| read_error(path, what, e))?;
    if bytes.len() as u64 > max {
        let why = format!("it grew past {max} bytes while being read");
        return Err(read_error(path, what, why));
    }
    Ok(bytes)
}

/// `path`, a regular file (or a link to one) of at most `max` bytes, opened, with its size
/// then: for readers that take it a part at a time.
pub fn open_checked(path: &Path, what: &str, max: u64) -> Result<(std::fs::File, u64)> {
    let len = check_regular(path, what, max)?;
    let file = std::fs::File::open(path).map_err(|e| read_error(path, what, e))?;
    Ok((file, len))
}

/// The error for `path` (a `what`) that could not be read.
pub fn read_error(path: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    Error::input(path, None, format!("cannot read {what}: {e}"))
}

/// Files at least this large are read by two threads, a half each (the copy from the page
/// cache and the faults on the fresh buffer then run on both cores: 0.94x the load time of
/// the million-triangle OBJ, PERF.md).
#[cfg(unix)]
const PARALLEL_READ_MIN: u64 = 8 << 20;

/// The `len` bytes of `file`, its two halves read at once; a file that is shorter than `len`
/// (it shrank since it was measured) is an error, one that grew is read as it was measured.
#[cfg(unix)]
fn read_halves(file: &std::fs::File, len: u64) -> std::io::Result<Vec<u8>> {
    use std::os::unix::fs::FileExt;
    let mut bytes = vec![0u8; len as usize];
    let mid = bytes.len() / 2;
    let (a, b) = bytes.split_at_mut(mid);
    let (ra, rb) = rayon::join(
        || file.read_exact_at(a, 0),
        || file.read_exact_at(b, mid as u64),
    );
    ra?;
    rb?;
    Ok(bytes)
}

/// Checks that `path` is a regular file (or a link to one) of at most `max` bytes; returns
/// its size. The error says what it is instead (missing, a directory, a device...).
pub fn check_regular(path: &Path, what: &str, max: u64) -> Result<u64> {
    let meta = std::fs::metadata(path).map_err(|e| {
        let why = match e.kind() {
            std::io::ErrorKind::NotFound => "does not exist".to_string(),
            _ => e.to_string(),
        };
        read_error(path, what, why)
    })?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(read_error(path, what, format!("it is {kind}")));
    }
    if meta.len() > max {
        let why = format!(
            "{} bytes is more than the {max} bytes lancer reads",
            meta.len()
        );
        return Err(read_error(path, what, why));
    }
    Ok(meta.len())
}

/// [`read_checked`] as UTF-8 text; the error names the line where the text stops being UTF-8.
pub fn read_text_checked(path: &Path, what: &str, max: u64) -> Result<String> {
    let bytes = read_checked(path, what, max)?;
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        Error::input(
            path,
            Some(format!("line {line}")),
            format!("{what} is not valid UTF-8"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_files_read_in_halves_equal_their_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.bin");
        let bytes: Vec<u8> = (0..(9u32 << 20) + 7)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8)
            .collect();
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(
            read_checked(&path, "test file", MAX_MESH_BYTES).unwrap(),
            bytes
        );
        let small = dir.path().join("small.bin");
        std::fs::write(&small, &bytes[..1000]).unwrap();
        assert_eq!(
            read_checked(&small, "test file", MAX_MESH_BYTES).unwrap(),
            bytes[..1000]
        );
        let err = read_checked(&path, "test file", 1 << 20)
            .unwrap_err()
            .to_string();
        assert!(err.contains("more than"), "{err}");
    }
}
