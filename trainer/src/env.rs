//! The env interface: which `dsrnet_sim` world a [`Scenario`] is.

use dsrnet_sim::{Env, ScenarioConfig, SimError};

use crate::config::{Scenario, TrainConfig};

/// The sim's scenario for `scenario`, with the episode step limit `max_steps`.
pub fn scenario_config(scenario: Scenario, max_steps: u32) -> ScenarioConfig {
    let mut cfg = scenario.preset().config();
    cfg.max_steps = max_steps;
    cfg
}

/// A fresh env for `cfg` (scenario, UAV count, step limit).
pub fn make_env(cfg: &TrainConfig) -> Result<Env, SimError> {
    make_env_at(cfg, cfg.n_uavs)
}

/// A fresh env for `cfg`'s scenario and step limit at `n_uavs` UAVs (one of a run's
/// `n_uavs_choices`).
pub fn make_env_at(cfg: &TrainConfig, n_uavs: usize) -> Result<Env, SimError> {
    Env::new(training_scenario_config(cfg), n_uavs)
}

/// The world a run trains in: its scenario and step limit, with the run's reward shaping.
pub fn training_scenario_config(cfg: &TrainConfig) -> ScenarioConfig {
    let mut world = scenario_config(cfg.scenario, cfg.max_episode_steps);
    if let Some(o) = cfg.obstacle_proximity {
        world.reward.obstacle_proximity_penalty = o.penalty;
        world.reward.obstacle_proximity_range_m = o.range_m;
    }
    world
}

/// First seed of the validation worlds that in-training greedy evaluation uses: below every
/// training seed and far above the benchmark's evaluation seeds `0..N_episodes`, so choosing
/// the best snapshot on them never looks at the worlds the final numbers are measured on.
pub const FIRST_VALIDATION_SEED: u64 = 900_000;

/// Seed of training episode number `episode` of run `run_seed`: always ≥ 1,000,000 so
/// training never sees an evaluation world, and spread per run seed so different seeds see
/// different worlds.
pub fn training_episode_seed(run_seed: u64, episode: u64) -> u64 {
    const FIRST_TRAINING_SEED: u64 = 1_000_000;
    // The top 44 bits of a multiplicative hash: < 2^44, so adding the episode never overflows.
    let offset = run_seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 20;
    FIRST_TRAINING_SEED + offset + episode
}
