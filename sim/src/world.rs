//! Episode generation: pillars, balls, starts and goals by seeded rejection sampling.
//!
//! Everything is drawn from one `ChaCha8Rng::seed_from_u64(seed)` in a fixed order (pillars,
//! balls, west starts, east starts, goals in UAV order), so a seed names one world.
//!
//! **Bounded retries and the fallback.** Each point gets `placement_attempts` uniform draws
//! in its zone. If a point cannot be placed at the required spacing, the whole group is drawn
//! again with the spacing multiplied by 0.9, down to a floor (UAVs: `2·radius + 0.1` m, so no
//! two start in contact; pillars: their diameter). If even the floor fails, the group is
//! placed on a shuffled lattice with the floor spacing, which always fits because
//! [`lattice_capacity`] is checked when the environment is built. At `pathway-v1` sizes up to
//! 32 UAVs (16 per 3 × 11 × 5 m start zone) the first pass always succeeds in practice, so the
//! 1.0 m spacing holds exactly; at 128 and 256 UAVs the spacing may be relaxed, and
//! [`GenerationInfo`] records the spacing actually used.

use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::ScenarioConfig;
use crate::geometry::{sub, V3};

/// A dynamic ball: moves in straight lines, reflecting off its box; ignores UAVs and pillars.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    /// Centre, metres.
    pub pos_m: [f32; 3],
    /// Velocity, m/s.
    pub vel_mps: [f32; 3],
}

/// How the world of the current episode was generated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GenerationInfo {
    /// Spacing used between start positions at the west and the east end, metres
    /// (`start_spacing_m` unless the fallback relaxed it).
    pub start_spacing_m: [f32; 2],
    /// Spacing used between pillar axes, metres.
    pub pillar_spacing_m: f32,
    /// Whether any group had to be placed on the lattice.
    pub lattice_fallback: bool,
}

/// An axis-aligned box points are drawn from (a flat axis has `lo == hi`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Zone {
    pub lo: V3,
    pub hi: V3,
}

/// Everything generated for one episode.
pub(crate) struct Generated {
    pub pillars: Vec<[f32; 2]>,
    pub balls: Vec<Ball>,
    pub starts: Vec<V3>,
    pub goals: Vec<V3>,
    pub info: GenerationInfo,
}

/// The start (and goal) zone at one end: `west` selects the west end.
pub(crate) fn end_zone(c: &ScenarioConfig, west: bool) -> Zone {
    let x = if west {
        c.west_zone_x_m
    } else {
        c.east_zone_x_m
    };
    let m = c.zone_margin_m;
    Zone {
        lo: [x[0], c.corridor_min_m[1] + m, c.corridor_min_m[2] + m],
        hi: [x[1], c.corridor_max_m[1] - m, c.corridor_max_m[2] - m],
    }
}

fn pillar_zone(c: &ScenarioConfig) -> Zone {
    let m = c.pillar_wall_margin_m;
    Zone {
        lo: [c.pillar_zone_x_m[0], c.corridor_min_m[1] + m, 0.0],
        hi: [c.pillar_zone_x_m[1], c.corridor_max_m[1] - m, 0.0],
    }
}

/// Smallest spacing the fallback relaxes start positions to, metres.
pub(crate) fn start_spacing_floor_m(c: &ScenarioConfig) -> f32 {
    (2.0 * c.uav_radius_m + 0.1).min(c.start_spacing_m)
}

fn pillar_spacing_floor_m(c: &ScenarioConfig) -> f32 {
    (2.0 * c.pillar_radius_m).min(c.pillar_spacing_m)
}

/// Number of lattice points with spacing `s` in `zone` (the fallback's capacity).
pub(crate) fn lattice_capacity(zone: Zone, s: f32) -> usize {
    (0..3)
        .map(|a| ((zone.hi[a] - zone.lo[a]) / s).floor() as usize + 1)
        .product()
}

