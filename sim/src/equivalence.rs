//! The fast paths against their brute-force references, on random worlds (proptest).
//!
//! Worlds: up to 200 UAVs, uniform over the corridor, in a tight crowd, or on a half-metre
//! lattice (many exactly equal distances, so the tie-breaking is exercised), some slightly
//! outside the corridor (clamped grid cells); some UAVs not flying, and some that flew this
//! step but have just left (in the grid, not sensed); random balls and pillars; random sensing
//! parameters (including list sizes 0, 1, over 8 and over 16); UAV grids from one cell to
//! 0.3 m cells; random search hints. Motion over the step respects the speed limits, as the
//! integrator guarantees.
//!
//! Checked exactly (ids, order, bits): sensing selection through the grid search and through
//! the step's neighbour lists; sensed entities, minimum separation and proximity gaps of a
//! whole sensing pass; contacts and minimum separation of the swept collision checks.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::collide::{self, CollideScratch, Contact, Start};
use crate::config::ScenarioConfig;
use crate::geometry::{dot, sub, V3};
use crate::grid::{LegacyCells, UavGrid, XIndex};
use crate::sensing::{self, SenseScratch, Sensed};
use crate::view::{Neighbours, World};
use crate::world::Ball;

/// Everything a [`World`] borrows, plus the start of the step.
struct Case {
    config: ScenarioConfig,
    pos: Vec<V3>,
    prev_pos: Vec<V3>,
    vel: Vec<V3>,
    /// Flying during the step (the grid's UAVs).
    alive_pre: Vec<bool>,
    /// Still flying after it (sensed).
    alive_post: Vec<bool>,
    balls: Vec<Ball>,
    prev_ball_pos: Vec<V3>,
    pillars: Vec<[f32; 2]>,
    uav_grid: UavGrid,
    balls_by_x: XIndex,
    pillars_by_x: XIndex,
    legacy_cells: LegacyCells,
    /// Per UAV, a radius for its neighbour list, metres.
    list_radius: Vec<f32>,
    min_sep: f32,
}

impl Case {
    fn world(&self, after_step: bool) -> World<'_> {
        World {
            config: &self.config,
            pos: &self.pos,
            vel: &self.vel,
            alive: if after_step {
                &self.alive_post
            } else {
                &self.alive_pre
            },
            balls: &self.balls,
            pillars: &self.pillars,
            uav_grid: &self.uav_grid,
            balls_by_x: &self.balls_by_x,
            pillars_by_x: &self.pillars_by_x,
            legacy_cells: &self.legacy_cells,
        }
    }

    /// The step's neighbour lists, as the env gathers them.
    fn neighbours(&self) -> Neighbours {
        let w = self.world(false);
        let search = collide::search_radius(w, self.min_sep);
        let mut nb = Neighbours::default();
        nb.gather(w, search, |i| self.list_radius[i].max(search));
        nb
    }
}

/// Random parameters of a case; the rest is drawn from `seed`.
#[derive(Clone, Debug)]
struct Params {
    seed: u64,
    n: usize,
    /// 0 uniform, 1 crowd, 2 lattice.
    layout: u8,
    cell_m: Option<f32>,
    cap_uavs: usize,
    cap_obstacles: usize,
}

fn params() -> impl Strategy<Value = Params> {
    (
        any::<u64>(),
        1usize..200,
        0u8..3,
        prop_oneof![Just(None), (0.3f32..6.0).prop_map(Some)],
        prop_oneof![Just(8usize), 0usize..20],
        prop_oneof![Just(8usize), 0usize..20],
    )
        .prop_map(
            |(seed, n, layout, cell_m, cap_uavs, cap_obstacles)| Params {
                seed,
                n,
                layout,
                cell_m,
                cap_uavs,
                cap_obstacles,
            },
        )
}

