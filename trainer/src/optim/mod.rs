//! First-order optimizers over flat parameter slices, with PyTorch's update rules, and
//! global-norm gradient clipping.
//!
//! The learner flattens every trainable tensor (agent network, then mixer) into one
//! `&mut [f32]` with a matching gradient slice, so an optimizer is just per-element state;
//! that state is a plain [`OptimizerState`] value the checkpoint stores.

mod adam;
mod clip;
mod rmsprop;

pub use adam::{Adam, AdamConfig};
pub use clip::clip_grad_norm;
pub use rmsprop::{RmsProp, RmsPropConfig};

use serde::{Deserialize, Serialize};

/// Which optimizer the learner uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum OptimizerKind {
    /// RMSprop as in PyMARL (α 0.99, ε 1e-5).
    #[default]
    RmsProp,
    /// Adam (β 0.9, 0.999, ε 1e-8).
    Adam,
}

/// An optimizer of either kind, with its state.
#[derive(Clone, Debug, PartialEq)]
pub enum Optimizer {
    /// RMSprop.
    RmsProp(RmsProp),
    /// Adam.
    Adam(Adam),
}

impl Optimizer {
    /// A fresh optimizer of `kind` with learning rate `lr` for `n_params` parameters.
    pub fn new(kind: OptimizerKind, lr: f32, n_params: usize) -> Self {
        match kind {
            OptimizerKind::RmsProp => Optimizer::RmsProp(RmsProp::new(
                RmsPropConfig {
                    lr,
                    ..RmsPropConfig::default()
                },
                n_params,
            )),
            OptimizerKind::Adam => Optimizer::Adam(Adam::new(
                AdamConfig {
                    lr,
                    ..AdamConfig::default()
                },
                n_params,
            )),
        }
    }

    /// One update: `params -= step(grads)`.
    ///
    /// # Panics
    /// When `params`, `grads` and the state differ in length (a programming error).
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        match self {
            Optimizer::RmsProp(o) => o.step(params, grads),
            Optimizer::Adam(o) => o.step(params, grads),
        }
    }

    /// Sets the learning rate of the next steps (a schedule's current value).
    pub fn set_lr(&mut self, lr: f32) {
        match self {
            Optimizer::RmsProp(o) => o.config.lr = lr,
            Optimizer::Adam(o) => o.config.lr = lr,
        }
    }

    /// The state as a serialisable value.
    pub fn state(&self) -> OptimizerState {
        match self {
            Optimizer::RmsProp(o) => OptimizerState {
                kind: OptimizerKind::RmsProp,
                lr: o.config.lr,
                n_steps: o.n_steps,
                slots: vec![o.square_avg.clone()],
            },
            Optimizer::Adam(o) => OptimizerState {
                kind: OptimizerKind::Adam,
                lr: o.config.lr,
                n_steps: o.n_steps,
                slots: vec![o.exp_avg.clone(), o.exp_avg_sq.clone()],
            },
        }
    }

    /// Rebuilds an optimizer from a stored state; `None` when the slots do not fit the kind
    /// or `n_params`.
    pub fn from_state(state: &OptimizerState, n_params: usize) -> Option<Self> {
        if state.slots.iter().any(|s| s.len() != n_params) {
            return None;
        }
        match (state.kind, state.slots.as_slice()) {
            (OptimizerKind::RmsProp, [sq]) => {
                let mut o = RmsProp::new(
                    RmsPropConfig {
                        lr: state.lr,
                        ..RmsPropConfig::default()
                    },
                    n_params,
                );
                o.square_avg.copy_from_slice(sq);
                o.n_steps = state.n_steps;
                Some(Optimizer::RmsProp(o))
            }
            (OptimizerKind::Adam, [m, v]) => {
                let mut o = Adam::new(
                    AdamConfig {
                        lr: state.lr,
                        ..AdamConfig::default()
                    },
                    n_params,
                );
                o.exp_avg.copy_from_slice(m);
                o.exp_avg_sq.copy_from_slice(v);
                o.n_steps = state.n_steps;
                Some(Optimizer::Adam(o))
            }
            _ => None,
        }
    }
}

/// An optimizer's complete state: kind, learning rate, step count and per-parameter slots
/// (RMSprop: square average; Adam: first and second moments).
#[derive(Clone, Debug, PartialEq)]
pub struct OptimizerState {
    /// Which optimizer.
    pub kind: OptimizerKind,
    /// Learning rate.
    pub lr: f32,
    /// Updates taken so far.
    pub n_steps: u64,
    /// Per-parameter state vectors.
    pub slots: Vec<Vec<f32>>,
}
