//! What crashed UAVs hit: the obstacle-collision share of the metrics split by kind (floor,
//! ceiling, side walls, end walls, pillars, balls), and how many of those crashes came in
//! the first seconds of an episode, when the start zones are most crowded.
//!
//! The kind is read at the end of the step the UAV crashed in, from where it and the balls
//! are then (the positions the collision check used): a wall, floor or ceiling within the
//! UAV's radius is that surface (the check tests them at the end of the step); otherwise the
//! nearer of the nearest pillar and ball surface. A swept contact with a ball mid-step is
//! still nearest at the step's end, since a step moves either by at most 0.35 m.

use std::ops::Range;

use crate::env::Env;
use crate::metrics::{run_episode, MetricsAccumulator};
use crate::{Controller, Metrics, ScenarioConfig, SimError};

/// What a UAV hit when it collided with the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CrashKind {
    /// z at its lower bound.
    Floor,
    /// z at its upper bound.
    Ceiling,
    /// A corridor side (y bound).
    SideWall,
    /// A corridor end (x bound).
    EndWall,
    /// A pillar.
    Pillar,
    /// A ball.
    Ball,
}

impl CrashKind {
    /// Every kind, in the CSV's column order.
    pub const ALL: [CrashKind; 6] = [
        CrashKind::Floor,
        CrashKind::Ceiling,
        CrashKind::SideWall,
        CrashKind::EndWall,
        CrashKind::Pillar,
        CrashKind::Ball,
    ];

    /// Column name.
    pub fn name(self) -> &'static str {
        match self {
            CrashKind::Floor => "floor",
            CrashKind::Ceiling => "ceiling",
            CrashKind::SideWall => "side_wall",
            CrashKind::EndWall => "end_wall",
            CrashKind::Pillar => "pillar",
            CrashKind::Ball => "ball",
        }
    }

    /// What UAV `i` of `env` hit, read at the end of the step it crashed in.
    pub fn of(env: &Env, i: usize) -> CrashKind {
        let c = env.config();
        let p = env.positions()[i];
        let r = c.uav_radius_m;
        let (lo, hi) = (c.corridor_min_m, c.corridor_max_m);
        if p[2] - lo[2] <= r {
            return CrashKind::Floor;
        }
        if hi[2] - p[2] <= r {
            return CrashKind::Ceiling;
        }
        if p[1] - lo[1] <= r || hi[1] - p[1] <= r {
            return CrashKind::SideWall;
        }
        if p[0] - lo[0] <= r || hi[0] - p[0] <= r {
            return CrashKind::EndWall;
        }
        let pillar = env
            .pillars()
            .iter()
            .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]) - c.pillar_radius_m)
            .fold(f32::INFINITY, f32::min);
        let ball = env
            .balls()
            .iter()
            .map(|b| {
                let d: f32 = (0..3).map(|a| (p[a] - b.pos_m[a]).powi(2)).sum();
                d.sqrt() - c.ball_radius_m
            })
            .fold(f32::INFINITY, f32::min);
        if pillar <= ball {
            CrashKind::Pillar
        } else {
            CrashKind::Ball
        }
    }
}

/// Steps counted as an episode's start for [`CrashTally::early`]: 2.5 s at 10 Hz, about the
/// time a UAV needs to leave its start zone.
pub const EARLY_STEPS: u32 = 25;

/// Crash counts over episodes, for the UAVs under test (intruders are left out).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CrashTally {
    /// Swarm size.
    pub n_uavs: usize,
    /// Episodes counted.
    pub episodes: u64,
    /// UAVs counted.
    pub uavs: u64,
    /// UAVs that collided with another UAV.
    pub uav_collisions: u64,
    /// UAVs that collided with the world, per kind in [`CrashKind::ALL`] order.
    pub by_kind: [u64; 6],
    /// Of those, the crashes in the first [`EARLY_STEPS`] steps.
    pub early: u64,
}

impl CrashTally {
    /// Column names matching [`CrashTally::csv_row`].
    pub const CSV_HEADER: &'static str = "controller,n_uavs,episodes,uavs,uav_collisions,\
floor,ceiling,side_wall,end_wall,pillar,ball,obstacle_early";

    /// An empty tally.
    pub fn new(n_uavs: usize) -> Self {
        CrashTally {
            n_uavs,
            ..Default::default()
        }
    }

