//! Periodic greedy evaluation on the validation seeds
//! `FIRST_VALIDATION_SEED..FIRST_VALIDATION_SEED + E`, with the sim's metrics. The benchmark's
//! own evaluation seeds (`0..N`) are left for `dsrnet eval` on the finished model.

use dsrnet_sim::{Metrics, SimError};

use crate::config::TrainConfig;
use crate::controller::GreedyController;
use crate::env::{scenario_config, FIRST_VALIDATION_SEED};
use crate::nn::DsrNet;

/// Greedy metrics of `net` on `cfg`'s scenario and swarm size over `episodes` validation seeds.
pub fn evaluate_greedy(
    net: &DsrNet,
    cfg: &TrainConfig,
    episodes: u64,
) -> Result<Metrics, SimError> {
    let scenario = scenario_config(cfg.scenario, cfg.max_episode_steps);
    dsrnet_sim::evaluate_seeds(
        &mut GreedyController::new(net),
        &scenario,
        cfg.n_uavs,
        FIRST_VALIDATION_SEED..FIRST_VALIDATION_SEED + episodes,
        |_| {},
    )
}

/// The `eval/*` figures of `m` as namespaced metric pairs.
pub fn eval_values(m: &Metrics) -> Vec<(&'static str, f64)> {
    vec![
        ("eval/success", m.success.value),
        ("eval/success_lo", m.success.low),
        ("eval/success_hi", m.success.high),
        ("eval/uav_uav_safe", m.uav_uav_safe.value),
        ("eval/uav_obstacle_safe", m.uav_obstacle_safe.value),
        ("eval/episode_success", m.episode_success.value),
        ("eval/arrived", m.arrived.value),
        ("eval/timeout", m.timeout.value),
        ("eval/mean_min_separation_m", m.mean_min_separation_m),
    ]
}
