//! `dsrnet-onnx`: a `.dsr` policy as a standard ONNX graph, for Netron, ONNX Runtime and
//! TensorRT.
//!
//! The graph is the DSRNet forward pass of `docs/NETWORK.md` (the `graph` module states it
//! with shapes): the runtime's features in, Q-values out, the batch dimension dynamic.
//!
//! | input / output | shape | meaning |
//! |---|---|---|
//! | [`INPUT_OWN`] `own` | `(batch, 13)` float | own features (`dsrnet_runtime::featurize`) |
//! | [`INPUT_ENTITIES`] `entities` | `(batch, 16, 10)` float | entity feature rows |
//! | [`INPUT_KIND`] `kind` | `(batch, 16)` float | 0 = UAV, 1 = obstacle, per row |
//! | [`INPUT_MASK`] `mask` | `(batch, 16)` float | 1 = row present, 0 = absent |
//! | [`OUTPUT_Q`] `q_values` | `(batch, A)` float | Q-value per action, `A` = 9 (action set 1) or 17 (set 2), in `ActionSet::actions` order |
//!
//! Rows may be present in any order (attention does not depend on it); the runtime's
//! featurizer fills rows `0..n` and this crate's Python bindings produce exactly that.
//! Both attention options export, with the same inputs and output: shared (one softmax over
//! every token) and per-kind (`Attention::PerKind`: one softmax over the own token and the
//! UAV rows, one over the own token and the obstacle rows, `kind` choosing the pool).
//! Opset [`OPSET_VERSION`], IR version [`IR_VERSION`]; only standard operators (Gemm, MatMul,
//! Softmax, Where, …). The protobuf is written by hand (the `proto` module): no `protoc`.
//!
//! # Example
//! ```
//! use dsrnet_runtime::{random_model_bytes, Architecture, Attention};
//! let dsr = random_model_bytes(&Architecture::student(), 7).unwrap();
//! let onnx = dsrnet_onnx::export_dsr(&dsr).unwrap();
//! assert!(onnx.len() > 4 * Architecture::student().param_count());
//!
//! let per_kind = Architecture::student().with_attention(Attention::PerKind);
//! let dsr = random_model_bytes(&per_kind, 7).unwrap();
//! let onnx = dsrnet_onnx::export_dsr(&dsr).unwrap();
//! assert!(onnx.len() > 4 * per_kind.param_count());
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod graph;
mod proto;

use dsrnet_runtime::{Attention, LoadError, Model, FEATURE_SPEC_VERSION};

use crate::proto::Msg;

/// Graph input: own features, `(batch, 13)`.
pub const INPUT_OWN: &str = "own";
/// Graph input: entity feature rows, `(batch, 16, 10)`.
pub const INPUT_ENTITIES: &str = "entities";
/// Graph input: entity kind per row, `(batch, 16)`, 0 = UAV, 1 = obstacle.
pub const INPUT_KIND: &str = "kind";
/// Graph input: 1 where a row holds an entity, 0 where absent, `(batch, 16)`.
pub const INPUT_MASK: &str = "mask";
/// Graph output: Q-values, `(batch, 9)`.
pub const OUTPUT_Q: &str = "q_values";
/// ONNX operator set of the default domain (Softmax on one axis, Unsqueeze and Pad taking
/// their axes and pads as inputs: opset 13 or later).
pub const OPSET_VERSION: i64 = 17;
/// ONNX IR version matching [`OPSET_VERSION`] (ONNX 1.12).
pub const IR_VERSION: i64 = 8;

/// Why a model could not be exported.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ExportError {
    /// The `.dsr` bytes did not load (the runtime's reason).
    Load(LoadError),
    /// The model lacks a tensor its architecture requires (never for a model that loaded).
    MissingTensor {
        /// The tensor's name (`docs/NETWORK.md`).
        name: &'static str,
    },
}

impl core::fmt::Display for ExportError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ExportError::Load(e) => write!(f, "cannot load the model: {e}"),
            ExportError::MissingTensor { name } => {
                write!(f, "the model has no tensor `{name}`")
            }
        }
    }
}

impl std::error::Error for ExportError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ExportError::Load(e) => Some(e),
            ExportError::MissingTensor { .. } => None,
        }
    }
}

impl From<LoadError> for ExportError {
    fn from(e: LoadError) -> Self {
        ExportError::Load(e)
    }
}

/// The ONNX model (`ModelProto` bytes) of a loaded policy, with either attention.
///
/// Metadata (`metadata_props`): `feature_spec_version` and `action_set_version`, then, for a
/// per-kind model only, `attention` = `per-kind`. A model without the `attention` entry has
/// shared attention: leaving it out keeps shared exports byte-identical to those written
/// before per-kind export existed, as `.dsr` format version 1 does (`docs/FORMAT.md`).
pub fn export(model: &Model<'_>) -> Result<Vec<u8>, ExportError> {
    let graph = graph::graph(model)?;
    let opset = Msg::default().string(1, "").int(2, OPSET_VERSION);
    let meta = |k: &str, v: &str| Msg::default().string(1, k).string(2, v);
    let arch = model.architecture();
    let attention = arch.attention();
    let mlp: Vec<String> = arch.mlp_hidden.iter().map(u16::to_string).collect();
    // Shared models keep the description they always had.
    let attention_note = match attention {
        Attention::Shared => String::new(),
        Attention::PerKind => format!("{} attention, ", attention.name()),
    };
    let mut m = Msg::default()
        .int(1, IR_VERSION) // ir_version
        .string(2, "dsrnet") // producer_name
        .string(3, env!("CARGO_PKG_VERSION")) // producer_version
        .string(
            6,
            &format!(
                "DSRNet UAV collision-avoidance policy: d_model {}, {} heads, {attention_note}MLP {}, {} parameters",
                arch.d_model,
                arch.n_heads,
                mlp.join(", "),
                model.param_count()
            ),
        ) // doc_string
        .msg(7, &graph) // graph
        .msg(8, &opset) // opset_import
        .msg(14, &meta("feature_spec_version", &FEATURE_SPEC_VERSION.to_string()))
        .msg(14, &meta("action_set_version", &arch.action_set().to_string()));
    if attention != Attention::Shared {
        m = m.msg(14, &meta("attention", attention.name()));
    }
    Ok(m.0)
}

/// Validates `.dsr` bytes with the runtime and exports them ([`export`]).
pub fn export_dsr(dsr: &[u8]) -> Result<Vec<u8>, ExportError> {
    let model = Model::from_bytes_owned(dsr)?;
    export(&model)
}