fn build(p: &Params) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut config = ScenarioConfig::pathway_v1();
    config.sensing_radius_m = rng.random_range(1.0..6.0);
    config.uav_radius_m = rng.random_range(0.1..0.3);
    config.ball_radius_m = rng.random_range(0.2..0.8);
    config.pillar_radius_m = rng.random_range(0.2..0.6);
    config.max_uavs_sensed = p.cap_uavs;
    config.max_obstacles_sensed = p.cap_obstacles;
    config.reward.proximity_range_m = rng.random_range(0.0..2.0);
    let (lo, hi) = (config.corridor_min_m, config.corridor_max_m);
    let centre: V3 = core::array::from_fn(|a| rng.random_range(lo[a]..hi[a]));
    let spread = rng.random_range(0.3..3.0);
    let mut pos: Vec<V3> = Vec::with_capacity(p.n);
    for _ in 0..p.n {
        let q: V3 = match p.layout {
            0 => core::array::from_fn(|a| rng.random_range(lo[a] - 0.5..hi[a] + 0.5)),
            1 => core::array::from_fn(|a| centre[a] + rng.random_range(-spread..spread)),
            _ => core::array::from_fn(|a| {
                ((centre[a] + rng.random_range(-spread..spread)) * 2.0).round() * 0.5
            }),
        };
        pos.push(q);
    }
    // A few exact duplicates: equal distances to everyone.
    for _ in 0..p.n / 10 {
        let (a, b) = (rng.random_range(0..p.n), rng.random_range(0..p.n));
        pos[a] = pos[b];
    }
    let vel: Vec<V3> = (0..p.n)
        .map(|_| {
            let v: V3 = core::array::from_fn(|_| rng.random_range(-1.0f32..1.0));
            let s = dot(v, v).sqrt().max(1e-6);
            let speed = rng.random_range(0.0..=config.max_speed_mps);
            v.map(|c| c / s * speed)
        })
        .collect();
    let prev_pos: Vec<V3> = (0..p.n)
        .map(|i| core::array::from_fn(|a| pos[i][a] - vel[i][a] * config.dt_s))
        .collect();
    let alive_pre: Vec<bool> = (0..p.n).map(|_| rng.random_bool(0.9)).collect();
    let alive_post: Vec<bool> = alive_pre
        .iter()
        .map(|&a| a && rng.random_bool(0.95))
        .collect();
    let n_balls = rng.random_range(0..10);
    let n_pillars = rng.random_range(0..20);
    config.n_balls = n_balls;
    config.n_pillars = n_pillars;
    let [s0, s1] = config.ball_speed_mps;
    let balls: Vec<Ball> = (0..n_balls)
        .map(|_| {
            let near = rng.random_bool(0.5);
            let pos_m: V3 = core::array::from_fn(|a| {
                if near {
                    centre[a] + rng.random_range(-spread..spread)
                } else {
                    rng.random_range(lo[a]..hi[a])
                }
            });
            let d: V3 = core::array::from_fn(|_| rng.random_range(-1.0f32..1.0));
            let s = dot(d, d).sqrt().max(1e-6);
            let speed = rng.random_range(s0..=s1);
            Ball {
                pos_m,
                vel_mps: d.map(|c| c / s * speed),
            }
        })
        .collect();
    let prev_ball_pos = balls
        .iter()
        .map(|b| core::array::from_fn(|a| b.pos_m[a] - b.vel_mps[a] * config.dt_s))
        .collect();
    let pillars: Vec<[f32; 2]> = (0..n_pillars)
        .map(|_| {
            [
                rng.random_range(lo[0]..hi[0]),
                rng.random_range(lo[1]..hi[1]),
            ]
        })
        .collect();
    let cell = p.cell_m.unwrap_or(1000.0);
    let mut uav_grid = UavGrid::new(lo, hi, [cell; 3]);
    uav_grid.rebuild(
        (0..p.n)
            .filter(|&i| alive_pre[i])
            .map(|i| (i as u32, pos[i])),
    );
    let mut balls_by_x = XIndex::default();
    balls_by_x.rebuild(balls.iter().map(|b| b.pos_m[0]));
    let mut pillars_by_x = XIndex::default();
    pillars_by_x.rebuild(pillars.iter().map(|q| q[0]));
    let legacy_cell_m = (config.sensing_radius_m + config.max_entity_radius_m()) / 2.0;
    let legacy_cells = LegacyCells::new([lo[0], lo[1]], [hi[0], hi[1]], legacy_cell_m);
    let list_radius = (0..p.n)
        .map(|_| match rng.random_range(0..4) {
            0 => f32::INFINITY,
            1 => rng.random_range(0.0..0.5),
            _ => rng.random_range(0.0..6.0),
        })
        .collect();
    let min_sep = match rng.random_range(0..3) {
        0 => config.sensing_radius_m,
        1 => rng.random_range(0.0..0.5),
        _ => rng.random_range(0.0..4.0),
    };
    Case {
        config,
        pos,
        prev_pos,
        vel,
        alive_pre,
        alive_post,
        balls,
        prev_ball_pos,
        pillars,
        uav_grid,
        balls_by_x,
        pillars_by_x,
        legacy_cells,
        list_radius,
        min_sep,
    }
}

