//! The environment interface (PyMARL-style): build, reset with a seed, observe, step.
//!
//! ```
//! use dsrnet_sim::{Env, ScenarioConfig};
//! use dsrnet_runtime::Action;
//! let mut env = Env::new(ScenarioConfig::pathway_v1(), 4).unwrap();
//! env.reset(1_000_000);
//! let actions = vec![Action::Forward; env.n_uavs()];
//! let mut steps = 0;
//! while !env.step(&actions).done {
//!     steps += 1;
//! }
//! assert!(steps < 400);
//! ```

use dsrnet_runtime::{Action, Entity, Observation, OwnState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::config::ScenarioConfig;
use crate::error::SimError;
use crate::geometry::{add, clamp_norm, norm, scale, sub, V3};
use crate::grid::{Grid, Item, ItemKind};
use crate::sensing::SenseScratch;
use crate::world::{self, Ball, GenerationInfo};

/// Size of [`Env::global_state`]: position (3), velocity (3), goal offset (3), alive (1).
pub const GLOBAL_STATE_DIM: usize = 10;

/// Largest supported swarm.
pub const MAX_UAVS: usize = 1024;

/// Where a UAV is in its episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UavStatus {
    /// In the world.
    Flying,
    /// Reached its goal and left the world.
    Arrived,
    /// Collided and left the world.
    Crashed,
}

/// What happened to one UAV during one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UavEvent {
    /// It reached its goal this step (and left the world).
    pub arrived: bool,
    /// It collided with another UAV this step (and left the world).
    pub uav_collision: bool,
    /// It touched a pillar, ball, wall, floor or ceiling this step (and left the world).
    pub obstacle_collision: bool,
    /// Its share of the reward (see [`crate::RewardConfig`]); 0 when it was not flying.
    pub reward: f32,
}

impl UavEvent {
    /// Whether it crashed (either kind) this step.
    pub fn crashed(&self) -> bool {
        self.uav_collision || self.obstacle_collision
    }
}

/// Result of one [`Env::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutcome {
    /// `Σ_i r_i / N` (see [`crate::RewardConfig`]).
    pub team_reward: f32,
    /// The episode is over: every UAV arrived or crashed, or the step limit was reached.
    pub done: bool,
    /// The episode ended at the step limit with UAVs still flying (a truncation, not a terminal).
    pub timed_out: bool,
    /// Per-UAV events of this step, indexed by UAV.
    pub events: Vec<UavEvent>,
}

/// Per-UAV episode bookkeeping read by the metrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UavRecord {
    /// Current status.
    pub status: UavStatus,
    /// It had a UAV–UAV collision.
    pub uav_collision: bool,
    /// It had an obstacle or wall collision.
    pub obstacle_collision: bool,
    /// Step count at which it left the world (arrival or crash), if it did.
    pub left_at_step: Option<u32>,
}

/// The `pathway` world with `N` UAVs. See the crate docs for the rules.
#[derive(Clone, Debug)]
pub struct Env {
    pub(crate) config: ScenarioConfig,
    pub(crate) n: usize,
    seed: u64,
    pub(crate) pos: Vec<V3>,
    pub(crate) vel: Vec<V3>,
    pub(crate) goal: Vec<V3>,
    pub(crate) records: Vec<UavRecord>,
    pub(crate) alive: Vec<bool>,
    pub(crate) balls: Vec<Ball>,
    pub(crate) pillars: Vec<[f32; 2]>,
    step: u32,
    done: bool,
    timed_out: bool,
    info: GenerationInfo,
    /// UAVs in the world (rebuilt every step).
    pub(crate) uav_grid: Grid,
    /// Balls and pillars (rebuilt every step; few items, so cheap).
    pub(crate) obstacle_grid: Grid,
    /// Per UAV: distance of its farthest sensed UAV last time the UAV list was full (else ∞),
    /// the hint for the first, short query of the two-phase search in `sensing`.
    pub(crate) uav_query_hint_m: Vec<f32>,
    /// Sensed entities of every UAV, UAV `i` at `ent_start[i]..ent_start[i] + ent_len[i]`.
    pub(crate) ents: Vec<Entity>,
    pub(crate) ent_start: Vec<u32>,
    pub(crate) ent_len: Vec<u32>,
    pub(crate) prev_pos: Vec<V3>,
    pub(crate) prev_ball_pos: Vec<V3>,
    /// Surface gap to the nearest other UAV at the end of the step (proximity reward).
    pub(crate) nearest_gap_m: Vec<f32>,
    pub(crate) min_separation_m: f32,
    cmd_scratch: Vec<V3>,
    pub(crate) sense_scratch: SenseScratch,
}

