//! Scenario parameters: one typed config, with [`ScenarioConfig::pathway_v1`] the frozen benchmark.
//!
//! Every reported number depends on these values, so `pathway_v1()` is pinned by a test; a
//! change to the benchmark is a new preset (`pathway_v2`), never a silent edit.

use crate::error::SimError;

/// Team-reward terms for learning. Metrics never read these.
///
/// Per UAV that is flying at the start of a step:
/// `r_i = progress_per_m · (d_before − d_after) + arrival_bonus · [arrived]
///        − crash_penalty · [crashed] − time_penalty_per_step
///        − proximity_penalty · max(0, 1 − gap / proximity_range_m)
///        − obstacle_proximity_penalty · max(0, 1 − gap_obs / obstacle_proximity_range_m)`
/// where `d` is the centre distance to the goal, `gap` the surface gap to the nearest other
/// UAV at the end of the step (no proximity term for a UAV that crashed), and `gap_obs` the
/// surface gap of a UAV still flying to the nearest obstacle surface: a wall, the floor, the
/// ceiling, a pillar or a ball (no term for a UAV that crashed or arrived). The team reward is
/// `Σ r_i / N` with `N` the swarm size, so its scale does not grow with the swarm.
#[derive(Clone, Debug, PartialEq)]
pub struct RewardConfig {
    /// Reward per metre of goal distance closed. Default 0.25 (a full crossing ≈ 8.8).
    pub progress_per_m: f32,
    /// One-off bonus on arrival. Default 5.0.
    pub arrival_bonus: f32,
    /// One-off penalty on a crash of either kind. Default 10.0.
    pub crash_penalty: f32,
    /// Penalty per step while flying, against dawdling. Default 0.01.
    pub time_penalty_per_step: f32,
    /// Penalty at contact with another UAV, tapering linearly to 0 at `proximity_range_m`. Default 0.1.
    pub proximity_penalty: f32,
    /// Surface gap (metres) beyond which the proximity penalty is 0. Default 1.0 m.
    pub proximity_range_m: f32,
    /// Penalty at contact with an obstacle surface (walls, floor and ceiling included),
    /// tapering linearly to 0 at `obstacle_proximity_range_m`: shaping for training. Default 0
    /// (off, as in every shipped policy's training before it was measured).
    pub obstacle_proximity_penalty: f32,
    /// Surface gap (metres) beyond which the obstacle proximity penalty is 0. Default 0.5 m,
    /// the braking distance from `pathway-v1`'s full speed (2²/(2 · 4) m): nearer than that, a
    /// UAV flying at a surface can no longer stop before it.
    pub obstacle_proximity_range_m: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            progress_per_m: 0.25,
            arrival_bonus: 5.0,
            crash_penalty: 10.0,
            time_penalty_per_step: 0.01,
            proximity_penalty: 0.1,
            proximity_range_m: 1.0,
            obstacle_proximity_penalty: 0.0,
            obstacle_proximity_range_m: 0.5,
        }
    }
}

impl RewardConfig {
    /// Checks the shaping terms: penalties finite and ≥ 0, ranges finite and ≥ 0 (a range of
    /// 0 turns its term off).
    // Negated comparisons are deliberate: a NaN must fail every check.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), SimError> {
        let ok = |v: f32| v.is_finite() && v >= 0.0;
        if !ok(self.obstacle_proximity_penalty) || !ok(self.obstacle_proximity_range_m) {
            return Err(SimError::InvalidConfig {
                field: "obstacle_proximity_penalty / obstacle_proximity_range_m",
                reason: "must be finite and ≥ 0",
            });
        }
        if !ok(self.proximity_penalty) || !ok(self.proximity_range_m) {
            return Err(SimError::InvalidConfig {
                field: "proximity_penalty / proximity_range_m",
                reason: "must be finite and ≥ 0",
            });
        }
        Ok(())
    }
}

