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

use dsrnet_runtime::{Action, Entity, EntityKind, Observation, OwnState};

use crate::collide::{self, CollideScratch, Contact, Start};
use crate::config::ScenarioConfig;
use crate::error::SimError;
use crate::faults::SensingFaults;
use crate::geometry::{add, clamp_norm, norm, scale, sub, V3};
use crate::grid::{LegacyCells, UavGrid, XIndex};
use crate::intruders;
use crate::sensing::{self, SenseScratch, Sensed, HINT_UNKNOWN};
use crate::streams::{episode_rng, EpisodeStream};
use crate::view::{Neighbours, World};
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
    /// UAVs in the world at the end of the step's motion (rebuilt every step).
    pub(crate) uav_grid: UavGrid,
    /// Balls by x (rebuilt every step) and pillars by x (at every reset).
    pub(crate) balls_by_x: XIndex,
    pub(crate) pillars_by_x: XIndex,
    /// The former UAV grid's columns (the minimum-separation rule, see `collide`).
    legacy_cells: LegacyCells,
    /// This step's neighbour lists (collision checks and sensing).
    pub(crate) neighbours: Neighbours,
    /// Per UAV: the search hint of `sensing` (last full list's farthest UAV, ∞ or unknown).
    pub(crate) sense_hint_m: Vec<f32>,
    /// Sensed entities of every UAV (exact; what the UAVs observe unless `faults`).
    pub(crate) sensed: Sensed,
    /// The robustness presets' sensing faults; `None` when the scenario has none.
    faults: Option<SensingFaults>,
    /// Which UAVs are intruders this episode (all false without intruders).
    intruder: Vec<bool>,
    pub(crate) prev_pos: Vec<V3>,
    pub(crate) prev_ball_pos: Vec<V3>,
    /// This step's contacts per UAV.
    contacts: Vec<Contact>,
    /// Surface gap to the nearest other UAV at the end of the step (proximity reward); only
    /// meaningful below the proximity range.
    pub(crate) nearest_gap_m: Vec<f32>,
    pub(crate) min_separation_m: f32,
    cmd_scratch: Vec<V3>,
    sense_scratch: SenseScratch,
    collide_scratch: CollideScratch,
}

/// Builds a [`World`] from an env's fields (a macro, so the other fields stay borrowable).
macro_rules! world {
    ($env:expr) => {
        World {
            config: &$env.config,
            pos: &$env.pos,
            vel: &$env.vel,
            alive: &$env.alive,
            balls: &$env.balls,
            pillars: &$env.pillars,
            uav_grid: &$env.uav_grid,
            balls_by_x: &$env.balls_by_x,
            pillars_by_x: &$env.pillars_by_x,
            legacy_cells: &$env.legacy_cells,
        }
    };
}

/// Sides of the UAV grid's cells for `n_uavs` UAVs: cubes of [`UAV_CELL_VOLUME_SHARE`] times
/// the corridor volume per UAV, between 0.5 m and the sensing reach. Up to
/// [`ONE_CELL_SWARM`] UAVs, one cell holding the whole corridor: a query then scans every UAV,
/// which is cheaper than the cell arithmetic for so few.
///
/// A query costs per row of cells it meets (one slice each) and per UAV in those rows; in a
/// crowd a UAV's sensed neighbours are within about a metre, so a few large cells beat many
/// small ones (measured on the `sim_step` state at N = 128 and 1024).
fn uav_cell_m(c: &ScenarioConfig, n_uavs: usize) -> [f32; 3] {
    let extent: [f32; 3] = core::array::from_fn(|a| c.corridor_max_m[a] - c.corridor_min_m[a]);
    if n_uavs <= ONE_CELL_SWARM {
        return extent.map(|e| e.max(1.0));
    }
    let volume: f32 = extent.iter().product();
    let reach = c.sensing_radius_m + c.uav_radius_m;
    let side = (UAV_CELL_VOLUME_SHARE * volume / n_uavs as f32)
        .cbrt()
        .clamp(0.5_f32.min(reach), reach);
    [side; 3]
}

