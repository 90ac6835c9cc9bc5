//! The fixed 20-byte little-endian header.
//!
//! | bytes | field |
//! |---|---|
//! | 0..4 | magic `b"DSRN"` |
//! | 4..6 | format version (u16): 1, or 2 for a spec that records the attention |
//! | 6..8 | flags (u16, none defined: must be 0) |
//! | 8..12 | spec section length (u32) |
//! | 12..16 | tensor data length (u32, bytes) |
//! | 16..20 | CRC-32 (IEEE) of every byte after the header |
//!
//! The spec follows the header; zero padding brings the tensor data to a file offset that is
//! a multiple of [`DATA_ALIGN`], so a file placed at a 4-aligned address (flash, a `u32`
//! buffer) has 4-aligned f32 tensors.

use crate::format::LoadError;

/// File magic.
pub const MAGIC: [u8; 4] = *b"DSRN";
/// The newest format version this runtime reads and writes. The writer uses the oldest
/// version that can hold a model ([`crate::Attention::format_version`]): 1 for shared
/// attention, 2 for per-kind; the reader takes every version in [`FORMAT_VERSIONS`].
pub const FORMAT_VERSION: u16 = 2;
/// Every format version this runtime reads: 1 (no attention field, shared attention) and 2
/// (the spec ends with the attention kind).
pub const FORMAT_VERSIONS: [u16; 2] = [1, 2];
/// Header length, bytes.
pub const HEADER_LEN: usize = 20;
/// Alignment of the tensor data's file offset, bytes.
pub const DATA_ALIGN: usize = 16;

/// The parsed header and the section positions it implies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Header {
    /// One of [`FORMAT_VERSIONS`].
    pub version: u16,
    pub spec_len: u32,
    pub data_len: u32,
    pub crc: u32,
    /// File offset of the tensor data.
    pub data_start: usize,
    /// Total file length.
    pub file_len: usize,
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    let mut le = [0u8; 2];
    if let Some(s) = b.get(at..at + 2) {
        le.copy_from_slice(s);
    }
    u16::from_le_bytes(le)
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut le = [0u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        le.copy_from_slice(s);
    }
    u32::from_le_bytes(le)
}

/// File offset of the tensor data for a spec of `spec_len` bytes.
pub(crate) fn data_start(spec_len: u32) -> u64 {
    let end = HEADER_LEN as u64 + u64::from(spec_len);
    end.div_ceil(DATA_ALIGN as u64) * DATA_ALIGN as u64
}

/// Parses the header and checks the file length it records against `bytes.len()`.
pub(crate) fn parse(bytes: &[u8]) -> Result<Header, LoadError> {
    let found_len = bytes.len() as u64;
    let Some(head) = bytes.get(..HEADER_LEN) else {
        return Err(LoadError::Truncated {
            expected_len: HEADER_LEN as u64,
            found_len,
        });
    };
    let mut magic = [0u8; 4];
    magic.copy_from_slice(&head[..4]);
    if magic != MAGIC {
        return Err(LoadError::BadMagic { found: magic });
    }
    let version = u16_at(head, 4);
    if !FORMAT_VERSIONS.contains(&version) {
        return Err(LoadError::UnsupportedVersion { found: version });
    }
    let flags = u16_at(head, 6);
    if flags != 0 {
        return Err(LoadError::UnsupportedFlags { found: flags });
    }
    let spec_len = u32_at(head, 8);
    let data_len = u32_at(head, 12);
    let crc = u32_at(head, 16);
    let data_start = data_start(spec_len);
    let file_len = data_start + u64::from(data_len);
    if found_len < file_len {
        return Err(LoadError::Truncated {
            expected_len: file_len,
            found_len,
        });
    }
    if found_len > file_len {
        return Err(LoadError::TrailingBytes {
            expected_len: file_len,
            found_len,
        });
    }
    // Both fit in usize: they are at most `bytes.len()`.
    Ok(Header {
        version,
        spec_len,
        data_len,
        crc,
        data_start: data_start as usize,
        file_len: file_len as usize,
    })
}

/// Header bytes of a file of format `version` with the given sections.
#[cfg(feature = "alloc")]
pub(crate) fn encode(version: u16, spec_len: u32, data_len: u32, crc: u32) -> [u8; HEADER_LEN] {
    let mut h = [0u8; HEADER_LEN];
    h[..4].copy_from_slice(&MAGIC);
    h[4..6].copy_from_slice(&version.to_le_bytes());
    h[6..8].copy_from_slice(&0u16.to_le_bytes());
    h[8..12].copy_from_slice(&spec_len.to_le_bytes());
    h[12..16].copy_from_slice(&data_len.to_le_bytes());
    h[16..20].copy_from_slice(&crc.to_le_bytes());
    h
}