/// Largest accepted [`Robustness::latency_steps`]: 50 steps (5 s at `pathway-v1`'s 0.1 s),
/// far beyond any latency a collision-avoidance loop could fly with; a larger value is more
/// likely a unit mistake (milliseconds for steps) than an experiment.
pub const MAX_LATENCY_STEPS: u32 = 50;

/// Largest accepted sensing-noise σ (metres and m/s): a 10 m error on a 5 m sensing range
/// means nothing is sensed at all, so a larger value is more likely a unit mistake.
pub const MAX_NOISE_SIGMA: f32 = 10.0;

/// How the robustness presets break the methods' assumptions (`docs/WORLD.md`, "Robustness
/// presets"). All zero in `pathway-v1`, and then the env runs exactly as without it.
///
/// The sensing faults (noise, latency) enter what the env delivers as every UAV's
/// observation ([`crate::Env::observation`]), so every controller sees the same corrupted
/// input; the own state stays exact. Their random draws come from the episode's own
/// `SensingNoise` stream ([`crate::EpisodeStream`]), never from the world's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Robustness {
    /// σ of the zero-mean Gaussian noise added to every component of every sensed entity's
    /// relative position, metres, drawn anew per entity per step. Default 0.
    pub pos_noise_sigma_m: f32,
    /// σ of the same noise on every sensed entity's relative velocity, m/s. Default 0.
    pub vel_noise_sigma_mps: f32,
    /// The entities a UAV observes at step `t` are those sensed at step `max(t − k, 0)`
    /// (relative to where it was then); its own state is current. Default 0.
    pub latency_steps: u32,
    /// Share of the UAVs that are non-cooperative intruders: they fly full speed straight at
    /// their goal whatever the controller commands, are sensed like any UAV, and are left out
    /// of the metrics. `⌈fraction · N⌉` of them, but at least one UAV stays under test unless
    /// the fraction is 1; which ones is drawn per episode. Default 0.
    pub intruder_fraction: f32,
}

impl Robustness {
    /// Whether the delivered observation differs from what is sensed.
    pub fn corrupts_sensing(&self) -> bool {
        self.pos_noise_sigma_m > 0.0 || self.vel_noise_sigma_mps > 0.0 || self.latency_steps > 0
    }

    /// Checks every field against its documented range (a NaN is in none).
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field: &'static str, reason: &'static str| {
            Err(SimError::InvalidConfig { field, reason })
        };
        let sigma_ok = |s: f32| (0.0..=MAX_NOISE_SIGMA).contains(&s);
        if !sigma_ok(self.pos_noise_sigma_m) {
            return bad(
                "robustness.pos_noise_sigma_m",
                "must be finite, ≥ 0 and ≤ 10 m (MAX_NOISE_SIGMA)",
            );
        }
        if !sigma_ok(self.vel_noise_sigma_mps) {
            return bad(
                "robustness.vel_noise_sigma_mps",
                "must be finite, ≥ 0 and ≤ 10 m/s (MAX_NOISE_SIGMA)",
            );
        }
        if self.latency_steps > MAX_LATENCY_STEPS {
            return bad(
                "robustness.latency_steps",
                "must be at most 50 steps (MAX_LATENCY_STEPS)",
            );
        }
        if !(0.0..=1.0).contains(&self.intruder_fraction) {
            return bad("robustness.intruder_fraction", "must be in [0, 1]");
        }
        Ok(())
    }
}