    /// Counts the crashes of the step `env` has just taken (call after every step).
    pub fn observe_step(&mut self, env: &Env) {
        let step = env.step_count();
        for (i, rec) in env.records().iter().enumerate() {
            if env.intruders()[i] || rec.left_at_step != Some(step) || !rec.obstacle_collision {
                continue;
            }
            let k = CrashKind::ALL
                .iter()
                .position(|&k| k == CrashKind::of(env, i))
                .unwrap_or(0);
            self.by_kind[k] += 1;
            self.early += u64::from(step <= EARLY_STEPS);
        }
    }

    /// Counts a finished episode's UAVs and UAV–UAV collisions.
    pub fn finish_episode(&mut self, env: &Env) {
        self.episodes += 1;
        for (i, rec) in env.records().iter().enumerate() {
            if env.intruders()[i] {
                continue;
            }
            self.uavs += 1;
            self.uav_collisions += u64::from(rec.uav_collision);
        }
    }

    /// World collisions of every kind.
    pub fn obstacle_collisions(&self) -> u64 {
        self.by_kind.iter().sum()
    }

    /// The counts under `controller`'s name, as a CSV row.
    pub fn csv_row(&self, controller: &str) -> String {
        let kinds: Vec<String> = self.by_kind.iter().map(u64::to_string).collect();
        format!(
            "{controller},{},{},{},{},{},{}",
            self.n_uavs,
            self.episodes,
            self.uavs,
            self.uav_collisions,
            kinds.join(","),
            self.early
        )
    }
}

/// [`crate::evaluate_seeds`] that also tallies what every crashed UAV hit.
pub fn evaluate_seeds_with_crashes<C: Controller + ?Sized>(
    controller: &mut C,
    config: &ScenarioConfig,
    n_uavs: usize,
    seeds: Range<u64>,
    mut on_episode: impl FnMut(),
) -> Result<(Metrics, CrashTally), SimError> {
    let mut env = Env::new(config.clone(), n_uavs)?;
    let mut acc = MetricsAccumulator::new(n_uavs);
    let mut tally = CrashTally::new(n_uavs);
    for seed in seeds {
        let ep = run_episode(&mut env, controller, seed, |e| {
            if e.step_count() > 0 {
                tally.observe_step(e);
            }
        });
        tally.finish_episode(&env);
        acc.add(&ep);
        on_episode();
    }
    Ok((acc.finish(), tally))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::Baseline;
    use crate::evaluate_seeds;

    /// The tally agrees with the metrics it is run beside: the same UAVs, the same UAV–UAV
    /// collisions, and kinds summing to the obstacle collisions.
    #[test]
    fn the_kinds_add_up_to_the_metrics() {
        let config = ScenarioConfig::pathway_v1();
        let mut ctl = Baseline::Straight.controller();
        let (m, t) = evaluate_seeds_with_crashes(&mut ctl, &config, 8, 0..20, || {}).unwrap();
        let again = evaluate_seeds(&mut ctl, &config, 8, 0..20, |_| {}).unwrap();
        assert_eq!(m, again);
        assert_eq!(t.uavs, m.success.trials);
        assert_eq!(
            t.uav_collisions,
            m.uav_uav_safe.trials - m.uav_uav_safe.successes
        );
        let obstacle = m.uav_obstacle_safe.trials - m.uav_obstacle_safe.successes;
        assert_eq!(t.obstacle_collisions(), obstacle);
        // Flying straight through pillars and balls crashes into both, never the floor.
        let k =
            |kind: CrashKind| t.by_kind[CrashKind::ALL.iter().position(|&x| x == kind).unwrap()];
        assert!(k(CrashKind::Pillar) > 0 && k(CrashKind::Ball) > 0, "{t:?}");
        assert_eq!(k(CrashKind::Floor), 0, "{t:?}");
    }

    /// UAVs flown straight down are counted as floor crashes, the low starters among them in
    /// the first steps.
    #[test]
    fn a_dive_is_a_floor_crash_at_the_start() {
        struct Dive;
        impl Controller for Dive {
            fn commands(&mut self, env: &Env, out: &mut [[f32; 3]]) {
                out.iter_mut()
                    .take(env.n_uavs())
                    .for_each(|c| *c = [0.0, 0.0, -2.0]);
            }
        }
        let config = ScenarioConfig::pathway_v1();
        let (m, t) = evaluate_seeds_with_crashes(&mut Dive, &config, 4, 0..3, || {}).unwrap();
        assert_eq!(m.uav_obstacle_safe.successes, 0);
        assert_eq!(t.by_kind[0], 12, "{t:?}");
        assert!(t.early > 0 && t.early <= 12, "{t:?}");
        assert_eq!(
            t.csv_row("dive"),
            format!("dive,4,3,12,0,12,0,0,0,0,0,{}", t.early)
        );
    }
}