/// The proximity gap of UAV `i` by brute force: to the nearest other UAV of the grid.
fn gap_brute_force(c: &Case, i: usize) -> f32 {
    let d2 = (0..c.pos.len())
        .filter(|&k| k != i && c.alive_pre[k])
        .map(|k| {
            let d = sub(c.pos[k], c.pos[i]);
            dot(d, d)
        })
        .fold(f32::INFINITY, f32::min);
    sensing::gap_from(&c.config, d2)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn sensing_selects_exactly_what_brute_force_selects(p in params(), h in 0.0f32..7.0) {
        let c = build(&p);
        let nb = c.neighbours();
        let w = c.world(true);
        for i in (0..p.n).filter(|&i| c.alive_post[i]) {
            let want = sensing::selected_ids_brute_force(w, i);
            prop_assert_eq!(&sensing::selected_ids(w, i, h, None), &want, "search, uav {}", i);
            prop_assert_eq!(&sensing::selected_ids(w, i, h, Some(&nb)), &want, "lists, uav {}", i);
        }
    }

    #[test]
    fn a_sensing_pass_gives_brute_force_entities_separation_and_gaps(p in params()) {
        let c = build(&p);
        let nb = c.neighbours();
        let w = c.world(true);
        let mut hints: Vec<f32> = c.list_radius.iter().map(|r| r - 0.1).collect();
        let mut out = Sensed::new(p.n, 16);
        let mut gaps = vec![-1.0; p.n];
        let prox = c.config.reward.proximity_range_m;
        let gap_reach = 2.0 * c.config.uav_radius_m + prox;
        let ms2 = c.min_sep * c.min_sep;
        let got = sensing::sense_all_from(
            w, &nb, &mut hints, &mut SenseScratch::default(), &mut out, ms2,
            Some((&mut gaps, gap_reach)),
        );
        let mut want = ms2;
        for (i, &gap) in gaps.iter().enumerate() {
            let ents = sensing::sensed_entities_brute_force(w, i);
            prop_assert_eq!(out.of(i), &ents[..], "entities of uav {}", i);
            if !c.alive_post[i] {
                continue;
            }
            if let Some(e) = ents.iter().find(|e| e.kind == dsrnet_runtime::EntityKind::Uav) {
                want = want.min(dot(e.rel_pos_m, e.rel_pos_m));
            }
            let bf = gap_brute_force(&c, i);
            if bf < prox {
                prop_assert_eq!(gap.to_bits(), bf.to_bits(), "gap of uav {}", i);
            } else {
                prop_assert!(gap >= prox - 1e-5, "gap of uav {}: {} vs {}", i, gap, bf);
            }
        }
        prop_assert_eq!(got.to_bits(), want.to_bits());
    }

    #[test]
    fn collision_checks_find_exactly_what_brute_force_finds(p in params()) {
        let c = build(&p);
        let nb = c.neighbours();
        let w = c.world(false);
        let start = Start { pos: &c.prev_pos, ball_pos: &c.prev_ball_pos };
        let mut fast = vec![Contact::default(); p.n];
        let mut slow = vec![Contact::default(); p.n];
        let ms_fast = collide::detect(w, start, &nb, c.min_sep, &mut fast, &mut CollideScratch::default());
        let ms_slow = collide::detect_brute_force(w, start, c.min_sep, &mut slow);
        prop_assert_eq!(fast, slow);
        prop_assert_eq!(ms_fast.to_bits(), ms_slow.to_bits());
    }
}

#[test]
fn crowds_of_1024_agree_with_brute_force() {
    for seed in 0..3 {
        let p = Params {
            seed,
            n: 1024,
            layout: 1 + (seed % 2) as u8,
            cell_m: Some(2.0),
            cap_uavs: 8,
            cap_obstacles: 8,
        };
        let c = build(&p);
        let nb = c.neighbours();
        let w = c.world(true);
        for i in (0..p.n).filter(|&i| c.alive_post[i]).step_by(7) {
            let want = sensing::selected_ids_brute_force(w, i);
            assert_eq!(sensing::selected_ids(w, i, 0.5, Some(&nb)), want);
        }
        let w = c.world(false);
        let start = Start {
            pos: &c.prev_pos,
            ball_pos: &c.prev_ball_pos,
        };
        let mut fast = vec![Contact::default(); p.n];
        let mut slow = vec![Contact::default(); p.n];
        let a = collide::detect(
            w,
            start,
            &nb,
            c.min_sep,
            &mut fast,
            &mut CollideScratch::default(),
        );
        let b = collide::detect_brute_force(w, start, c.min_sep, &mut slow);
        assert_eq!(fast, slow);
        assert_eq!(a.to_bits(), b.to_bits());
        assert!(
            fast.iter().any(|c| c.uav),
            "a crowd this dense has collisions"
        );
    }
}
