//! The checkpoint container: a fixed header, then the payload, written atomically.
//!
//! ```text
//! offset  size  field
//! 0       8     magic  b"DSRCKPT\0"
//! 8       4     format version (u32 LE)
//! 12      8     payload length in bytes (u64 LE)
//! 20      4     CRC-32 (IEEE) of the payload (u32 LE)
//! 24      ..    payload
//! ```
//!
//! Writing goes to a temporary file in the destination's directory, is fsynced, then renamed
//! over the destination, so a crash leaves either the old checkpoint or the new one, never a
//! torn file.

use std::io::Write;
use std::path::Path;

use super::codec::DecodeError;

/// First bytes of every checkpoint.
pub const MAGIC: [u8; 8] = *b"DSRCKPT\0";
/// Current format version.
pub const FORMAT_VERSION: u32 = 1;
/// Header size in bytes.
pub const HEADER_LEN: usize = 24;

/// Why a checkpoint could not be read or written.
#[derive(Debug)]
#[non_exhaustive]
pub enum CheckpointError {
    /// Reading or writing the file failed.
    Io(std::io::Error),
    /// The file is shorter than its header says (`found` of `expected` bytes).
    Truncated {
        /// Bytes the header promises (header included).
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// The file does not start with the checkpoint magic (not a checkpoint).
    BadMagic {
        /// The first bytes found.
        found: Vec<u8>,
    },
    /// A format version this build cannot read.
    UnsupportedVersion {
        /// Version in the file.
        found: u32,
        /// The version supported.
        supported: u32,
    },
    /// The payload's CRC-32 does not match the header (the file is corrupt).
    ChecksumMismatch {
        /// CRC in the header.
        expected: u32,
        /// CRC of the bytes present.
        found: u32,
    },
    /// The file is longer than the header says.
    TrailingBytes {
        /// Extra bytes after the payload.
        extra: u64,
    },
    /// The payload passed the checksum but does not decode (written by a buggy build).
    Decode(DecodeError),
}

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckpointError::Io(e) => write!(f, "checkpoint I/O failed: {e}"),
            CheckpointError::Truncated { expected, found } => write!(
                f,
                "checkpoint is truncated: expected {expected} bytes, found {found}"
            ),
            CheckpointError::BadMagic { found } => write!(
                f,
                "not a dsrnet checkpoint: expected magic {:?}, found {:?}",
                String::from_utf8_lossy(&MAGIC),
                String::from_utf8_lossy(found)
            ),
            CheckpointError::UnsupportedVersion { found, supported } => write!(
                f,
                "unsupported checkpoint format version {found}; this build reads version {supported}"
            ),
            CheckpointError::ChecksumMismatch { expected, found } => write!(
                f,
                "checkpoint is corrupt: CRC-32 expected {expected:#010x}, found {found:#010x}"
            ),
            CheckpointError::TrailingBytes { extra } => {
                write!(f, "checkpoint has {extra} unexpected bytes after its payload")
            }
            CheckpointError::Decode(e) => write!(f, "checkpoint payload is malformed: {e}"),
        }
    }
}

impl std::error::Error for CheckpointError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CheckpointError::Io(e) => Some(e),
            CheckpointError::Decode(e) => Some(e),
            _ => None,
        }
    }
}

impl From<DecodeError> for CheckpointError {
    fn from(e: DecodeError) -> Self {
        CheckpointError::Decode(e)
    }
}

/// The header of a payload of `len` bytes whose CRC-32 is `crc`.
fn header(len: u64, crc: u32) -> [u8; HEADER_LEN] {
    let mut h = [0u8; HEADER_LEN];
    h[..8].copy_from_slice(&MAGIC);
    h[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    h[12..20].copy_from_slice(&len.to_le_bytes());
    h[20..24].copy_from_slice(&crc.to_le_bytes());
    h
}

/// Header + payload as one byte vector.
pub fn seal(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&header(payload.len() as u64, crc32fast::hash(payload)));
    out.extend_from_slice(payload);
    out
}

/// Where a streamed payload goes: the file, with its length and CRC-32 kept as it grows.
pub struct PayloadSink {
    out: std::io::BufWriter<std::fs::File>,
    crc: crc32fast::Hasher,
    len: u64,
}

