//! `dsrnet-sim`: the `pathway-v1` UAV swarm world, its metrics, and the straight-line and
//! ORCA baselines.
//!
//! # The world
//! A corridor x ∈ [0, 40] m, y ∈ [−6, 6] m, z ∈ [0, 6] m whose walls, floor and ceiling are
//! obstacles; UAVs start at both ends (even indices west, odd east) and fly to a goal at the
//! opposite end, past 12 pillars and 6 bouncing balls. All parameters live in
//! [`ScenarioConfig`]; [`ScenarioConfig::pathway_v1`] is the frozen benchmark.
//!
//! Each step (dt = 0.1 s): every flying UAV's velocity moves toward its command by at most
//! `max_accel · dt` and is capped at `max_speed`; it then moves in a straight line at that
//! velocity. Collisions are checked over the swept motion of the step (closest approach of
//! two linearly moving centres), so a pass-through between two samples is caught; a UAV that
//! collides or arrives leaves the world. The episode ends when no UAV is flying or after 400
//! steps.
//!
//! Sensing (5 m): up to 8 nearest UAVs and 8 nearest obstacles (balls; pillars as their
//! nearest surface point, radius 0); walls, floor and ceiling through the own state's
//! clearances.
//!
//! A step costs about the same per UAV at any swarm size: every per-step pass goes through a
//! broad phase (a 3-D grid of the UAVs sized to the swarm, the obstacles sorted by x), each UAV
//! gathers once per step only the UAVs as near as its sensed ones were last step (plus what a
//! step can change), and the collision checks and sensing share that list. The brute-force
//! references (`Env::sensed_entities_brute_force`, and inside the crate the collision checks)
//! are tested against the fast paths on random worlds, and whole episodes are pinned
//! bit-for-bit to the recorded ones (`tests/golden_episodes.rs`).
//!
//! Episode generation is seeded (`ChaCha8Rng::seed_from_u64(seed)`) rejection sampling with
//! bounded retries; when a crowded start zone (128+ UAVs) cannot keep the 1.0 m spacing, the
//! spacing is relaxed and, last, a lattice is used — see [`GenerationInfo`].
//!
//! # Example
//! ```
//! use dsrnet_sim::baselines::Straight;
//! use dsrnet_sim::{evaluate, ScenarioConfig};
//! let m = evaluate(&mut Straight, &ScenarioConfig::pathway_v1(), 4, 3).unwrap();
//! assert_eq!(m.episodes, 3);
//! println!("success {:.2} [{:.2}, {:.2}]", m.success.value, m.success.low, m.success.high);
//! ```
//!
//! # Interfaces
//! - [`Env`]: PyMARL-style `new` / `reset(seed)` / `observation(i)` / `global_state(i)` /
//!   `step(&[Action])` / `step_velocities(&[[f32; 3]])`. Observations are the runtime's raw
//!   [`dsrnet_runtime::Observation`] and discrete actions go through
//!   [`dsrnet_runtime::Action::velocity_command`], so the sim flies what the UAV flies.
//! - [`Controller`]: anything that turns the env's observations into velocity commands;
//!   [`DiscreteController`] adapts a per-UAV discrete policy.
//! - [`evaluate`] → [`Metrics`]: the benchmark metrics with Wilson 95 % intervals.
//! - [`baselines`]: `straight` and `orca`.
//! - [`Preset`]: the named scenarios, the one name → config mapping: `pathway-v1` and the
//!   robustness presets beside it (`pathway-v1-noise`, `-latency`, `-intruders`, `-dense`;
//!   [`Robustness`]), whose sensing faults corrupt what [`Env::observation`] delivers to
//!   every controller; their draws come from streams of their own ([`EpisodeStream`]).
//! - [`render`]: trajectory recording, JSON export and SVG pictures.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod baselines;
mod collide;
mod config;
mod controller;
mod crashes;
mod env;
mod error;
mod faults;
mod geometry;
mod grid;
mod intruders;
mod metrics;
mod presets;
pub mod render;
mod sensing;
mod streams;
mod view;
mod world;

#[cfg(test)]
mod equivalence;
#[cfg(test)]
mod tests;

pub use config::{RewardConfig, Robustness, ScenarioConfig, MAX_LATENCY_STEPS, MAX_NOISE_SIGMA};
pub use controller::{Controller, DiscreteController, DiscretePolicy};
pub use crashes::{evaluate_seeds_with_crashes, CrashKind, CrashTally, EARLY_STEPS};
pub use env::{Env, StepOutcome, UavEvent, UavRecord, UavStatus, GLOBAL_STATE_DIM, MAX_UAVS};
pub use error::SimError;
pub use metrics::{
    evaluate, evaluate_seeds, run_episode, wilson_interval, EpisodeStats, Metrics,
    MetricsAccumulator, Proportion, UavOutcome,
};
pub use presets::Preset;
pub use streams::{chacha_stream, episode_rng, EpisodeStream};
pub use world::{Ball, GenerationInfo};