/// Every parameter of a scenario. World frame: x east along the corridor, y north, z up.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioConfig {
    /// Name recorded in reports. Default `"pathway-v1"`.
    pub name: &'static str,
    /// Corridor lower corner `[x, y, z]`, metres. Default `[0, −6, 0]`.
    pub corridor_min_m: [f32; 3],
    /// Corridor upper corner `[x, y, z]`, metres. Default `[40, 6, 6]`.
    pub corridor_max_m: [f32; 3],
    /// Start/goal zone at the west end, x range, metres. Default `[1, 4]`.
    pub west_zone_x_m: [f32; 2],
    /// Start/goal zone at the east end, x range, metres. Default `[36, 39]`.
    pub east_zone_x_m: [f32; 2],
    /// Starts and goals keep at least this distance from the side walls, floor and ceiling, metres. Default 0.5 m.
    pub zone_margin_m: f32,
    /// Minimum centre distance between start positions, metres. Default 1.0 m.
    pub start_spacing_m: f32,
    /// A UAV arrives (and leaves the world) within this centre distance of its goal, metres. Default 1.0 m.
    pub arrival_radius_m: f32,
    /// UAV bounding-sphere radius, metres. Default 0.2 m.
    pub uav_radius_m: f32,
    /// UAV speed limit, m/s. Default 2.0 m/s.
    pub max_speed_mps: f32,
    /// UAV acceleration limit used to track the velocity command, m/s². Default 4.0 m/s².
    pub max_accel_mps2: f32,
    /// Decision and integration step, seconds. Default 0.1 s.
    pub dt_s: f32,
    /// Episode step limit. Default 400 (2.2 × the straight-line time).
    pub max_steps: u32,
    /// Number of static pillars (vertical cylinders, floor to ceiling). Default 12.
    pub n_pillars: usize,
    /// Pillar radius, metres. Default 0.4 m.
    pub pillar_radius_m: f32,
    /// Pillar axes lie in this x range, metres. Default `[10, 30]`.
    pub pillar_zone_x_m: [f32; 2],
    /// Pillar axes keep this distance from the side walls, metres. Default 1.0 m.
    pub pillar_wall_margin_m: f32,
    /// Minimum distance between pillar axes, metres. Default 2.5 m.
    pub pillar_spacing_m: f32,
    /// Number of dynamic balls. Default 6.
    pub n_balls: usize,
    /// Ball radius, metres. Default 0.5 m.
    pub ball_radius_m: f32,
    /// Ball speed range `[min, max]`, m/s (uniform; direction uniform on the sphere). Default `[0.5, 1.5]`.
    pub ball_speed_mps: [f32; 2],
    /// Balls reflect off the corridor's faces and these x planes, metres. Default `[8, 32]`.
    pub ball_zone_x_m: [f32; 2],
    /// Entities whose nearest surface point is within this distance of a UAV's centre are sensed, metres. Default 5.0 m.
    pub sensing_radius_m: f32,
    /// Most neighbouring UAVs sensed (nearest first). Default 8.
    pub max_uavs_sensed: usize,
    /// Most obstacles sensed (nearest first). Default 8.
    pub max_obstacles_sensed: usize,
    /// Random draws per placed point before generation relaxes the spacing (see `world`). Default 200.
    pub placement_attempts: u32,
    /// Team reward for learning.
    pub reward: RewardConfig,
    /// Sensing faults and intruders of the robustness presets; none in `pathway-v1`.
    pub robustness: Robustness,
}

impl ScenarioConfig {
    /// The frozen `pathway-v1` benchmark (`docs/WORLD.md`). Every reported number uses it.
    pub fn pathway_v1() -> Self {
        ScenarioConfig {
            name: "pathway-v1",
            corridor_min_m: [0.0, -6.0, 0.0],
            corridor_max_m: [40.0, 6.0, 6.0],
            west_zone_x_m: [1.0, 4.0],
            east_zone_x_m: [36.0, 39.0],
            zone_margin_m: 0.5,
            start_spacing_m: 1.0,
            arrival_radius_m: 1.0,
            uav_radius_m: 0.2,
            max_speed_mps: 2.0,
            max_accel_mps2: 4.0,
            dt_s: 0.1,
            max_steps: 400,
            n_pillars: 12,
            pillar_radius_m: 0.4,
            pillar_zone_x_m: [10.0, 30.0],
            pillar_wall_margin_m: 1.0,
            pillar_spacing_m: 2.5,
            n_balls: 6,
            ball_radius_m: 0.5,
            ball_speed_mps: [0.5, 1.5],
            ball_zone_x_m: [8.0, 32.0],
            sensing_radius_m: 5.0,
            max_uavs_sensed: 8,
            max_obstacles_sensed: 8,
            placement_attempts: 200,
            reward: RewardConfig::default(),
            robustness: Robustness::default(),
        }
    }

