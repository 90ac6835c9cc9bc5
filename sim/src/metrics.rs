//! Benchmark metrics (`docs/WORLD.md`), per swarm size, each proportion with a Wilson 95 % interval.
//!
//! Per UAV: `uav_uav_safe` (no UAV–UAV collision), `uav_obstacle_safe` (no pillar, ball, wall,
//! floor or ceiling collision), `success` (arrived, hence no collision), `arrived`, `timeout`
//! (still flying at the step limit: a deadlock). Per episode: `episode_success` (every UAV
//! succeeded). Also the mean time to goal over arrived UAVs and the minimum UAV–UAV centre
//! separation (swept, capped at the sensing radius). Nothing here reads the reward.
//!
//! In a scenario with intruders (`pathway-v1-intruders`) the per-UAV metrics and
//! `episode_success` count only the UAVs under test; the separations stay over every pair.

use std::ops::Range;

use crate::config::ScenarioConfig;
use crate::controller::Controller;
use crate::env::{Env, UavStatus};
use crate::error::SimError;

/// z for a two-sided 95 % interval.
const Z_95: f64 = 1.959_963_984_540_054;

/// Wilson score interval `(low, high)` for `successes` out of `trials` at normal quantile `z`;
/// `(0, 1)` when there are no trials.
pub fn wilson_interval(successes: u64, trials: u64, z: f64) -> (f64, f64) {
    if trials == 0 {
        return (0.0, 1.0);
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// A share with its Wilson 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proportion {
    /// Count of successes.
    pub successes: u64,
    /// Count of trials.
    pub trials: u64,
    /// `successes / trials` (0 when there are no trials).
    pub value: f64,
    /// Lower end of the 95 % interval.
    pub low: f64,
    /// Upper end of the 95 % interval.
    pub high: f64,
}

impl Proportion {
    /// `successes` out of `trials`.
    pub fn new(successes: u64, trials: u64) -> Self {
        let (low, high) = wilson_interval(successes, trials, Z_95);
        let value = if trials > 0 {
            successes as f64 / trials as f64
        } else {
            0.0
        };
        Proportion {
            successes,
            trials,
            value,
            low,
            high,
        }
    }
}

/// How one UAV's episode ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UavOutcome {
    /// It collided with another UAV.
    pub uav_collision: bool,
    /// It collided with an obstacle or wall.
    pub obstacle_collision: bool,
    /// It reached its goal.
    pub arrived: bool,
    /// It was still flying when the episode hit the step limit.
    pub timed_out: bool,
    /// Time from the start to arrival, seconds (arrived UAVs only).
    pub time_to_goal_s: Option<f32>,
}

impl UavOutcome {
    /// How UAV `i`'s episode in `env` ended (or stands, while it is still running).
    pub fn from_env(env: &Env, i: usize) -> Self {
        let r = &env.records()[i];
        let arrived = r.status == UavStatus::Arrived;
        UavOutcome {
            uav_collision: r.uav_collision,
            obstacle_collision: r.obstacle_collision,
            arrived,
            timed_out: r.status == UavStatus::Flying && env.timed_out(),
            time_to_goal_s: match (arrived, r.left_at_step) {
                (true, Some(s)) => Some(s as f32 * env.config().dt_s),
                _ => None,
            },
        }
    }

    /// Arrived with no collision of either kind.
    pub fn success(&self) -> bool {
        self.arrived && !self.uav_collision && !self.obstacle_collision
    }
}

/// One finished episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeStats {
    /// Its seed.
    pub seed: u64,
    /// Steps it lasted.
    pub steps: u32,
    /// Per-UAV outcomes of the UAVs under test, in UAV order: every UAV, indexed by UAV,
    /// unless the scenario has intruders, which are left out.
    pub uavs: Vec<UavOutcome>,
    /// Smallest UAV–UAV centre distance (swept), capped at the sensing radius, metres; over
    /// every pair in the world, intruders included.
    pub min_separation_m: f32,
}

impl EpisodeStats {
    /// Reads the outcome of the episode `env` has finished (or is in), for the UAVs under
    /// test: the intruders, which no controller flies, are not counted.
    pub fn from_env(env: &Env) -> Self {
        let uavs = (0..env.n_uavs())
            .filter(|&i| !env.intruders()[i])
            .map(|i| UavOutcome::from_env(env, i))
            .collect();
        EpisodeStats {
            seed: env.seed(),
            steps: env.step_count(),
            uavs,
            min_separation_m: env.min_separation_m(),
        }
    }

    /// Every UAV succeeded.
    pub fn success(&self) -> bool {
        self.uavs.iter().all(UavOutcome::success)
    }
}

