//! Neural-network layers with hand-written backward, the DSRNet agent and the QMIX mixer.
//!
//! Every layer owns row-major `Vec<f32>` weights (`W[out][in]`, so they map 1:1 onto the
//! runtime's tensor table), runs `forward(&self, x) -> (y, Cache)` and
//! `backward(&self, &Cache, dy, &mut Grads) -> dx`, where backward *adds* into the parameter
//! gradients. Gradients are the model's own type ([`ParametersExt::zeros_like`]).
//!
//! Buffers are explicit, and one suffix says so: `forward`, `q_values` and `backward`
//! allocate what they need and return it; their `_into` twins ([`DsrNet::forward_into`],
//! [`DsrNet::q_values_into`], [`DsrNet::backward_into`], [`AttentionPool::forward_into`],
//! [`Mlp::forward_into`], [`Linear::forward_into`], [`Linear::forward_relu_into`],
//! [`KindEmbedding::forward_scatter_into`], [`Linear::backward_input_into`], …) write into
//! buffers or views the caller owns and keeps from call to call (a learner's
//! [`DsrCache`]s and [`DsrScratch`]), so a training step allocates nothing once they have
//! grown to the batch. Nothing is cached behind the caller's back. How a batch is split
//! across threads is the `shard` module's business.

pub mod activation;
pub mod attention;
pub mod batch;
pub mod dsrnet;
pub mod embedding;
pub mod export;
pub mod kernels;
pub mod linear;
pub mod mixer;
pub mod mlp;
pub mod params;
pub(crate) mod shard;

#[cfg(test)]
mod chain_tests;
#[cfg(test)]
pub(crate) mod gradcheck;

pub use attention::{AttentionCache, AttentionPool, AttentionScratch};
pub use batch::{AgentBatch, TooManyEntities};
pub use dsrnet::{ConfigError, DsrCache, DsrNet, DsrNetConfig, DsrScratch};
pub use embedding::{EmbeddingCache, KindEmbedding, KIND_NAMES};
pub use export::ImportError;
pub use linear::{Linear, LinearCache};
pub use mixer::{Mixer, MixerBatch, MixerCache, MixerConfig, MixerPooling};
pub use mlp::{Mlp, MlpCache, MlpScratch};
pub use params::{ParamError, Parameters, ParametersExt};