impl Env {
    /// Builds an environment for `n_uavs` UAVs and generates the world of seed 0;
    /// call [`Env::reset`] with the episode's seed before each episode.
    pub fn new(config: ScenarioConfig, n_uavs: usize) -> Result<Env, SimError> {
        config.validate()?;
        if n_uavs == 0 || n_uavs > MAX_UAVS || !world::fits(&config, n_uavs) {
            return Err(SimError::InvalidSwarmSize {
                n_uavs,
                max: MAX_UAVS,
            });
        }
        let c = &config;
        let cell_m = (c.sensing_radius_m + c.max_entity_radius_m()) / 2.0;
        let uav_grid = Grid::new(
            [c.corridor_min_m[0], c.corridor_min_m[1]],
            [c.corridor_max_m[0], c.corridor_max_m[1]],
            cell_m,
        );
        let cap = c.max_uavs_sensed + c.max_obstacles_sensed;
        let mut env = Env {
            n: n_uavs,
            seed: 0,
            pos: vec![[0.0; 3]; n_uavs],
            vel: vec![[0.0; 3]; n_uavs],
            goal: vec![[0.0; 3]; n_uavs],
            records: vec![
                UavRecord {
                    status: UavStatus::Flying,
                    uav_collision: false,
                    obstacle_collision: false,
                    left_at_step: None,
                };
                n_uavs
            ],
            alive: vec![true; n_uavs],
            balls: Vec::new(),
            pillars: Vec::new(),
            step: 0,
            done: false,
            timed_out: false,
            info: GenerationInfo {
                start_spacing_m: [0.0; 2],
                pillar_spacing_m: 0.0,
                lattice_fallback: false,
            },
            obstacle_grid: uav_grid.clone(),
            uav_grid,
            uav_query_hint_m: vec![f32::INFINITY; n_uavs],
            ents: Vec::with_capacity(cap * n_uavs),
            ent_start: vec![0; n_uavs],
            ent_len: vec![0; n_uavs],
            prev_pos: vec![[0.0; 3]; n_uavs],
            prev_ball_pos: Vec::new(),
            nearest_gap_m: vec![f32::INFINITY; n_uavs],
            min_separation_m: 0.0,
            cmd_scratch: vec![[0.0; 3]; n_uavs],
            sense_scratch: SenseScratch::default(),
            config,
        };
        env.reset(0);
        Ok(env)
    }

    /// Starts the episode of `seed`: same seed, same world (evaluation uses seeds `0..E`,
    /// training seeds ≥ 1,000,000).
    pub fn reset(&mut self, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g = world::generate(&self.config, self.n, &mut rng);
        self.seed = seed;
        self.pos = g.starts;
        self.goal = g.goals;
        self.vel.iter_mut().for_each(|v| *v = [0.0; 3]);
        self.prev_pos.clone_from(&self.pos);
        self.balls = g.balls;
        self.prev_ball_pos = self.balls.iter().map(|b| b.pos_m).collect();
        self.pillars = g.pillars;
        self.info = g.info;
        for r in &mut self.records {
            *r = UavRecord {
                status: UavStatus::Flying,
                uav_collision: false,
                obstacle_collision: false,
                left_at_step: None,
            };
        }
        self.alive.iter_mut().for_each(|a| *a = true);
        self.step = 0;
        self.done = false;
        self.timed_out = false;
        self.min_separation_m = self.config.sensing_radius_m;
        self.uav_query_hint_m
            .iter_mut()
            .for_each(|h| *h = f32::INFINITY);
        self.rebuild_grid();
        self.sense_all();
    }

    /// Steps every flying UAV with a discrete action, mapped through
    /// [`Action::velocity_command`] exactly as on the UAV. Actions of UAVs not flying are ignored.
    ///
    /// # Panics
    /// When `actions.len() != self.n_uavs()`.
    pub fn step(&mut self, actions: &[Action]) -> StepOutcome {
        assert_eq!(actions.len(), self.n, "one action per UAV");
        let mut cmds = std::mem::take(&mut self.cmd_scratch);
        let v_max = self.config.max_speed_mps;
        for (i, (cmd, a)) in cmds.iter_mut().zip(actions).enumerate() {
            *cmd = if self.alive[i] {
                a.velocity_command(&self.own_state(i), v_max)
            } else {
                [0.0; 3]
            };
        }
        let out = self.step_velocities(&cmds);
        self.cmd_scratch = cmds;
        out
    }