/// Whether the fallback can always place the UAVs and pillars of `c` for `n_uavs`.
pub(crate) fn fits(c: &ScenarioConfig, n_uavs: usize) -> bool {
    let per_side = n_uavs.div_ceil(2);
    let s = start_spacing_floor_m(c);
    lattice_capacity(end_zone(c, true), s) >= per_side
        && lattice_capacity(end_zone(c, false), s) >= per_side
        && (c.n_pillars == 0
            || lattice_capacity(pillar_zone(c), pillar_spacing_floor_m(c).max(1e-3)) >= c.n_pillars)
}

fn draw(rng: &mut ChaCha8Rng, z: Zone) -> V3 {
    core::array::from_fn(|a| {
        if z.hi[a] > z.lo[a] {
            rng.random_range(z.lo[a]..=z.hi[a])
        } else {
            z.lo[a]
        }
    })
}

fn far_enough(p: V3, placed: &[V3], s: f32) -> bool {
    placed.iter().all(|q| {
        let d = sub(p, *q);
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= s * s
    })
}

/// One rejection-sampling pass; `None` when some point found no free spot.
fn try_place(rng: &mut ChaCha8Rng, n: usize, z: Zone, s: f32, attempts: u32) -> Option<Vec<V3>> {
    let mut placed = Vec::with_capacity(n);
    for _ in 0..n {
        let p = (0..attempts)
            .map(|_| draw(rng, z))
            .find(|p| far_enough(*p, &placed, s))?;
        placed.push(p);
    }
    Some(placed)
}

fn lattice(rng: &mut ChaCha8Rng, n: usize, z: Zone, s: f32) -> Vec<V3> {
    let counts: [usize; 3] =
        core::array::from_fn(|a| ((z.hi[a] - z.lo[a]) / s).floor() as usize + 1);
    let mut pts = Vec::with_capacity(counts.iter().product());
    for i in 0..counts[0] {
        for j in 0..counts[1] {
            for k in 0..counts[2] {
                pts.push([
                    z.lo[0] + i as f32 * s,
                    z.lo[1] + j as f32 * s,
                    z.lo[2] + k as f32 * s,
                ]);
            }
        }
    }
    pts.shuffle(rng);
    pts.truncate(n);
    pts
}

/// Places `n` points at least `spacing` apart, relaxing as the module doc says.
/// Returns the points, the spacing used, and whether the lattice was needed.
fn place(
    rng: &mut ChaCha8Rng,
    n: usize,
    z: Zone,
    spacing: f32,
    floor: f32,
    attempts: u32,
) -> (Vec<V3>, f32, bool) {
    let mut s = spacing;
    loop {
        if let Some(p) = try_place(rng, n, z, s, attempts) {
            return (p, s, false);
        }
        if s <= floor {
            return (lattice(rng, n, z, floor), floor, true);
        }
        s = (s * 0.9).max(floor);
    }
}

fn random_ball(rng: &mut ChaCha8Rng, c: &ScenarioConfig) -> Ball {
    let r = c.ball_radius_m;
    let z = Zone {
        lo: [
            c.ball_zone_x_m[0] + r,
            c.corridor_min_m[1] + r,
            c.corridor_min_m[2] + r,
        ],
        hi: [
            c.ball_zone_x_m[1] - r,
            c.corridor_max_m[1] - r,
            c.corridor_max_m[2] - r,
        ],
    };
    let pos = draw(rng, z);
    // Uniform direction on the sphere: uniform height and uniform longitude.
    let cz: f32 = rng.random_range(-1.0..=1.0);
    let lon: f32 = rng.random_range(0.0..core::f32::consts::TAU);
    let ring = (1.0 - cz * cz).max(0.0).sqrt();
    let [s0, s1] = c.ball_speed_mps;
    let speed = if s1 > s0 {
        rng.random_range(s0..=s1)
    } else {
        s0
    };
    Ball {
        pos_m: pos,
        vel_mps: [
            ring * lon.cos() * speed,
            ring * lon.sin() * speed,
            cz * speed,
        ],
    }
}

