//! Periodic greedy evaluation on the validation seeds
//! `FIRST_VALIDATION_SEED..FIRST_VALIDATION_SEED + E`, with the sim's metrics. The benchmark's
//! own evaluation seeds (`0..N`) are left for `dsrnet eval` on the finished model.
//!
//! A run over several swarm sizes (`n_uavs_choices`) is validated at every size on the same
//! seeds; [`Validation`] keeps the per-size metrics and the one figure the best snapshot is
//! chosen on, the unweighted mean of the per-size success.

use dsrnet_sim::{Metrics, MetricsAccumulator, SimError};

use crate::config::TrainConfig;
use crate::controller::GreedyController;
use crate::env::{scenario_config, FIRST_VALIDATION_SEED};
use crate::nn::shard::join;
use crate::nn::DsrNet;

/// Greedy metrics of `net` on `cfg`'s scenario and swarm size over `episodes` validation seeds.
pub fn evaluate_greedy(
    net: &DsrNet,
    cfg: &TrainConfig,
    episodes: u64,
) -> Result<Metrics, SimError> {
    evaluate_greedy_at(net, cfg, cfg.n_uavs, episodes)
}

/// Greedy metrics of `net` on `cfg`'s scenario at `n_uavs` UAVs over `episodes` validation
/// seeds.
pub fn evaluate_greedy_at(
    net: &DsrNet,
    cfg: &TrainConfig,
    n_uavs: usize,
    episodes: u64,
) -> Result<Metrics, SimError> {
    let scenario = scenario_config(cfg.scenario, cfg.max_episode_steps);
    // The seeds' two halves fly on two threads (each episode depends only on its seed); the
    // metrics then take the episodes in seed order, so they are what one thread computes.
    let seeds = FIRST_VALIDATION_SEED..FIRST_VALIDATION_SEED + episodes;
    let mid = seeds.start + episodes / 2;
    let fly = |seeds: std::ops::Range<u64>| {
        let mut stats = Vec::with_capacity((seeds.end - seeds.start) as usize);
        dsrnet_sim::evaluate_seeds(
            &mut GreedyController::new(net),
            &scenario,
            n_uavs,
            seeds,
            |ep| stats.push(ep.clone()),
        )
        .map(|_| stats)
    };
    let (first, second) = join(|| fly(seeds.start..mid), || fly(mid..seeds.end));
    let mut acc = MetricsAccumulator::new(n_uavs);
    for ep in first?.iter().chain(&second?) {
        acc.add(ep);
    }
    Ok(acc.finish())
}

/// One in-training validation: the greedy metrics at each of a run's swarm sizes.
#[derive(Clone, Debug)]
pub struct Validation {
    /// `(n_uavs, metrics)` per size, in config order.
    pub per_size: Vec<(usize, Metrics)>,
}

impl Validation {
    /// Evaluates `net` at every size of `sizes`, `episodes` validation seeds each.
    pub fn run(
        net: &DsrNet,
        cfg: &TrainConfig,
        sizes: &[usize],
        episodes: u64,
    ) -> Result<Self, SimError> {
        let per_size = sizes
            .iter()
            .map(|&n| Ok((n, evaluate_greedy_at(net, cfg, n, episodes)?)))
            .collect::<Result<_, SimError>>()?;
        Ok(Validation { per_size })
    }

    /// The mean over sizes of `figure` (the one size's figure in a single-size run).
    fn mean(&self, figure: impl Fn(&Metrics) -> f64) -> f64 {
        let sum: f64 = self.per_size.iter().map(|(_, m)| figure(m)).sum();
        sum / self.per_size.len().max(1) as f64
    }

    /// The selection figure: mean validation success over the sizes, each size counting
    /// once whatever its draw weight (a fixed rule, so the best snapshot is the one that
    /// flies best across the set, not best at the size drawn most).
    pub fn success(&self) -> f64 {
        self.mean(|m| m.success.value)
    }

    /// Mean of the per-size Wilson 95 % bounds `(low, high)`: the exact interval at one
    /// size; over several, a band at least as wide as the mean's own interval (the mean of
    /// independent errors is smaller than their sum over k).
    pub fn success_band(&self) -> (f64, f64) {
        (self.mean(|m| m.success.low), self.mean(|m| m.success.high))
    }

    /// The `eval/*` figures to log: at one size exactly [`eval_values`]; over several, the
    /// mean over sizes of each figure under the same names (what `eval.csv` holds), then each
    /// size's own as `eval/n{N}/…`.
    pub fn values(&self) -> Vec<(String, f64)> {
        if let [(_, m)] = self.per_size.as_slice() {
            return eval_values(m)
                .into_iter()
                .map(|(k, x)| (k.to_owned(), x))
                .collect();
        }
        let tables: Vec<Vec<(&str, f64)>> =
            self.per_size.iter().map(|(_, m)| eval_values(m)).collect();
        let k = tables.len() as f64;
        let mut out: Vec<(String, f64)> = (0..tables[0].len())
            .map(|j| {
                let key = tables[0][j].0.to_owned();
                (key, tables.iter().map(|t| t[j].1).sum::<f64>() / k)
            })
            .collect();
        for ((n, _), table) in self.per_size.iter().zip(&tables) {
            out.extend(table.iter().map(|(key, x)| {
                let name = key.strip_prefix("eval/").unwrap_or(key);
                (format!("eval/n{n}/{name}"), *x)
            }));
        }
        out
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::DsrNetConfig;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_two_threaded_validation_equals_one_thread_flying_the_seeds_in_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let net = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
        let cfg = TrainConfig {
            max_episode_steps: 60,
            ..TrainConfig::default()
        };
        let scenario = scenario_config(cfg.scenario, cfg.max_episode_steps);
        // An odd count: the halves differ in size.
        for episodes in [1, 5] {
            let one_thread = dsrnet_sim::evaluate_seeds(
                &mut GreedyController::new(&net),
                &scenario,
                3,
                FIRST_VALIDATION_SEED..FIRST_VALIDATION_SEED + episodes,
                |_| {},
            )
            .unwrap();
            assert_eq!(
                evaluate_greedy_at(&net, &cfg, 3, episodes).unwrap(),
                one_thread
            );
        }
    }
}
