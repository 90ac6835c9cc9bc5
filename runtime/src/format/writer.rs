//! Writing `.dsr` files (needs `alloc`): used by the trainer's export and by the tests.

use alloc::string::String;
use alloc::vec::Vec;
use core::fmt;

use crate::arch::Architecture;
use crate::featurize::FEATURE_SPEC_VERSION;
use crate::format::header::{self, HEADER_LEN};
use crate::format::spec;
use crate::format::validate::validate;
use crate::format::{LoadError, ModelSpec, TensorEntry, TensorName};

/// Why a model could not be written.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum WriteError {
    /// The architecture is outside the runtime's capacities or sizes.
    InvalidArchitecture(LoadError),
    /// A tensor the architecture requires was not given.
    MissingTensor {
        /// Its name.
        name: &'static str,
    },
    /// A tensor was given that the architecture does not use.
    UnknownTensor {
        /// Its name.
        name: String,
    },
    /// A tensor was given twice.
    DuplicateTensor {
        /// Its name.
        name: &'static str,
    },
    /// A tensor has the wrong number of elements for its shape.
    WrongLength {
        /// The tensor.
        name: &'static str,
        /// Elements its shape needs.
        expected: usize,
        /// Elements given.
        found: usize,
    },
    /// A weight is NaN or infinite.
    NonFiniteWeight {
        /// The tensor.
        name: &'static str,
        /// Element index.
        index: usize,
    },
    /// A section exceeds the format's u32 lengths.
    TooLarge,
    /// The spec could not be postcard-encoded (a tensor name longer than the format allows).
    Encode,
    /// The written bytes failed the loader's validation (a bug if it ever happens).
    SelfCheck(LoadError),
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteError::InvalidArchitecture(e) => write!(f, "invalid architecture: {e}"),
            WriteError::MissingTensor { name } => {
                write!(f, "expected tensor {name:?}, found none")
            }
            WriteError::UnknownTensor { name } => write!(
                f,
                "expected only the architecture's tensors, found {name:?}"
            ),
            WriteError::DuplicateTensor { name } => {
                write!(f, "expected tensor {name:?} once, found it twice")
            }
            WriteError::WrongLength {
                name,
                expected,
                found,
            } => write!(
                f,
                "tensor {name:?}: expected {expected} elements, found {found}"
            ),
            WriteError::NonFiniteWeight { name, index } => write!(
                f,
                "tensor {name:?} element {index}: expected a finite weight, found NaN or infinity"
            ),
            WriteError::TooLarge => f.write_str("expected sections below 4 GiB, found larger"),
            WriteError::Encode => f.write_str("model spec could not be encoded"),
            WriteError::SelfCheck(e) => write!(f, "written model failed validation: {e}"),
        }
    }
}

impl core::error::Error for WriteError {}

/// Writes a validated `.dsr` file for `arch` from named row-major tensors (any order).
///
/// Every tensor of [`Architecture::expected_tensors`] must be given exactly once with the
/// implied number of elements, all finite. The result passes [`crate::Model::from_bytes`].
pub fn write_model(arch: &Architecture, tensors: &[(&str, &[f32])]) -> Result<Vec<u8>, WriteError> {
    arch.validate().map_err(WriteError::InvalidArchitecture)?;
    let expected = arch.expected_tensors();
    for (name, _) in tensors {
        if !expected.iter().any(|t| t.name == *name) {
            return Err(WriteError::UnknownTensor {
                name: (*name).into(),
            });
        }
    }
    let mut data = Vec::with_capacity(arch.param_count());
    let mut table = heapless::Vec::new();
    for t in &expected {
        let mut given = tensors.iter().filter(|(n, _)| *n == t.name);
        let Some((_, values)) = given.next() else {
            return Err(WriteError::MissingTensor { name: t.name });
        };
        if given.next().is_some() {
            return Err(WriteError::DuplicateTensor { name: t.name });
        }
        if values.len() != t.len() {
            return Err(WriteError::WrongLength {
                name: t.name,
                expected: t.len(),
                found: values.len(),
            });
        }
        if let Some(index) = values.iter().position(|w| !w.is_finite()) {
            return Err(WriteError::NonFiniteWeight {
                name: t.name,
                index,
            });
        }
        let offset_elems = u32::try_from(data.len()).map_err(|_| WriteError::TooLarge)?;
        let name = TensorName::try_from(t.name).map_err(|_| WriteError::Encode)?;
        // `expected` has at most MAX_TENSORS entries, the table's capacity.
        let _ = table.push(TensorEntry {
            name,
            shape: t.shape.clone(),
            offset_elems,
        });
        data.extend_from_slice(values);
    }
    let spec = ModelSpec {
        architecture: arch.clone(),
        feature_spec_version: FEATURE_SPEC_VERSION,
        // 1 for every model written before set 2 existed, so those files keep their bytes.
        action_set_version: arch.action_set().version(),
        tensors: table,
    };
    let bytes = encode_raw(&spec, &data)?;
    validate(&bytes).map_err(WriteError::SelfCheck)?;
    Ok(bytes)
}

/// Encodes `spec` and `data` as a `.dsr` file with a correct header, padding and checksum,
/// **without** checking that they agree. The format version follows the attention: 1 for
/// shared, 2 for per-kind ([`crate::Attention::format_version`]).
///
/// For tools and tests that need well-formed files with wrong contents (a bad shape, a NaN
/// weight) to check that loading rejects them; use [`write_model`] otherwise.
pub fn encode_raw(spec: &ModelSpec, data: &[f32]) -> Result<Vec<u8>, WriteError> {
    let (version, spec_bytes) = spec::encode(spec).map_err(|_| WriteError::Encode)?;
    let spec_len = u32::try_from(spec_bytes.len()).map_err(|_| WriteError::TooLarge)?;
    let data_len = data
        .len()
        .checked_mul(4)
        .and_then(|n| u32::try_from(n).ok())
        .ok_or(WriteError::TooLarge)?;
    let data_start = header::data_start(spec_len) as usize;
    let mut out = Vec::with_capacity(data_start + data_len as usize);
    out.extend_from_slice(&[0u8; HEADER_LEN]);
    out.extend_from_slice(&spec_bytes);
    out.resize(data_start, 0);
    for w in data {
        out.extend_from_slice(&w.to_le_bytes());
    }
    let crc = super::crc32::hash(&out[HEADER_LEN..]);
    out[..HEADER_LEN].copy_from_slice(&header::encode(version, spec_len, data_len, crc));
    Ok(out)
}
