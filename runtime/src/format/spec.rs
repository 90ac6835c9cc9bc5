//! The postcard-encoded spec section: architecture, versions, tensor table.

use serde::{Deserialize, Serialize};

use crate::arch::{Architecture, Attention, Shape, MAX_TENSORS};
use crate::format::TensorName;

/// One tensor table entry.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TensorEntry {
    /// Name as in `docs/NETWORK.md`.
    pub name: TensorName,
    /// Shape, outermost first; row-major data.
    pub shape: Shape,
    /// Start, f32 elements from the start of the tensor data section.
    pub offset_elems: u32,
}

/// Everything in a model file but the weights.
///
/// Its serde form is the version-1 spec; version 2 appends `architecture.attention`
/// ([`crate::Attention::code`]), which the format layer reads and writes around it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelSpec {
    /// Network sizes.
    pub architecture: Architecture,
    /// [`crate::featurize::FEATURE_SPEC_VERSION`] the model was trained with.
    pub feature_spec_version: u16,
    /// [`crate::action::ACTION_SET_VERSION`] the model was trained with.
    pub action_set_version: u16,
    /// Where each tensor lives in the tensor data section.
    pub tensors: heapless::Vec<TensorEntry, MAX_TENSORS>,
}

/// Decodes a spec section of format `version`: the postcard [`ModelSpec`], and in version 2
/// the attention code after it ([`crate::Attention::code`], a varint). Returns the spec with
/// its attention set and the bytes of the section left over.
///
/// Version 2 appends rather than inserts the field, so a version-1 spec mislabelled as 2
/// runs out of bytes (`SpecDecode`) instead of being read shifted by one field.
pub(crate) fn decode(version: u16, bytes: &[u8]) -> Result<(ModelSpec, &[u8]), SpecError> {
    let (mut spec, rest): (ModelSpec, &[u8]) =
        postcard::take_from_bytes(bytes).map_err(|_| SpecError::Decode)?;
    if version < 2 {
        return Ok((spec, rest));
    }
    let (code, rest): (u16, &[u8]) =
        postcard::take_from_bytes(rest).map_err(|_| SpecError::Decode)?;
    spec.architecture.attention =
        Attention::from_code(code).ok_or(SpecError::UnknownAttention(code))?;
    Ok((spec, rest))
}

/// Why [`decode`] failed (the caller adds the section's length to make a `LoadError`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SpecError {
    /// Not a postcard spec of that version.
    Decode,
    /// A version-2 attention code this runtime does not know.
    UnknownAttention(u16),
}

/// The spec section of `spec` and its format version: version 1 (byte-identical to the files
/// written before version 2 existed) for shared attention, version 2 otherwise.
#[cfg(feature = "alloc")]
pub(crate) fn encode(spec: &ModelSpec) -> Result<(u16, alloc::vec::Vec<u8>), postcard::Error> {
    let attention = spec.architecture.attention;
    let version = attention.format_version();
    let mut bytes = postcard::to_allocvec(spec)?;
    if version >= 2 {
        bytes.extend_from_slice(&postcard::to_allocvec(&attention.code())?);
    }
    Ok((version, bytes))
}
