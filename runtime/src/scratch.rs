//! Working memory of one forward pass: fixed capacity, no heap, reusable across calls.
//!
//! The capacity is two const parameters, the largest `d_model` (`D`) and MLP width (`H`) the
//! buffers hold, so a flight controller running only a small student pays for a small
//! [`Scratch`] (see [`StudentScratch`]). The buffers are nested arrays (`[[f32; D]; N]`):
//! stable Rust cannot size an array `[f32; N * D]` from a generic `D`; the forward pass reads
//! them flattened, with stride `d_model <= D`.

use crate::arch::{MAX_D_MODEL, MAX_HEADS, MAX_HIDDEN, MAX_TOKENS};
use crate::featurize::{Features, D_ENT, D_OWN, MAX_ENTITIES};
use crate::observation::EntityKind;

/// A buffer that starts on a 16-byte boundary on hosts, so that the kernels' vector loads of
/// it are aligned and fold into the arithmetic (SSE2 `mulps` takes only aligned memory
/// operands); the rows the forward pass reads (strides of `d_model`, a multiple of 4 for the
/// reference shapes) then stay aligned too. Bare-metal targets have no vector unit and keep
/// the plain layout, so their RAM figures do not change.
#[derive(Clone, Debug)]
#[cfg_attr(not(target_os = "none"), repr(align(16)))]
pub(crate) struct Aligned<T>(pub T);

/// Intermediate buffers of the forward pass, for models up to `d_model = D`, MLP width `H`.
#[derive(Clone, Debug)]
pub(crate) struct Buffers<const D: usize, const H: usize> {
    /// Tokens `[e_0; e_1 .. e_n]`; flattened, row-major with stride `d_model`.
    pub tokens: Aligned<[[f32; D]; MAX_TOKENS]>,
    /// Attention query `q`.
    pub query: Aligned<[f32; D]>,
    /// Reassociated keys `r_h = W_{k,h}ᵀ q_h`; flattened, one row of `d_model` per head.
    pub keys: Aligned<[[f32; D]; MAX_HEADS]>,
    /// Scores, then attention weights, one row of `n + 1` per head.
    pub scores: [f32; MAX_HEADS * MAX_TOKENS],
    /// Pooled tokens `p_h`; flattened, one row of `d_model` per head.
    pub pooled: Aligned<[[f32; D]; MAX_HEADS]>,
    /// Concatenated head outputs `o_h`.
    pub heads: Aligned<[f32; D]>,
    /// MLP input `z = [e_0; c]`; flattened, `2 d_model` values.
    pub z: Aligned<[[f32; D]; 2]>,
    /// MLP activations, ping-ponged between layers.
    pub hidden: Aligned<[[f32; H]; 2]>,
}

/// Working memory for [`crate::Model::decide`]: features plus forward-pass buffers for models
/// with `d_model <= D` and every MLP width `<= H`.
///
/// The default capacity serves any model the format accepts (about 23 KiB);
/// [`StudentScratch`] serves the reference student (about 3.5 KiB). No heap; `const`, so it
/// can live in a `static` on a microcontroller. One `Scratch` serves any model that fits
/// ([`crate::Model::fits_scratch`]) and any number of calls (contents are overwritten each
/// call); a model that does not fit decides [`crate::Action::Hover`] with
/// [`crate::FallbackReason::ScratchTooSmall`].
#[derive(Clone, Debug)]
pub struct Scratch<const D: usize = MAX_D_MODEL, const H: usize = MAX_HIDDEN> {
    pub(crate) features: Features,
    pub(crate) buffers: Buffers<D, H>,
}

/// Working memory sized for the reference student (`d_model` 16, MLP 32, 32; see
/// [`crate::Architecture::student`]).
pub type StudentScratch = Scratch<16, 32>;

impl<const D: usize, const H: usize> Scratch<D, H> {
    /// Largest `d_model` this scratch holds.
    pub const D_MODEL_CAPACITY: usize = D;
    /// Largest MLP hidden width this scratch holds.
    pub const HIDDEN_CAPACITY: usize = H;

    /// Zeroed working memory of this capacity (`StudentScratch::zeroed()`).
    pub const fn zeroed() -> Self {
        Scratch {
            features: Features {
                own: [0.0; D_OWN],
                entities: [[0.0; D_ENT]; MAX_ENTITIES],
                kinds: [EntityKind::Uav; MAX_ENTITIES],
                n_entities: 0,
            },
            buffers: Buffers {
                tokens: Aligned([[0.0; D]; MAX_TOKENS]),
                query: Aligned([0.0; D]),
                keys: Aligned([[0.0; D]; MAX_HEADS]),
                scores: [0.0; MAX_HEADS * MAX_TOKENS],
                pooled: Aligned([[0.0; D]; MAX_HEADS]),
                heads: Aligned([0.0; D]),
                z: Aligned([[0.0; D]; 2]),
                hidden: Aligned([[0.0; H]; 2]),
            },
        }
    }

    /// The features of the last [`crate::Model::decide`] call (unspecified after a fallback).
    pub fn features(&self) -> &Features {
        &self.features
    }
}

impl Scratch {
    /// Zeroed working memory of the default capacity (any model the format accepts).
    ///
    /// Only on the default capacity so that `Scratch::new()` needs no type annotation; use
    /// [`Scratch::zeroed`] for another one.
    pub const fn new() -> Self {
        Self::zeroed()
    }
}

impl<const D: usize, const H: usize> Default for Scratch<D, H> {
    fn default() -> Self {
        Self::zeroed()
    }
}