/// The benchmark metrics of one controller at one swarm size.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// Swarm size `N`.
    pub n_uavs: usize,
    /// Episodes evaluated.
    pub episodes: u64,
    /// Share of UAVs with no UAV–UAV collision.
    pub uav_uav_safe: Proportion,
    /// Share of UAVs with no obstacle or wall collision.
    pub uav_obstacle_safe: Proportion,
    /// Share of UAVs that arrived with no collision.
    pub success: Proportion,
    /// Share of episodes in which every UAV succeeded.
    pub episode_success: Proportion,
    /// Share of UAVs that arrived.
    pub arrived: Proportion,
    /// Share of UAVs still flying at the step limit.
    pub timeout: Proportion,
    /// Mean time to goal over arrived UAVs, seconds (`None` when none arrived).
    pub mean_time_to_goal_s: Option<f64>,
    /// Mean over episodes of the episode's minimum separation, metres.
    pub mean_min_separation_m: f64,
    /// Smallest separation over all episodes, metres.
    pub min_separation_m: f64,
}

impl Metrics {
    /// Column names matching [`Metrics::csv_row`].
    pub const CSV_HEADER: &'static str = "controller,n_uavs,episodes,\
uav_uav_safe,uav_uav_safe_lo,uav_uav_safe_hi,\
uav_obstacle_safe,uav_obstacle_safe_lo,uav_obstacle_safe_hi,\
success,success_lo,success_hi,\
episode_success,episode_success_lo,episode_success_hi,\
arrived,arrived_lo,arrived_hi,timeout,timeout_lo,timeout_hi,\
mean_time_to_goal_s,mean_min_separation_m,min_separation_m";

    /// One CSV row (no newline) labelled with `controller`.
    pub fn csv_row(&self, controller: &str) -> String {
        let mut s = format!("{controller},{},{}", self.n_uavs, self.episodes);
        for p in [
            &self.uav_uav_safe,
            &self.uav_obstacle_safe,
            &self.success,
            &self.episode_success,
            &self.arrived,
            &self.timeout,
        ] {
            s += &format!(",{:.4},{:.4},{:.4}", p.value, p.low, p.high);
        }
        let ttg = self
            .mean_time_to_goal_s
            .map_or(String::new(), |t| format!("{t:.3}"));
        s += &format!(
            ",{ttg},{:.3},{:.3}",
            self.mean_min_separation_m, self.min_separation_m
        );
        s
    }
}

/// Sums episodes into [`Metrics`].
#[derive(Clone, Debug, Default)]
pub struct MetricsAccumulator {
    n_uavs: usize,
    episodes: u64,
    uavs: u64,
    uav_uav_safe: u64,
    uav_obstacle_safe: u64,
    success: u64,
    episode_success: u64,
    arrived: u64,
    timeout: u64,
    time_to_goal_sum_s: f64,
    min_sep_sum_m: f64,
    min_sep_m: f64,
}

impl MetricsAccumulator {
    /// An empty accumulator for swarm size `n_uavs`.
    pub fn new(n_uavs: usize) -> Self {
        MetricsAccumulator {
            n_uavs,
            min_sep_m: f64::INFINITY,
            ..Default::default()
        }
    }

    /// Adds one episode.
    pub fn add(&mut self, ep: &EpisodeStats) {
        self.episodes += 1;
        for u in &ep.uavs {
            self.uavs += 1;
            self.uav_uav_safe += u64::from(!u.uav_collision);
            self.uav_obstacle_safe += u64::from(!u.obstacle_collision);
            self.success += u64::from(u.success());
            self.arrived += u64::from(u.arrived);
            self.timeout += u64::from(u.timed_out);
            if let Some(t) = u.time_to_goal_s {
                self.time_to_goal_sum_s += f64::from(t);
            }
        }
        self.episode_success += u64::from(ep.success());
        self.min_sep_sum_m += f64::from(ep.min_separation_m);
        self.min_sep_m = self.min_sep_m.min(f64::from(ep.min_separation_m));
    }

    /// The metrics so far.
    pub fn finish(&self) -> Metrics {
        let p = |k| Proportion::new(k, self.uavs);
        Metrics {
            n_uavs: self.n_uavs,
            episodes: self.episodes,
            uav_uav_safe: p(self.uav_uav_safe),
            uav_obstacle_safe: p(self.uav_obstacle_safe),
            success: p(self.success),
            episode_success: Proportion::new(self.episode_success, self.episodes),
            arrived: p(self.arrived),
            timeout: p(self.timeout),
            mean_time_to_goal_s: (self.arrived > 0)
                .then(|| self.time_to_goal_sum_s / self.arrived as f64),
            mean_min_separation_m: if self.episodes > 0 {
                self.min_sep_sum_m / self.episodes as f64
            } else {
                0.0
            },
            min_separation_m: if self.episodes > 0 {
                self.min_sep_m
            } else {
                0.0
            },
        }
    }
}