    /// The runtime's boundary guard for this world's UAV dynamics (speed and acceleration
    /// limits, step) with its default margin.
    pub fn boundary_guard(&self) -> dsrnet_runtime::BoundaryGuard {
        dsrnet_runtime::BoundaryGuard::new(self.max_speed_mps, self.max_accel_mps2, self.dt_s)
    }

    /// The same world without pillars and balls (walls stay): a curriculum stage for training.
    pub fn without_obstacles(mut self) -> Self {
        self.name = "pathway-v1-no-obstacles";
        self.n_pillars = 0;
        self.n_balls = 0;
        self
    }

    /// Largest radius of anything that can be sensed, metres.
    pub(crate) fn max_entity_radius_m(&self) -> f32 {
        self.uav_radius_m
            .max(self.ball_radius_m)
            .max(self.pillar_radius_m)
    }

    /// Checks that the parameters make a world that can be generated and stepped.
    // Negated comparisons are deliberate: a NaN must fail every check.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field: &'static str, reason: &'static str| {
            Err(SimError::InvalidConfig { field, reason })
        };
        let finite = [
            self.zone_margin_m,
            self.start_spacing_m,
            self.arrival_radius_m,
            self.uav_radius_m,
            self.max_speed_mps,
            self.max_accel_mps2,
            self.dt_s,
            self.pillar_radius_m,
            self.pillar_wall_margin_m,
            self.pillar_spacing_m,
            self.ball_radius_m,
            self.sensing_radius_m,
        ];
        if finite.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return bad(
                "*_m / *_mps / dt_s",
                "every length, speed and time must be finite and ≥ 0",
            );
        }
        for a in 0..3 {
            if !(self.corridor_min_m[a] < self.corridor_max_m[a]) {
                return bad(
                    "corridor_min_m",
                    "must be below corridor_max_m on every axis",
                );
            }
        }
        if !(self.dt_s > 0.0) {
            return bad("dt_s", "must be positive");
        }
        if !(self.uav_radius_m > 0.0) {
            return bad("uav_radius_m", "must be positive");
        }
        if !(self.sensing_radius_m > 0.0) {
            return bad("sensing_radius_m", "must be positive");
        }
        let inner = |r: [f32; 2]| r[0] <= r[1];
        if !inner(self.west_zone_x_m) || !inner(self.east_zone_x_m) {
            return bad("west_zone_x_m / east_zone_x_m", "range must be [low, high]");
        }
        for zone in [self.west_zone_x_m, self.east_zone_x_m] {
            if zone[0] - self.uav_radius_m < self.corridor_min_m[0]
                || zone[1] + self.uav_radius_m > self.corridor_max_m[0]
            {
                return bad(
                    "west_zone_x_m / east_zone_x_m",
                    "a UAV in the zone would touch an end wall",
                );
            }
        }
        if self.zone_margin_m <= self.uav_radius_m
            || 2.0 * self.zone_margin_m >= (self.corridor_max_m[1] - self.corridor_min_m[1])
            || 2.0 * self.zone_margin_m >= (self.corridor_max_m[2] - self.corridor_min_m[2])
        {
            return bad(
                "zone_margin_m",
                "must exceed uav_radius_m and leave room inside the corridor",
            );
        }
        if self.n_pillars > 0 {
            if !inner(self.pillar_zone_x_m) {
                return bad("pillar_zone_x_m", "range must be [low, high]");
            }
            if 2.0 * self.pillar_wall_margin_m >= self.corridor_max_m[1] - self.corridor_min_m[1] {
                return bad("pillar_wall_margin_m", "leaves no room across the corridor");
            }
        }
        if self.n_balls > 0 {
            if !inner(self.ball_speed_mps) || !(self.ball_speed_mps[0] >= 0.0) {
                return bad("ball_speed_mps", "range must be [low, high], low ≥ 0");
            }
            let [lo, hi] = self.ball_zone_x_m;
            if !(hi - lo > 2.0 * self.ball_radius_m) {
                return bad("ball_zone_x_m", "must be wider than a ball");
            }
            for a in 1..3 {
                if !(self.corridor_max_m[a] - self.corridor_min_m[a] > 2.0 * self.ball_radius_m) {
                    return bad("ball_radius_m", "a ball does not fit in the corridor");
                }
            }
        }
        if self.max_steps == 0 {
            return bad("max_steps", "must be positive");
        }
        if self.placement_attempts == 0 {
            return bad("placement_attempts", "must be positive");
        }
        self.reward.validate()?;
        self.robustness.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// pathway-v1 is frozen: if this test fails, make a pathway-v2 preset instead.
    #[test]
    fn pathway_v1_is_pinned() {
        let c = ScenarioConfig::pathway_v1();
        assert_eq!(c.name, "pathway-v1");
        assert_eq!(c.corridor_min_m, [0.0, -6.0, 0.0]);
        assert_eq!(c.corridor_max_m, [40.0, 6.0, 6.0]);
        assert_eq!(c.west_zone_x_m, [1.0, 4.0]);
        assert_eq!(c.east_zone_x_m, [36.0, 39.0]);
        assert_eq!(c.zone_margin_m, 0.5);
        assert_eq!(c.start_spacing_m, 1.0);
        assert_eq!(c.arrival_radius_m, 1.0);
        assert_eq!(c.uav_radius_m, 0.2);
        assert_eq!(c.max_speed_mps, 2.0);
        assert_eq!(c.max_accel_mps2, 4.0);
        assert_eq!(c.dt_s, 0.1);
        assert_eq!(c.max_steps, 400);
        assert_eq!(c.n_pillars, 12);
        assert_eq!(c.pillar_radius_m, 0.4);
        assert_eq!(c.pillar_zone_x_m, [10.0, 30.0]);
        assert_eq!(c.pillar_wall_margin_m, 1.0);
        assert_eq!(c.pillar_spacing_m, 2.5);
        assert_eq!(c.n_balls, 6);
        assert_eq!(c.ball_radius_m, 0.5);
        assert_eq!(c.ball_speed_mps, [0.5, 1.5]);
        assert_eq!(c.ball_zone_x_m, [8.0, 32.0]);
        assert_eq!(c.sensing_radius_m, 5.0);
        assert_eq!(c.max_uavs_sensed, 8);
        assert_eq!(c.max_obstacles_sensed, 8);
        assert_eq!(c.placement_attempts, 200);
        assert!(c.validate().is_ok());
        let free = c.clone().without_obstacles();
        assert_eq!((free.n_pillars, free.n_balls), (0, 0));
        assert!(free.validate().is_ok());
    }

    #[test]
    fn bad_values_are_rejected_with_the_field() {
        let mut c = ScenarioConfig::pathway_v1();
        c.dt_s = 0.0;
        assert!(matches!(
            c.validate(),
            Err(SimError::InvalidConfig { field: "dt_s", .. })
        ));
        let mut c = ScenarioConfig::pathway_v1();
        c.uav_radius_m = f32::NAN;
        assert!(c.validate().is_err());
        let mut c = ScenarioConfig::pathway_v1();
        c.corridor_max_m[2] = -1.0;
        assert!(c.validate().is_err());
    }
}