    /// Steps every flying UAV with a world-frame velocity command (m/s), for continuous
    /// controllers. Commands are clamped to the speed limit (non-finite ones become hover) and
    /// tracked under the acceleration limit. Commands of UAVs not flying are ignored.
    /// After the episode is over this does nothing and reports `done`.
    ///
    /// # Panics
    /// When `commands_mps.len() != self.n_uavs()`.
    pub fn step_velocities(&mut self, commands_mps: &[[f32; 3]]) -> StepOutcome {
        assert_eq!(commands_mps.len(), self.n, "one command per UAV");
        let mut events = vec![UavEvent::default(); self.n];
        if self.done {
            return StepOutcome {
                team_reward: 0.0,
                done: true,
                timed_out: self.timed_out,
                events,
            };
        }
        self.integrate(commands_mps);
        self.rebuild_grid();
        self.detect_collisions(&mut events);
        self.step += 1;
        let team_reward = self.settle(&mut events);
        let flying = self.alive.iter().any(|a| *a);
        self.timed_out = flying && self.step >= self.config.max_steps;
        self.done = !flying || self.timed_out;
        self.sense_all();
        StepOutcome {
            team_reward,
            done: self.done,
            timed_out: self.timed_out,
            events,
        }
    }

    /// Velocity update under the limits, then position (semi-implicit Euler: the UAV moves in a
    /// straight line at its new velocity during the step, which the swept checks assume).
    // Indexes several parallel per-UAV arrays, so a range loop reads best.
    #[allow(clippy::needless_range_loop)]
    fn integrate(&mut self, commands_mps: &[[f32; 3]]) {
        let c = &self.config;
        let dv_max = c.max_accel_mps2 * c.dt_s;
        self.prev_pos.clone_from(&self.pos);
        for i in 0..self.n {
            if !self.alive[i] {
                continue;
            }
            let cmd = clamp_norm(commands_mps[i], c.max_speed_mps);
            let dv = clamp_norm(sub(cmd, self.vel[i]), dv_max);
            let v = clamp_norm(add(self.vel[i], dv), c.max_speed_mps);
            self.vel[i] = v;
            self.pos[i] = add(self.pos[i], scale(v, c.dt_s));
        }
        for (b, prev) in self.balls.iter_mut().zip(self.prev_ball_pos.iter_mut()) {
            *prev = b.pos_m;
            let r = c.ball_radius_m;
            let lo = [
                c.ball_zone_x_m[0] + r,
                c.corridor_min_m[1] + r,
                c.corridor_min_m[2] + r,
            ];
            let hi = [
                c.ball_zone_x_m[1] - r,
                c.corridor_max_m[1] - r,
                c.corridor_max_m[2] - r,
            ];
            for a in 0..3 {
                let mut x = b.pos_m[a] + b.vel_mps[a] * c.dt_s;
                // Mirror about the face crossed; one reflection per step suffices since a step
                // moves a ball far less than its box is wide.
                if x > hi[a] {
                    x = 2.0 * hi[a] - x;
                    b.vel_mps[a] = -b.vel_mps[a];
                } else if x < lo[a] {
                    x = 2.0 * lo[a] - x;
                    b.vel_mps[a] = -b.vel_mps[a];
                }
                b.pos_m[a] = x.clamp(lo[a], hi[a]);
            }
        }
    }

    pub(crate) fn rebuild_grid(&mut self) {
        self.uav_grid.clear();
        for i in 0..self.n {
            if self.alive[i] {
                self.uav_grid.push(Item {
                    pos: self.pos[i],
                    kind: ItemKind::Uav,
                    index: i as u32,
                });
            }
        }
        self.uav_grid.finish();
        self.obstacle_grid.clear();
        for (k, b) in self.balls.iter().enumerate() {
            self.obstacle_grid.push(Item {
                pos: b.pos_m,
                kind: ItemKind::Ball,
                index: k as u32,
            });
        }
        for (k, p) in self.pillars.iter().enumerate() {
            self.obstacle_grid.push(Item {
                pos: [p[0], p[1], 0.0],
                kind: ItemKind::Pillar,
                index: k as u32,
            });
        }
        self.obstacle_grid.finish();
    }