/// Runs one episode of `seed` to its end; `on_step` sees the env after the reset and after
/// every step (for recording).
pub fn run_episode<C: Controller + ?Sized>(
    env: &mut Env,
    controller: &mut C,
    seed: u64,
    mut on_step: impl FnMut(&Env),
) -> EpisodeStats {
    env.reset(seed);
    controller.reset(env);
    on_step(env);
    let mut cmds = vec![[0.0f32; 3]; env.n_uavs()];
    while !env.is_done() {
        controller.commands(env, &mut cmds);
        env.step_velocities(&cmds);
        on_step(env);
    }
    EpisodeStats::from_env(env)
}

/// Evaluates `controller` on `config` with `n_uavs` UAVs over the evaluation seeds
/// `0..episodes`.
pub fn evaluate<C: Controller + ?Sized>(
    controller: &mut C,
    config: &ScenarioConfig,
    n_uavs: usize,
    episodes: u64,
) -> Result<Metrics, SimError> {
    evaluate_seeds(controller, config, n_uavs, 0..episodes, |_| {})
}

/// [`evaluate`] over any seed range, calling `on_episode` after each (progress bars).
pub fn evaluate_seeds<C: Controller + ?Sized>(
    controller: &mut C,
    config: &ScenarioConfig,
    n_uavs: usize,
    seeds: Range<u64>,
    mut on_episode: impl FnMut(&EpisodeStats),
) -> Result<Metrics, SimError> {
    let mut env = Env::new(config.clone(), n_uavs)?;
    let mut acc = MetricsAccumulator::new(n_uavs);
    for seed in seeds {
        let ep = run_episode(&mut env, controller, seed, |_| {});
        acc.add(&ep);
        on_episode(&ep);
    }
    Ok(acc.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_known_values() {
        // Reference values (statsmodels proportion_confint(method="wilson")).
        let (lo, hi) = wilson_interval(8, 10, Z_95);
        assert!(
            (lo - 0.490_162).abs() < 1e-5 && (hi - 0.943_318).abs() < 1e-5,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson_interval(0, 20, Z_95);
        assert!(
            lo.abs() < 1e-12 && (hi - 0.161_130).abs() < 1e-5,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson_interval(50, 100, Z_95);
        assert!(
            (lo - 0.403_831).abs() < 1e-5 && (hi - 0.596_169).abs() < 1e-5,
            "{lo} {hi}"
        );
        assert_eq!(wilson_interval(0, 0, Z_95), (0.0, 1.0));
    }

    fn uav(uav: bool, obs: bool, arrived: bool, timed_out: bool, t: Option<f32>) -> UavOutcome {
        UavOutcome {
            uav_collision: uav,
            obstacle_collision: obs,
            arrived,
            timed_out,
            time_to_goal_s: t,
        }
    }

    #[test]
    fn metric_arithmetic_on_hand_built_episodes() {
        let e1 = EpisodeStats {
            seed: 0,
            steps: 200,
            uavs: vec![
                uav(false, false, true, false, Some(18.0)),
                uav(true, false, false, false, None),
                uav(true, true, false, false, None),
                uav(false, false, false, true, None),
            ],
            min_separation_m: 0.3,
        };
        let e2 = EpisodeStats {
            seed: 1,
            steps: 190,
            uavs: vec![uav(false, false, true, false, Some(20.0)); 4],
            min_separation_m: 1.5,
        };
        assert!(!e1.success() && e2.success());
        let mut acc = MetricsAccumulator::new(4);
        acc.add(&e1);
        acc.add(&e2);
        let m = acc.finish();
        assert_eq!(m.episodes, 2);
        assert_eq!((m.uav_uav_safe.successes, m.uav_uav_safe.trials), (6, 8));
        assert_eq!(m.uav_obstacle_safe.successes, 7);
        assert_eq!(m.success.successes, 5);
        assert_eq!(m.arrived.successes, 5);
        assert_eq!(m.timeout.successes, 1);
        assert_eq!(
            (m.episode_success.successes, m.episode_success.trials),
            (1, 2)
        );
        assert!((m.mean_time_to_goal_s.unwrap() - 19.6).abs() < 1e-9);
        assert!((m.mean_min_separation_m - 0.9).abs() < 1e-6);
        assert!((m.min_separation_m - 0.3).abs() < 1e-6);
        assert!((m.success.value - 0.625).abs() < 1e-12);
        assert!(m.success.low < 0.625 && m.success.high > 0.625);
        assert_eq!(
            m.csv_row("x").split(',').count(),
            Metrics::CSV_HEADER.split(',').count()
        );
    }
}
