//! The postcard-encoded spec section: architecture, versions, tensor table.

use serde::{Deserialize, Serialize};

use crate::arch::{Architecture, Shape, MAX_TENSORS};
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
