//! DsrNet ⇄ `.dsr`: export through the runtime's writer, import from a loaded runtime model.
//!
//! The tensor names and layouts of [`DsrNet`]'s [`Parameters`] are exactly the runtime's
//! tensor table (docs/NETWORK.md), so export is a straight hand-over and the exported model
//! computes the same Q-values as [`DsrNet::forward`] (checked in `tests/nn_parity.rs`).

use dsrnet_runtime::{write_model, Architecture, LoadError, Model, WriteError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::dsrnet::{ConfigError, DsrNet, DsrNetConfig};
use super::params::{Parameters, ParametersExt};

/// Why a runtime model could not be turned into a [`DsrNet`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ImportError {
    /// The model's architecture is not a valid trainer configuration.
    Config(ConfigError),
    /// The model lacks a tensor the network needs, or has it with another size.
    Tensor {
        /// Tensor name.
        name: String,
        /// Values the network needs.
        expected: usize,
        /// Values in the model (0 when missing).
        found: usize,
    },
}

impl core::fmt::Display for ImportError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ImportError::Config(e) => write!(f, "model architecture: {e}"),
            ImportError::Tensor {
                name,
                expected,
                found,
            } => {
                write!(
                    f,
                    "tensor `{name}`: expected {expected} values, found {found}"
                )
            }
        }
    }
}

impl std::error::Error for ImportError {}

fn to_u16(x: usize) -> u16 {
    // Anything beyond u16 is beyond the runtime's capacities; saturate so validation reports it.
    u16::try_from(x).unwrap_or(u16::MAX)
}

impl DsrNetConfig {
    /// The runtime architecture of this configuration (fails beyond the runtime's capacities).
    pub fn architecture(&self) -> Result<Architecture, LoadError> {
        let hidden: Vec<u16> = self.mlp_hidden.iter().map(|&h| to_u16(h)).collect();
        Architecture::new(to_u16(self.d_model), to_u16(self.n_heads), &hidden).map(|a| {
            a.with_attention(self.attention)
                .with_action_set(self.action_set)
        })
    }

    /// The configuration of a runtime architecture.
    pub fn from_architecture(arch: &Architecture) -> Self {
        DsrNetConfig {
            d_model: arch.d_model.into(),
            n_heads: arch.n_heads.into(),
            mlp_hidden: arch.mlp_hidden.iter().map(|&h| h.into()).collect(),
            attention: arch.attention(),
            action_set: arch.action_set(),
        }
    }
}

impl DsrNet {
    /// The weights as a validated `.dsr` file for the runtime.
    pub fn export_dsr(&self) -> Result<Vec<u8>, WriteError> {
        let arch = self
            .config()
            .architecture()
            .map_err(WriteError::InvalidArchitecture)?;
        let tensors = self.named_tensors();
        let refs: Vec<(&str, &[f32])> = tensors
            .iter()
            .map(|(n, v)| (n.as_str(), v.as_slice()))
            .collect();
        write_model(&arch, &refs)
    }

    /// A network holding a loaded runtime model's weights (to fine-tune or distill from it).
    pub fn from_model(model: &Model<'_>) -> Result<Self, ImportError> {
        let cfg = DsrNetConfig::from_architecture(model.architecture());
        // The seed is irrelevant: every value is overwritten below.
        let mut net =
            DsrNet::init(&cfg, &mut ChaCha8Rng::seed_from_u64(0)).map_err(ImportError::Config)?;
        let mut missing = None;
        net.visit_mut(&mut |name, v| match model.tensor(name) {
            Some(src) if src.len() == v.len() => v.copy_from_slice(src),
            other => {
                missing.get_or_insert(ImportError::Tensor {
                    name: name.to_owned(),
                    expected: v.len(),
                    found: other.map_or(0, <[f32]>::len),
                });
            }
        });
        match missing {
            Some(e) => Err(e),
            None => Ok(net),
        }
    }
}
