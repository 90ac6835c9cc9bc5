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
/// Its serde form is the version-1 spec; version 2 appends the architecture's attention
/// ([`crate::Attention::code`]), which the format layer reads and writes around it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelSpec {
    /// Network sizes.
    pub architecture: Architecture,
    /// [`crate::featurize::FEATURE_SPEC_VERSION`] the model was trained with.
    pub feature_spec_version: u16,
    /// [`crate::ActionSet::version`] of the actions the model chooses from: 1 (9 actions)
    /// or 2 (17). The loader gives it to the architecture ([`Architecture::action_set`]),
    /// whose `n_actions` must be that set's length.
    pub action_set_version: u16,
    /// Where each tensor lives in the tensor data section.
    pub tensors: heapless::Vec<TensorEntry, MAX_TENSORS>,
}

/// The attention of a spec of format `version`, read from `rest`, the bytes of the spec
/// section after the postcard [`ModelSpec`]: none in version 1 ([`Attention::Shared`]), one
/// varint code in version 2 ([`crate::Attention::code`]). Returns it and the bytes left over.
///
/// Version 2 appends rather than inserts the field, so a version-1 spec mislabelled as 2
/// runs out of bytes (`SpecDecode`) instead of being read shifted by one field. Kept apart
/// from the `ModelSpec` decoding (which the validator does in place) so no extra copy of the
/// ~1 KiB spec lands on a flight controller's stack.
pub(crate) fn take_attention(version: u16, rest: &[u8]) -> Result<(Attention, &[u8]), SpecError> {
    if version < 2 {
        return Ok((Attention::Shared, rest));
    }
    let (code, rest): (u16, &[u8]) =
        postcard::take_from_bytes(rest).map_err(|_| SpecError::Decode)?;
    let attention = Attention::from_code(code).ok_or(SpecError::UnknownAttention(code))?;
    Ok((attention, rest))
}

/// Why [`take_attention`] failed (the caller adds the section's length to make a `LoadError`).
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
    let attention = spec.architecture.attention();
    let version = attention.format_version();
    let mut bytes = postcard::to_allocvec(spec)?;
    if version >= 2 {
        bytes.extend_from_slice(&postcard::to_allocvec(&attention.code())?);
    }
    Ok((version, bytes))
}