/// Generates the world of episode `seed`. `c` must be valid and `fits(c, n_uavs)`.
pub(crate) fn generate(c: &ScenarioConfig, n_uavs: usize, rng: &mut ChaCha8Rng) -> Generated {
    let (pillar_pts, pillar_s, lat_p) = place(
        rng,
        c.n_pillars,
        pillar_zone(c),
        c.pillar_spacing_m,
        pillar_spacing_floor_m(c),
        c.placement_attempts,
    );
    let pillars = pillar_pts.iter().map(|p| [p[0], p[1]]).collect();
    let balls = (0..c.n_balls).map(|_| random_ball(rng, c)).collect();

    let n_west = n_uavs.div_ceil(2);
    let n_east = n_uavs / 2;
    let floor = start_spacing_floor_m(c);
    let (west, s_w, lat_w) = place(
        rng,
        n_west,
        end_zone(c, true),
        c.start_spacing_m,
        floor,
        c.placement_attempts,
    );
    let (east, s_e, lat_e) = place(
        rng,
        n_east,
        end_zone(c, false),
        c.start_spacing_m,
        floor,
        c.placement_attempts,
    );
    let starts: Vec<V3> = (0..n_uavs)
        .map(|i| if i % 2 == 0 { west[i / 2] } else { east[i / 2] })
        .collect();
    let goals = (0..n_uavs)
        .map(|i| draw(rng, end_zone(c, i % 2 == 1)))
        .collect();
    Generated {
        pillars,
        balls,
        starts,
        goals,
        info: GenerationInfo {
            start_spacing_m: [s_w, s_e],
            pillar_spacing_m: pillar_s,
            lattice_fallback: lat_p || lat_w || lat_e,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn min_spacing(pts: &[V3]) -> f32 {
        let mut m = f32::INFINITY;
        for (i, p) in pts.iter().enumerate() {
            for q in &pts[i + 1..] {
                let d = sub(*p, *q);
                m = m.min((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
            }
        }
        m
    }

    #[test]
    fn pathway_v1_worlds_meet_the_spec_at_32() {
        let c = ScenarioConfig::pathway_v1();
        for seed in 0..30 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let g = generate(&c, 32, &mut rng);
            assert_eq!(g.info.start_spacing_m, [1.0, 1.0]);
            assert!(!g.info.lattice_fallback);
            assert_eq!(g.pillars.len(), 12);
            assert_eq!(g.balls.len(), 6);
            let west: Vec<V3> = g.starts.iter().step_by(2).copied().collect();
            let east: Vec<V3> = g.starts.iter().skip(1).step_by(2).copied().collect();
            assert!(min_spacing(&west) >= 1.0 && min_spacing(&east) >= 1.0);
            for (i, (s, goal)) in g.starts.iter().zip(&g.goals).enumerate() {
                let (sx, gx) = if i % 2 == 0 {
                    ([1.0, 4.0], [36.0, 39.0])
                } else {
                    ([36.0, 39.0], [1.0, 4.0])
                };
                assert!(s[0] >= sx[0] && s[0] <= sx[1] && goal[0] >= gx[0] && goal[0] <= gx[1]);
                for p in [s, goal] {
                    assert!(p[1].abs() <= 5.5 && p[2] >= 0.5 && p[2] <= 5.5);
                }
            }
            let pp: Vec<V3> = g.pillars.iter().map(|p| [p[0], p[1], 0.0]).collect();
            assert!(min_spacing(&pp) >= 2.5);
            for b in &g.balls {
                let v = b.vel_mps;
                let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                assert!((0.5 - 1e-5..=1.5 + 1e-5).contains(&s));
                assert!(b.pos_m[0] >= 8.5 && b.pos_m[0] <= 31.5);
            }
        }
    }

    #[test]
    fn crowded_generation_terminates_and_keeps_starts_apart() {
        let c = ScenarioConfig::pathway_v1();
        for n in [128, 256] {
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let g = generate(&c, n, &mut rng);
            assert_eq!(g.starts.len(), n);
            let west: Vec<V3> = g.starts.iter().step_by(2).copied().collect();
            let s = g.info.start_spacing_m[0];
            assert!(s >= start_spacing_floor_m(&c));
            assert!(min_spacing(&west) >= s - 1e-4, "n = {n}");
        }
    }
}
