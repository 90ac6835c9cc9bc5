//! `dsrnet-runtime`: run a DSRNet collision-avoidance policy on a UAV.
//!
//! `no_std`, no allocator, no `unsafe`. The observation types, the featurizer and the action
//! mapping here are the single definition shared by the simulator, the trainer and the UAV,
//! so what is trained is exactly what flies.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod action;
pub mod featurize;
pub mod frame;
pub mod observation;

pub use action::{Action, ALL_ACTIONS, N_ACTIONS};
pub use featurize::{featurize, FallbackReason, Features, D_ENT, D_OWN, MAX_ENTITIES};
pub use frame::GoalFrame;
pub use observation::{Entity, EntityKind, Observation, OwnState};