/// A UAV grid cell's volume as a multiple of the corridor volume per UAV (see [`uav_cell_m`]).
const UAV_CELL_VOLUME_SHARE: f32 = 3.0;

/// Swarms up to this size get a one-cell UAV grid (see [`uav_cell_m`]).
const ONE_CELL_SWARM: usize = 64;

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
        // The former UAV grid's cells, for the minimum-separation rule.
        let legacy_cell_m = (c.sensing_radius_m + c.max_entity_radius_m()) / 2.0;
        let legacy_cells = LegacyCells::new(
            [c.corridor_min_m[0], c.corridor_min_m[1]],
            [c.corridor_max_m[0], c.corridor_max_m[1]],
            legacy_cell_m,
        );
        let uav_grid = UavGrid::new(c.corridor_min_m, c.corridor_max_m, uav_cell_m(c, n_uavs));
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
            uav_grid,
            balls_by_x: XIndex::default(),
            pillars_by_x: XIndex::default(),
            legacy_cells,
            neighbours: Neighbours::default(),
            sense_hint_m: vec![HINT_UNKNOWN; n_uavs],
            sensed: Sensed::new(n_uavs, cap),
            faults: SensingFaults::new(&config.robustness, n_uavs, cap),
            intruder: vec![false; n_uavs],
            prev_pos: vec![[0.0; 3]; n_uavs],
            prev_ball_pos: Vec::new(),
            contacts: vec![Contact::default(); n_uavs],
            nearest_gap_m: vec![f32::INFINITY; n_uavs],
            min_separation_m: 0.0,
            cmd_scratch: vec![[0.0; 3]; n_uavs],
            sense_scratch: SenseScratch::default(),
            collide_scratch: CollideScratch::default(),
            config,
        };
        env.reset(0);
        Ok(env)
    }

    /// Starts the episode of `seed`: same seed, same world (evaluation uses seeds `0..E`,
    /// training seeds ≥ 1,000,000). The intruders and the sensing noise have streams of their
    /// own ([`EpisodeStream`]), so they never change the world of a seed.
    pub fn reset(&mut self, seed: u64) {
        let mut rng = episode_rng(seed, EpisodeStream::World);
        let g = world::generate(&self.config, self.n, &mut rng);
        self.seed = seed;
        self.pos = g.starts;
        self.goal = g.goals;
        self.vel.iter_mut().for_each(|v| *v = [0.0; 3]);
        self.prev_pos.clone_from(&self.pos);
        self.balls = g.balls;
        self.prev_ball_pos = self.balls.iter().map(|b| b.pos_m).collect();
        self.pillars = g.pillars;
        self.pillars_by_x.rebuild(self.pillars.iter().map(|p| p[0]));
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
        self.sense_hint_m.iter_mut().for_each(|h| *h = HINT_UNKNOWN);
        intruders::choose(
            self.config.robustness.intruder_fraction,
            seed,
            &mut self.intruder,
        );
        if let Some(f) = &mut self.faults {
            f.reset(seed);
        }
        self.rebuild_grid();
        self.sense_all();
        self.deliver_observations();
    }

    /// Builds what the UAVs observe from this step's sensing when the scenario has sensing
    /// faults (`faults`); without them the observations are the sensed entities themselves.
    fn deliver_observations(&mut self) {
        if let Some(f) = &mut self.faults {
            f.deliver(&self.sensed, self.step, &self.alive);
        }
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
    /// tracked under the acceleration limit. Commands of UAVs not flying are ignored, and so
    /// are those of intruders, which fly straight at their goal ([`Env::flown_command`]).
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
        self.detect_collisions();
        self.step += 1;
        self.settle(&mut events);
        let flying = self.alive.iter().any(|a| *a);
        self.timed_out = flying && self.step >= self.config.max_steps;
        self.done = !flying || self.timed_out;
        self.sense_and_measure_gaps(&events);
        self.deliver_observations();
        let team_reward = self.reward(&mut events);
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
    pub(crate) fn integrate(&mut self, commands_mps: &[[f32; 3]]) {
        let c = &self.config;
        let dv_max = c.max_accel_mps2 * c.dt_s;
        self.prev_pos.clone_from(&self.pos);
        for i in 0..self.n {
            if !self.alive[i] {
                continue;
            }
            let cmd = clamp_norm(self.flown_command(i, commands_mps[i]), c.max_speed_mps);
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

    /// The command UAV `i` flies when the controller asks for `requested_mps`: the request,
    /// or for an intruder the straight baseline's command, whatever was requested.
    pub fn flown_command(&self, i: usize, requested_mps: [f32; 3]) -> [f32; 3] {
        if self.intruder[i] {
            intruders::command(&self.own_state(i), self.config.max_speed_mps)
        } else {
            requested_mps
        }
    }

    /// Rebuilds the UAV grid from the UAVs in the world and the ball index.
    pub(crate) fn rebuild_grid(&mut self) {
        let (pos, alive) = (&self.pos, &self.alive);
        self.uav_grid.rebuild(
            (0..self.n)
                .filter(|&i| alive[i])
                .map(|i| (i as u32, pos[i])),
        );
        self.balls_by_x
            .rebuild(self.balls.iter().map(|b| b.pos_m[0]));
    }

    /// Gathers the step's neighbour lists (wide enough for the collision checks and, as far
    /// as the hints tell, for sensing), marks this step's contacts in `self.contacts` and
    /// lowers the minimum separation.
    fn detect_collisions(&mut self) {
        let w = world!(self);
        let search = collide::search_radius(w, self.min_separation_m);
        let hints = &self.sense_hint_m;
        self.neighbours
            .gather(w, search, |i| sensing::list_radius(w, hints[i]).max(search));
        let start = Start {
            pos: &self.prev_pos,
            ball_pos: &self.prev_ball_pos,
        };
        self.min_separation_m = collide::detect(
            w,
            start,
            &self.neighbours,
            self.min_separation_m,
            &mut self.contacts,
            &mut self.collide_scratch,
        );
    }

    /// Applies crashes and arrivals; leaves in `events[i].reward` each leaving or flying UAV's
    /// reward without the proximity term (see [`Env::reward`]).
    #[allow(clippy::needless_range_loop)]
    fn settle(&mut self, events: &mut [UavEvent]) {
        let c = &self.config;
        let w = &c.reward;
        for i in 0..self.n {
            if !self.alive[i] {
                continue;
            }
            let e = &mut events[i];
            e.uav_collision = self.contacts[i].uav;
            e.obstacle_collision = self.contacts[i].obstacle;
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
            } else if after <= c.arrival_radius_m {
                e.arrived = true;
                rec.status = UavStatus::Arrived;
                rec.left_at_step = Some(self.step);
                self.alive[i] = false;
                r += w.arrival_bonus;
            }
            e.reward = r;
        }
    }

    /// Senses for the UAVs still flying and measures every non-crashed UAV's gap to its
    /// nearest neighbour among the UAVs that flew this step (the grid's), for the reward.
    fn sense_and_measure_gaps(&mut self, events: &[UavEvent]) {
        let c = &self.config;
        // Every pair with a gap below the proximity range is within this centre distance.
        let gap_reach = 2.0 * c.uav_radius_m + c.reward.proximity_range_m;
        // Without a proximity term the gaps are never read.
        let measure = c.reward.proximity_range_m > 0.0;
        let min_sep2 = self.min_separation_m * self.min_separation_m;
        let min_sep2 = sensing::sense_all_from(
            world!(self),
            &self.neighbours,
            &mut self.sense_hint_m,
            &mut self.sense_scratch,
            &mut self.sensed,
            min_sep2,
            measure.then_some((&mut self.nearest_gap_m[..], gap_reach)),
        );
        self.min_separation_m = self.min_separation_m.min(min_sep2.sqrt());
        let w = world!(self);
        for (i, e) in events.iter().enumerate() {
            if measure && e.arrived {
                // Its list holds every UAV within its radius; beyond that, search.
                let (near, radius) = self.neighbours.of(i);
                let d2 = near.iter().fold(f32::INFINITY, |m, e| m.min(e.1));
                let d2 = if d2 <= radius * radius || radius >= gap_reach {
                    d2
                } else {
                    sensing::nearest_in_grid2(w, i, gap_reach)
                };
                self.nearest_gap_m[i] = sensing::gap_from(w.config, d2);
            }
        }
    }

    /// Adds the proximity term to the reward of each UAV that flew this step and did not
    /// crash; returns the team reward.
    fn reward(&self, events: &mut [UavEvent]) -> f32 {
        let w = &self.config.reward;
        let mut total = 0.0;
        for (i, e) in events.iter_mut().enumerate() {
            let flew = self.alive[i] || e.arrived || e.crashed();
            if !flew {
                continue;
            }
            if !e.crashed() {
                let gap = self.nearest_gap_m[i];
                if w.proximity_range_m > 0.0 && gap < w.proximity_range_m {
                    e.reward -= w.proximity_penalty * (1.0 - gap.max(0.0) / w.proximity_range_m);
                }
            }
            // A UAV that arrived has no sensed entities left; one that crashed paid already.
            let range = w.obstacle_proximity_range_m;
            if self.alive[i] && w.obstacle_proximity_penalty > 0.0 && range > 0.0 {
                let gap = self.obstacle_gap_m(i);
                if gap < range {
                    e.reward -= w.obstacle_proximity_penalty * (1.0 - gap.max(0.0) / range);
                }
            }
            total += e.reward;
        }
        total / self.n as f32
    }

    /// Surface gap of flying UAV `i` to the nearest obstacle surface, metres: the nearest of
    /// the corridor's six faces and of its sensed pillars and balls (exact sensing, not the
    /// scenario's faults). Sensing reaches 5 m in `pathway-v1`, far beyond any shaping range,
    /// so the nearest obstacle within the range is always among those sensed.
    pub fn obstacle_gap_m(&self, i: usize) -> f32 {
        let r = self.config.uav_radius_m;
        let walls = self
            .own_state(i)
            .wall_clearance_m
            .iter()
            .fold(f32::INFINITY, |m, c| m.min(c - r));
        self.sensed
            .of(i)
            .iter()
            .filter(|e| e.kind != EntityKind::Uav)
            .map(|e| norm(e.rel_pos_m) - e.radius_m - r)
            .fold(walls, f32::min)
    }

    /// Refills every flying UAV's sensed entities and lowers the minimum separation by them.
    pub(crate) fn sense_all(&mut self) {
        let min_sep2 = self.min_separation_m * self.min_separation_m;
        let min_sep2 = sensing::sense_all_searching(
            world!(self),
            &mut self.sense_hint_m,
            &mut self.sense_scratch,
            &mut self.sensed,
            min_sep2,
        );
        self.min_separation_m = self.min_separation_m.min(min_sep2.sqrt());
    }

    /// Reference implementation of sensing: scans every UAV, ball and pillar without the grid.
    /// Returns exactly what [`Env::observation`] holds for UAV `i` (tested on random worlds).
    pub fn sensed_entities_brute_force(&self, i: usize) -> Vec<Entity> {
        sensing::sensed_entities_brute_force(world!(self), i)
    }

    /// The world as sensing and the collision checks see it.
    #[cfg(test)]
    pub(crate) fn world(&self) -> World<'_> {
        world!(self)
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
    /// after every reset and step. Under a scenario's sensing faults (latency, noise: see
    /// [`crate::Robustness`]) the entities are the corrupted ones; this is the input every
    /// controller gets.
    pub fn observation(&self, i: usize) -> Observation<'_> {
        let entities = match &self.faults {
            Some(f) => f.of(i),
            None => self.sensed.of(i),
        };
        Observation {
            own: self.own_state(i),
            entities,
        }
    }

    /// UAV `i`'s observation without the scenario's sensing faults: what it would observe
    /// with exact, current sensing (equal to [`Env::observation`] when there are none).
    pub fn clean_observation(&self, i: usize) -> Observation<'_> {
        Observation {
            own: self.own_state(i),
            entities: self.sensed.of(i),
        }
    }

    /// Which UAVs are intruders this episode, indexed by UAV (all false unless the scenario
    /// has intruders; see [`crate::Robustness::intruder_fraction`]).
    pub fn intruders(&self) -> &[bool] {
        &self.intruder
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
