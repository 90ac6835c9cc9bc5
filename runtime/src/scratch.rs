//! Working memory of one forward pass: fixed capacity, no heap, reusable across calls.

use crate::arch::{MAX_D_MODEL, MAX_HEADS, MAX_HIDDEN, MAX_TOKENS};
use crate::featurize::{Features, D_ENT, D_OWN, MAX_ENTITIES};
use crate::observation::EntityKind;

/// Intermediate buffers of the forward pass, sized for the largest supported model.
#[derive(Clone, Debug)]
pub(crate) struct Buffers {
    /// Tokens `[e_0; e_1 .. e_n]`, row-major with stride `d_model`.
    pub tokens: [f32; MAX_TOKENS * MAX_D_MODEL],
    /// Attention query `q`.
    pub query: [f32; MAX_D_MODEL],
    /// Reassociated keys `r_h = W_{k,h}ᵀ q_h`, one row of `d_model` per head.
    pub keys: [f32; MAX_HEADS * MAX_D_MODEL],
    /// Scores, then attention weights, one row of `n + 1` per head.
    pub scores: [f32; MAX_HEADS * MAX_TOKENS],
    /// Pooled tokens `p_h`, one row of `d_model` per head.
    pub pooled: [f32; MAX_HEADS * MAX_D_MODEL],
    /// Concatenated head outputs `o_h`.
    pub heads: [f32; MAX_D_MODEL],
    /// MLP input `z = [e_0; c]`.
    pub z: [f32; 2 * MAX_D_MODEL],
    /// MLP activations, ping-ponged between layers.
    pub hidden: [[f32; MAX_HIDDEN]; 2],
}

/// Working memory for [`crate::Model::decide`]: features plus forward-pass buffers.
///
/// About 23 KiB, no heap; `const`, so it can live in a `static` on a microcontroller. One
/// `Scratch` serves any model and any number of calls (contents are overwritten each call).
#[derive(Clone, Debug)]
pub struct Scratch {
    pub(crate) features: Features,
    pub(crate) buffers: Buffers,
}

impl Scratch {
    /// Zeroed working memory.
    pub const fn new() -> Self {
        Scratch {
            features: Features {
                own: [0.0; D_OWN],
                entities: [[0.0; D_ENT]; MAX_ENTITIES],
                kinds: [EntityKind::Uav; MAX_ENTITIES],
                n_entities: 0,
            },
            buffers: Buffers {
                tokens: [0.0; MAX_TOKENS * MAX_D_MODEL],
                query: [0.0; MAX_D_MODEL],
                keys: [0.0; MAX_HEADS * MAX_D_MODEL],
                scores: [0.0; MAX_HEADS * MAX_TOKENS],
                pooled: [0.0; MAX_HEADS * MAX_D_MODEL],
                heads: [0.0; MAX_D_MODEL],
                z: [0.0; 2 * MAX_D_MODEL],
                hidden: [[0.0; MAX_HIDDEN]; 2],
            },
        }
    }

    /// The features of the last [`crate::Model::decide`] call (unspecified after a fallback).
    pub fn features(&self) -> &Features {
        &self.features
    }
}

impl Default for Scratch {
    fn default() -> Self {
        Self::new()
    }
}
