//! Every check a model file passes before the runtime uses it; the kernels trust the result.

use crate::action::ActionSet;
use crate::arch::{ExpectedTensor, MAX_TENSORS};
use crate::featurize::FEATURE_SPEC_VERSION;
use crate::format::header::{self, HEADER_LEN};
use crate::format::spec::{self, SpecError};
use crate::format::{LoadError, ModelSpec};

/// Where one tensor lives, f32 elements from the start of the tensor data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct TensorRange {
    pub start: u32,
    pub len: u32,
}

impl TensorRange {
    pub fn end(self) -> u64 {
        u64::from(self.start) + u64::from(self.len)
    }
}

/// A file that passed every check.
#[derive(Clone, Debug)]
pub(crate) struct Validated {
    pub spec: ModelSpec,
    /// Ranges in [`crate::Architecture::expected_tensors`] order.
    pub ranges: [TensorRange; MAX_TENSORS],
    /// File offset of the tensor data.
    pub data_start: usize,
    /// Tensor data length, f32 elements.
    pub data_len_elems: usize,
}

/// Runs every check on a complete model file.
pub(crate) fn validate(bytes: &[u8]) -> Result<Validated, LoadError> {
    // 1. Header: magic, version, flags, lengths.
    let h = header::parse(bytes)?;
    let body = bytes.get(HEADER_LEN..h.file_len).unwrap_or_default();

    // 2. Checksum before decoding anything, so corruption is reported as corruption.
    let crc = super::crc32::hash(body);
    if crc != h.crc {
        return Err(LoadError::ChecksumMismatch {
            expected: h.crc,
            found: crc,
        });
    }

    // 3. Spec, exactly filling its section, then zero padding.
    let spec_end = HEADER_LEN + h.spec_len as usize;
    let spec_bytes = bytes.get(HEADER_LEN..spec_end).unwrap_or_default();
    let (mut spec, rest): (ModelSpec, &[u8]) =
        postcard::take_from_bytes(spec_bytes).map_err(|_| LoadError::SpecDecode {
            spec_len: h.spec_len,
        })?;
    let (attention, rest) = spec::take_attention(h.version, rest).map_err(|e| match e {
        SpecError::Decode => LoadError::SpecDecode {
            spec_len: h.spec_len,
        },
        SpecError::UnknownAttention(found) => LoadError::UnknownAttention { found },
    })?;
    spec.architecture.set_attention(attention);
    if !rest.is_empty() {
        return Err(LoadError::SpecTrailingBytes {
            spec_len: h.spec_len,
            used: h.spec_len - rest.len() as u32,
        });
    }
    let padding = bytes.get(spec_end..h.data_start).unwrap_or_default();
    if let Some(i) = padding.iter().position(|&b| b != 0) {
        return Err(LoadError::NonZeroPadding {
            offset: (spec_end + i) as u64,
        });
    }

    // 4. Versions and architecture against the runtime's.
    if spec.feature_spec_version != FEATURE_SPEC_VERSION {
        return Err(LoadError::FeatureSpecVersion {
            expected: FEATURE_SPEC_VERSION,
            found: spec.feature_spec_version,
        });
    }
    let Some(action_set) = ActionSet::from_version(spec.action_set_version) else {
        return Err(LoadError::ActionSetVersion {
            found: spec.action_set_version,
        });
    };
    // The architecture carries the set; `validate` then checks `n_actions` against it.
    spec.architecture.set_action_set_code(action_set);
    spec.architecture.validate()?;

    // 5. Tensor table: exactly the architecture's tensors, shapes, bounds, no overlap, and
    //    the data section exactly their size.
    let expected = spec.architecture.expected_tensors();
    let data_len_elems = (h.data_len / 4) as usize;
    let ranges = table_ranges(&spec, &expected, data_len_elems as u64)?;
    let total_bytes = 4 * expected.iter().map(|t| t.len() as u64).sum::<u64>();
    if u64::from(h.data_len) != total_bytes {
        return Err(LoadError::TensorDataLength {
            expected: total_bytes,
            found: u64::from(h.data_len),
        });
    }

    // 6. Every weight finite (read byte-wise: the bytes may be unaligned).
    let data = bytes.get(h.data_start..h.file_len).unwrap_or_default();
    for (t, r) in expected.iter().zip(ranges.iter()) {
        let tensor = data
            .get(r.start as usize * 4..r.end() as usize * 4)
            .unwrap_or_default();
        for (index, le) in tensor.chunks_exact(4).enumerate() {
            let w = f32::from_le_bytes([le[0], le[1], le[2], le[3]]);
            if !w.is_finite() {
                return Err(LoadError::NonFiniteWeight {
                    name: t.name,
                    index: index as u32,
                });
            }
        }
    }

    Ok(Validated {
        spec,
        ranges,
        data_start: h.data_start,
        data_len_elems,
    })
}

/// Matches the file's tensor table to the architecture's, returning the ranges in
/// architecture order.
fn table_ranges(
    spec: &ModelSpec,
    expected: &[ExpectedTensor],
    data_len_elems: u64,
) -> Result<[TensorRange; MAX_TENSORS], LoadError> {
    let mut ranges = [TensorRange::default(); MAX_TENSORS];
    let mut seen = [false; MAX_TENSORS];
    for entry in &spec.tensors {
        let Some(i) = expected.iter().position(|t| t.name == entry.name.as_str()) else {
            return Err(LoadError::UnexpectedTensor {
                name: entry.name.clone(),
            });
        };
        let want = &expected[i];
        if seen[i] {
            return Err(LoadError::DuplicateTensor { name: want.name });
        }
        seen[i] = true;
        if entry.shape != want.shape {
            return Err(LoadError::ShapeMismatch {
                name: want.name,
                expected: want.shape.clone(),
                found: entry.shape.clone(),
            });
        }
        // Valid architectures keep every tensor far below u32::MAX elements.
        let r = TensorRange {
            start: entry.offset_elems,
            len: want.len() as u32,
        };
        if r.end() > data_len_elems {
            return Err(LoadError::TensorOutOfBounds {
                name: want.name,
                offset_elems: r.start,
                len_elems: r.len,
                data_len_elems: data_len_elems as u32,
            });
        }
        ranges[i] = r;
    }
    if let Some(i) = seen.iter().take(expected.len()).position(|s| !s) {
        return Err(LoadError::MissingTensor {
            name: expected[i].name,
        });
    }
    for i in 0..expected.len() {
        for j in i + 1..expected.len() {
            let (a, b) = (ranges[i], ranges[j]);
            if u64::from(a.start) < b.end() && u64::from(b.start) < a.end() {
                return Err(LoadError::TensorsOverlap {
                    first: expected[i].name,
                    second: expected[j].name,
                });
            }
        }
    }
    Ok(ranges)
}
