//! `dsrnet-runtime`: run a DSRNet collision-avoidance policy on a UAV.
//!
//! `no_std`, no allocator, no `unsafe`. The observation types, the featurizer and the action
//! mapping here are the single definition shared by the simulator, the trainer and the UAV,
//! so what is trained is exactly what flies.
//!
//! A policy is a `.dsr` file ([`format`]): validated once by [`Model::from_bytes`], after
//! which [`Model::decide`] turns an [`Observation`] into an [`Action`] without failing,
//! allocating or panicking. The network is defined in `docs/NETWORK.md`; [`reference`](mod@reference) holds
//! the textbook version of it that the fast path is tested against.
//!
//! A model chooses from one [`ActionSet`], recorded in its file: [`ActionSet::V1`] (9
//! actions: [`Action::Hover`] and eight directions at full speed, every shipped model) or
//! [`ActionSet::V2`] (17: those, then the same eight at half speed). Both load and decide
//! alike; [`Decision::q_values`] is the model's Q-values, in [`ActionSet::actions`] order, and
//! [`Action::velocity_command`] the one mapping from an action to what is flown.
//!
//! # Example
//!
//! ```
//! # #[cfg(feature = "alloc")] {
//! use dsrnet_runtime::{random_model_bytes, Architecture, Entity, EntityKind, Model,
//!     Observation, OwnState, Scratch};
//!
//! // A seeded random student; a real one comes from the trainer's export.
//! let bytes = random_model_bytes(&Architecture::student(), 7).unwrap();
//! let model = Model::from_bytes_owned(&bytes).unwrap();
//! let mut scratch = Scratch::new();
//!
//! let own = OwnState {
//!     vel_mps: [1.0, 0.0, 0.0],
//!     goal_rel_m: [20.0, 0.0, 0.5],
//!     wall_clearance_m: [3.0, 37.0, 6.0, 6.0, 2.0, 4.0],
//!     radius_m: 0.2,
//! };
//! let neighbour = Entity {
//!     kind: EntityKind::Uav,
//!     rel_pos_m: [2.0, 0.3, 0.0],
//!     rel_vel_mps: [-2.0, 0.0, 0.0],
//!     radius_m: 0.2,
//! };
//! let decision = model.decide(&Observation { own, entities: &[neighbour] }, &mut scratch);
//! assert!(decision.fallback.is_none());
//! let velocity_mps = decision.action.velocity_command(&own, 2.0);
//! assert!(velocity_mps.iter().all(|v| v.is_finite()));
//! # }
//! ```
//!
//! On a microcontroller the file sits in flash, 4-byte aligned, and the weights are read in
//! place: `Model::from_bytes(&MODEL)` with `static MODEL: Aligned<[u8; N]>` (any wrapper with
//! `#[repr(align(4))]`), and a `static mut`-free `Scratch` owned by the control task.
//!
//! # Features
//!
//! - *(none, default)*: everything above, for bare-metal targets: no std, no allocator.
//! - `alloc`: the writer ([`write_model`], [`random_model_bytes`]) and
//!   `Model::from_bytes_owned`.
//! - `std`: implies `alloc`; `LoadError → std::io::Error`. The error types implement
//!   `core::error::Error` (which is `std::error::Error`) in every build.
//! - `faer`: implies `alloc`; the [`kernels::Faer`] backend for companion computers.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;
#[cfg(all(feature = "std", not(test)))]
extern crate std;

pub mod action;
pub mod arch;
pub mod featurize;
pub mod format;
mod forward;
pub mod frame;
pub mod guard;
pub mod kernels;
mod model;
pub mod observation;
pub mod reference;
#[cfg(feature = "alloc")]
pub mod scenes;
mod scratch;
mod softmax;
pub mod splitmix;

pub use action::{Action, ActionSet, UnknownActionSet, MAX_ACTIONS};
pub use arch::{
    Architecture, Attention, ExpectedTensor, Shape, MAX_D_MODEL, MAX_HEADS, MAX_HIDDEN,
    MAX_MLP_LAYERS,
};
pub use featurize::{
    featurize, FallbackReason, Features, D_ENT, D_OWN, FEATURE_SPEC_VERSION, MAX_ENTITIES,
};
#[cfg(feature = "alloc")]
pub use format::{random_model_bytes, random_tensors, write_model, WriteError};
pub use format::{LoadError, ModelSpec, TensorEntry};
pub use frame::GoalFrame;
pub use guard::{BoundaryGuard, Guarded, InvalidGuard};
pub use model::{Decision, Model};
pub use observation::{Entity, EntityKind, Observation, OwnState};
pub use scratch::{Scratch, StudentScratch};
pub use splitmix::SplitMix64;