    /// Applies crashes and arrivals, computes rewards; returns the team reward.
    #[allow(clippy::needless_range_loop)]
    fn settle(&mut self, events: &mut [UavEvent]) -> f32 {
        let c = &self.config;
        let w = &c.reward;
        let mut total = 0.0;
        for i in 0..self.n {
            if !self.alive[i] {
                continue;
            }
            let e = &mut events[i];
            let before = norm(sub(self.goal[i], self.prev_pos[i]));
            let after = norm(sub(self.goal[i], self.pos[i]));
            let mut r = w.progress_per_m * (before - after) - w.time_penalty_per_step;
            let rec = &mut self.records[i];
            if e.crashed() {
                rec.status = UavStatus::Crashed;
                rec.uav_collision |= e.uav_collision;
                rec.obstacle_collision |= e.obstacle_collision;
                rec.left_at_step = Some(self.step);
                self.alive[i] = false;
                r -= w.crash_penalty;
            } else {
                if after <= c.arrival_radius_m {
                    e.arrived = true;
                    rec.status = UavStatus::Arrived;
                    rec.left_at_step = Some(self.step);
                    self.alive[i] = false;
                    r += w.arrival_bonus;
                }
                let gap = self.nearest_gap_m[i];
                if w.proximity_range_m > 0.0 && gap < w.proximity_range_m {
                    r -= w.proximity_penalty * (1.0 - gap.max(0.0) / w.proximity_range_m);
                }
            }
            e.reward = r;
            total += r;
        }
        total / self.n as f32
    }

    /// The own state UAV `i` senses (frozen at the moment it left the world, if it did).
    pub fn own_state(&self, i: usize) -> OwnState {
        let c = &self.config;
        let p = self.pos[i];
        let (lo, hi) = (c.corridor_min_m, c.corridor_max_m);
        OwnState {
            vel_mps: self.vel[i],
            goal_rel_m: sub(self.goal[i], p),
            wall_clearance_m: [
                p[0] - lo[0],
                hi[0] - p[0],
                p[1] - lo[1],
                hi[1] - p[1],
                p[2] - lo[2],
                hi[2] - p[2],
            ],
            radius_m: c.uav_radius_m,
        }
    }

    /// UAV `i`'s raw observation: own state plus the sensed entities (UAVs nearest first, then
    /// obstacles nearest first; empty when `i` is not flying). Borrowed from a buffer filled
    /// after every reset and step.
    pub fn observation(&self, i: usize) -> Observation<'_> {
        let s = self.ent_start[i] as usize;
        let l = self.ent_len[i] as usize;
        Observation {
            own: self.own_state(i),
            entities: &self.ents[s..s + l],
        }
    }

    /// UAV `i`'s global-frame state for the mixer, every entry of order 1:
    /// `[0..3]` position mapped to [−1, 1] across the corridor, `[3..6]` velocity / v_max,
    /// `[6..9]` (goal − position) / corridor size per axis, `[9]` 1 when flying else 0.
    pub fn global_state(&self, i: usize) -> [f32; GLOBAL_STATE_DIM] {
        let c = &self.config;
        let mut s = [0.0; GLOBAL_STATE_DIM];
        for a in 0..3 {
            let ext = c.corridor_max_m[a] - c.corridor_min_m[a];
            s[a] = 2.0 * (self.pos[i][a] - c.corridor_min_m[a]) / ext - 1.0;
            s[3 + a] = self.vel[i][a] / c.max_speed_mps;
            s[6 + a] = (self.goal[i][a] - self.pos[i][a]) / ext;
        }
        s[9] = if self.alive[i] { 1.0 } else { 0.0 };
        s
    }

    /// Which UAVs are in the world (flying), indexed by UAV.
    pub fn alive(&self) -> &[bool] {
        &self.alive
    }

    /// Number of UAVs `N`.
    pub fn n_uavs(&self) -> usize {
        self.n
    }

    /// The scenario.
    pub fn config(&self) -> &ScenarioConfig {
        &self.config
    }

    /// Seed of the current episode.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Steps taken in the current episode.
    pub fn step_count(&self) -> u32 {
        self.step
    }

    /// Whether the episode is over.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Whether the episode ended at the step limit with UAVs still flying.
    pub fn timed_out(&self) -> bool {
        self.timed_out
    }

    /// UAV centres, metres (frozen where a UAV left the world).
    pub fn positions(&self) -> &[[f32; 3]] {
        &self.pos
    }

    /// UAV velocities, m/s.
    pub fn velocities(&self) -> &[[f32; 3]] {
        &self.vel
    }

    /// UAV goals, metres.
    pub fn goals(&self) -> &[[f32; 3]] {
        &self.goal
    }

    /// Per-UAV episode records.
    pub fn records(&self) -> &[UavRecord] {
        &self.records
    }

    /// The balls now.
    pub fn balls(&self) -> &[Ball] {
        &self.balls
    }

    /// Pillar axes `[x, y]`, metres.
    pub fn pillars(&self) -> &[[f32; 2]] {
        &self.pillars
    }

    /// How this episode's world was generated (spacing fallback).
    pub fn generation_info(&self) -> &GenerationInfo {
        &self.info
    }

    /// Smallest centre distance between two UAVs in the world seen so far this episode
    /// (swept within steps), capped at the sensing radius, metres.
    pub fn min_separation_m(&self) -> f32 {
        self.min_separation_m
    }
}
