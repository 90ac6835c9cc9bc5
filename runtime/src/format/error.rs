//! Why a model file was rejected.

use core::fmt;

use crate::arch::{Shape, MAX_TENSOR_NAME_LEN};

/// A tensor name as found in a file.
pub type TensorName = heapless::String<MAX_TENSOR_NAME_LEN>;

/// Why a `.dsr` file could not be loaded. Every message says what was expected and what was
/// found. Lengths and offsets are in bytes unless a field name says otherwise.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum LoadError {
    /// The input ends before the file does (the header or the lengths it records).
    Truncated {
        /// Length the file needs.
        expected_len: u64,
        /// Length given.
        found_len: u64,
    },
    /// The input continues past the end the header records.
    TrailingBytes {
        /// Length the header records.
        expected_len: u64,
        /// Length given.
        found_len: u64,
    },
    /// The first four bytes are not [`super::MAGIC`].
    BadMagic {
        /// The bytes found.
        found: [u8; 4],
    },
    /// A format version this runtime does not read.
    UnsupportedVersion {
        /// The version found.
        found: u16,
    },
    /// A version-2 spec names an attention kind this runtime does not know.
    UnknownAttention {
        /// The code found ([`crate::Attention::code`] knows 0 and 1).
        found: u16,
    },
    /// Header flags this runtime does not know (it knows none).
    UnsupportedFlags {
        /// The flags found.
        found: u16,
    },
    /// The CRC-32 over everything after the header does not match the header's.
    ChecksumMismatch {
        /// CRC recorded in the header.
        expected: u32,
        /// CRC of the bytes given.
        found: u32,
    },
    /// The spec section is not a valid postcard-encoded model spec.
    SpecDecode {
        /// Length of the spec section.
        spec_len: u32,
    },
    /// The spec decoded from fewer bytes than its section holds.
    SpecTrailingBytes {
        /// Length of the spec section.
        spec_len: u32,
        /// Bytes the spec actually used.
        used: u32,
    },
    /// A padding byte between the spec and the tensor data is not zero.
    NonZeroPadding {
        /// File offset of the byte.
        offset: u64,
    },
    /// A size that must equal the runtime's (feature sizes, action count) differs.
    ArchitectureMismatch {
        /// Which size.
        field: &'static str,
        /// The runtime's size.
        expected: u32,
        /// The file's size.
        found: u32,
    },
    /// A size outside the runtime's capacities.
    DimensionOutOfRange {
        /// Which size.
        field: &'static str,
        /// Smallest supported.
        min: u32,
        /// Largest supported.
        max: u32,
        /// The file's size.
        found: u32,
    },
    /// The attention heads do not divide the model width.
    HeadsDoNotDivide {
        /// Model width.
        d_model: u32,
        /// Heads.
        n_heads: u32,
    },
    /// The file's featurizer version is not the runtime's.
    FeatureSpecVersion {
        /// The runtime's version.
        expected: u16,
        /// The file's version.
        found: u16,
    },
    /// The file's action set version is none this runtime knows ([`crate::ActionSet::ALL`]:
    /// 1 and 2).
    ActionSetVersion {
        /// The file's version.
        found: u16,
    },
    /// The architecture's `n_actions` is not its action set's number of actions.
    ActionCountMismatch {
        /// The file's action set version.
        action_set_version: u16,
        /// That set's number of actions ([`crate::ActionSet::len`]).
        expected: u16,
        /// The file's `n_actions`.
        found: u16,
    },
    /// A tensor the architecture requires is absent from the tensor table.
    MissingTensor {
        /// Its name.
        name: &'static str,
    },
    /// The tensor table holds a tensor the architecture does not use.
    UnexpectedTensor {
        /// Its name.
        name: TensorName,
    },
    /// The tensor table lists a tensor twice.
    DuplicateTensor {
        /// Its name.
        name: &'static str,
    },
    /// A tensor's shape is not the one the architecture implies.
    ShapeMismatch {
        /// The tensor.
        name: &'static str,
        /// The shape the architecture implies.
        expected: Shape,
        /// The file's shape.
        found: Shape,
    },
    /// A tensor extends past the end of the tensor data.
    TensorOutOfBounds {
        /// The tensor.
        name: &'static str,
        /// Its offset, f32 elements from the start of the tensor data.
        offset_elems: u32,
        /// Its length, f32 elements.
        len_elems: u32,
        /// Length of the tensor data, f32 elements.
        data_len_elems: u32,
    },
    /// Two tensors share elements.
    TensorsOverlap {
        /// One tensor.
        first: &'static str,
        /// The other.
        second: &'static str,
    },
    /// The tensor data section is not exactly the tensors' total size.
    TensorDataLength {
        /// Total size of the tensors, bytes.
        expected: u64,
        /// Size of the section, bytes.
        found: u64,
    },
    /// A weight is NaN or infinite.
    NonFiniteWeight {
        /// The tensor.
        name: &'static str,
        /// Element index within the tensor.
        index: u32,
    },
    /// In-place loading needs the tensor data 4-byte aligned in memory; use
    /// [`crate::Model::from_bytes_in`] (copy into a buffer) or align the bytes.
    UnalignedData {
        /// Address of the tensor data modulo 4.
        address_mod_4: u8,
    },
    /// In-place loading needs a little-endian target; use [`crate::Model::from_bytes_in`].
    InPlaceUnsupported,
    /// The caller's buffer cannot hold the tensor data.
    BufferTooSmall {
        /// f32 elements needed.
        expected: usize,
        /// f32 elements given.
        found: usize,
    },
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use LoadError::*;
        match self {
            Truncated {
                expected_len,
                found_len,
            } => write!(
                f,
                "truncated model file: expected {expected_len} bytes, found {found_len}"
            ),
            TrailingBytes {
                expected_len,
                found_len,
            } => write!(
                f,
                "trailing bytes after the model file: expected {expected_len} bytes, found {found_len}"
            ),
            BadMagic { found } => write!(
                f,
                "not a .dsr model file: expected magic {:?}, found {found:?}",
                super::MAGIC
            ),
            UnsupportedVersion { found } => write!(
                f,
                "unsupported .dsr format version: expected 1 or 2, found {found}"
            ),
            UnknownAttention { found } => write!(
                f,
                "architecture attention: expected 0 (shared) or 1 (per-kind), found {found}"
            ),
            UnsupportedFlags { found } => {
                write!(f, "unsupported header flags: expected 0x0000, found {found:#06x}")
            }
            ChecksumMismatch { expected, found } => write!(
                f,
                "checksum mismatch (corrupted file): expected CRC-32 {expected:#010x}, found {found:#010x}"
            ),
            SpecDecode { spec_len } => write!(
                f,
                "expected a postcard-encoded model spec in {spec_len} bytes, found undecodable bytes"
            ),
            SpecTrailingBytes { spec_len, used } => write!(
                f,
                "model spec section: expected {spec_len} bytes of spec, found a spec of {used} bytes"
            ),
            NonZeroPadding { offset } => {
                write!(f, "padding byte at offset {offset}: expected 0, found non-zero")
            }
            ArchitectureMismatch {
                field,
                expected,
                found,
            } => write!(f, "architecture {field}: expected {expected}, found {found}"),
            DimensionOutOfRange {
                field,
                min,
                max,
                found,
            } => write!(
                f,
                "architecture {field}: expected {min} to {max} (runtime capacity), found {found}"
            ),
            HeadsDoNotDivide { d_model, n_heads } => write!(
                f,
                "architecture: expected n_heads to divide d_model, found d_model {d_model}, n_heads {n_heads}"
            ),
            FeatureSpecVersion { expected, found } => write!(
                f,
                "feature spec version: expected {expected}, found {found}"
            ),
            ActionSetVersion { found } => write!(
                f,
                "action set version: expected 1 (9 actions) or 2 (17 actions), found {found}"
            ),
            ActionCountMismatch {
                action_set_version,
                expected,
                found,
            } => write!(
                f,
                "architecture n_actions: expected {expected} (action set {action_set_version}), found {found}"
            ),
            MissingTensor { name } => {
                write!(f, "tensor table: expected tensor {name:?}, found none")
            }
            UnexpectedTensor { name } => write!(
                f,
                "tensor table: expected only the architecture's tensors, found {:?}",
                name.as_str()
            ),
            DuplicateTensor { name } => {
                write!(f, "tensor table: expected {name:?} once, found it twice")
            }
            ShapeMismatch {
                name,
                expected,
                found,
            } => write!(
                f,
                "tensor {name:?}: expected shape {:?}, found {:?}",
                expected.as_slice(),
                found.as_slice()
            ),
            TensorOutOfBounds {
                name,
                offset_elems,
                len_elems,
                data_len_elems,
            } => write!(
                f,
                "tensor {name:?}: expected elements within 0..{data_len_elems}, found {offset_elems}..{}",
                u64::from(*offset_elems) + u64::from(*len_elems)
            ),
            TensorsOverlap { first, second } => write!(
                f,
                "tensors {first:?} and {second:?}: expected disjoint data, found overlapping"
            ),
            TensorDataLength { expected, found } => write!(
                f,
                "tensor data: expected {expected} bytes, found {found}"
            ),
            NonFiniteWeight { name, index } => write!(
                f,
                "tensor {name:?} element {index}: expected a finite weight, found NaN or infinity"
            ),
            UnalignedData { address_mod_4 } => write!(
                f,
                "in-place load: expected tensor data at a 4-byte aligned address, found address mod 4 = {address_mod_4} (copy with Model::from_bytes_in)"
            ),
            InPlaceUnsupported => f.write_str(
                "in-place load: expected a little-endian target, found big-endian (copy with Model::from_bytes_in)",
            ),
            BufferTooSmall { expected, found } => write!(
                f,
                "weight buffer: expected at least {expected} f32 elements, found {found}"
            ),
        }
    }
}

// `core::error::Error` is `std::error::Error`, so this serves std users in every build.
impl core::error::Error for LoadError {}

#[cfg(feature = "std")]
impl From<LoadError> for std::io::Error {
    fn from(e: LoadError) -> Self {
        std::io::Error::new(std::io::ErrorKind::InvalidData, e)
    }
}