impl PayloadSink {
    /// Appends `bytes` to the payload.
    pub fn write(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.crc.update(bytes);
        self.len += bytes.len() as u64;
        self.out.write_all(bytes)
    }
}

/// Writes a checkpoint file whose payload `payload` streams into the sink it is given, with
/// [`write_atomic`]'s guarantees. The header's length and CRC are written last (the file
/// starts with a placeholder), so the payload is never held in memory whole: the bytes are
/// those of [`seal`] over the same payload.
pub fn write_atomic_streamed(
    path: &Path,
    payload: impl FnOnce(&mut PayloadSink) -> std::io::Result<()>,
) -> std::io::Result<()> {
    replace_atomically(path, |f| {
        use std::io::{Seek, SeekFrom};
        f.write_all(&[0u8; HEADER_LEN])?;
        let mut sink = PayloadSink {
            out: std::io::BufWriter::with_capacity(1 << 20, f.try_clone()?),
            crc: crc32fast::Hasher::new(),
            len: 0,
        };
        payload(&mut sink)?;
        let PayloadSink { out, crc, len } = sink;
        out.into_inner().map_err(|e| e.into_error())?;
        f.seek(SeekFrom::Start(0))?;
        f.write_all(&header(len, crc.finalize()))
    })
}

/// Checks the header and checksum of `bytes`; returns the payload.
pub fn unseal(bytes: &[u8]) -> Result<&[u8], CheckpointError> {
    let found = bytes.len() as u64;
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        // A short file that is a prefix of the magic is a truncated checkpoint, not a stranger.
        if MAGIC.starts_with(bytes) {
            return Err(CheckpointError::Truncated {
                expected: HEADER_LEN as u64,
                found,
            });
        }
        return Err(CheckpointError::BadMagic {
            found: bytes[..bytes.len().min(MAGIC.len())].to_vec(),
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(CheckpointError::Truncated {
            expected: HEADER_LEN as u64,
            found,
        });
    }
    let word =
        |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let version = word(8);
    if version != FORMAT_VERSION {
        return Err(CheckpointError::UnsupportedVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let mut len8 = [0u8; 8];
    len8.copy_from_slice(&bytes[12..20]);
    let payload_len = u64::from_le_bytes(len8);
    let expected = payload_len.saturating_add(HEADER_LEN as u64);
    if found < expected {
        return Err(CheckpointError::Truncated { expected, found });
    }
    if found > expected {
        return Err(CheckpointError::TrailingBytes {
            extra: found - expected,
        });
    }
    let payload = &bytes[HEADER_LEN..];
    let crc = crc32fast::hash(payload);
    let want = word(20);
    if crc != want {
        return Err(CheckpointError::ChecksumMismatch {
            expected: want,
            found: crc,
        });
    }
    Ok(payload)
}

/// Writes `bytes` to `path` atomically: temp file in the same directory, fsync, rename,
/// fsync of the directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    replace_atomically(path, |f| f.write_all(bytes))
}

/// Fills a temporary file in `path`'s directory with `fill`, fsyncs it, renames it over
/// `path` and fsyncs the directory; the temporary file is removed on failure.
fn replace_atomically(
    path: &Path,
    fill: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "checkpoint".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        fill(&mut f)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)?;
        // The rename is durable only once the directory entry is; not all platforms allow
        // opening a directory, so a failure here is not an error.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seal_unseal_and_every_corruption_is_caught() {
        let payload: Vec<u8> = (0..200u32).map(|i| (i * 7 % 251) as u8).collect();
        let sealed = seal(&payload);
        assert_eq!(unseal(&sealed).unwrap(), payload.as_slice());
        for cut in 0..sealed.len() {
            assert!(
                matches!(
                    unseal(&sealed[..cut]),
                    Err(CheckpointError::Truncated { .. })
                ),
                "cut {cut}"
            );
        }
        for at in 0..sealed.len() {
            let mut bad = sealed.clone();
            bad[at] ^= 0x10;
            assert!(unseal(&bad).is_err(), "flip at {at}");
        }
        let mut long = sealed.clone();
        long.push(0);
        assert!(matches!(
            unseal(&long),
            Err(CheckpointError::TrailingBytes { extra: 1 })
        ));
        assert!(matches!(
            unseal(b"PK\x03\x04 zip file ....."),
            Err(CheckpointError::BadMagic { .. })
        ));
    }
}
