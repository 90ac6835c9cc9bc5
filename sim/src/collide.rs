//! Swept collision checks for one step (positions move linearly from `prev_pos` to `pos`).
//!
//! - UAV–UAV: closest approach of the two centres over the step ≤ 2 · UAV radius.
//! - UAV–ball: closest approach of UAV centre and ball centre (the ball moving along the chord
//!   of its step, exact except in a step where it bounces) ≤ UAV radius + ball radius.
//! - UAV–pillar: horizontal closest approach to the axis ≤ UAV radius + pillar radius
//!   (pillars span floor to ceiling).
//! - UAV–wall: clearance to any face ≤ UAV radius at the end of the step (the distance to a
//!   plane along a straight path is smallest at an end, and the start was checked last step).
//!
//! The same pass lowers the episode's minimum separation by the pairs' swept closest approach.
//! It keeps the rule of the simulator the benchmark tables were made with: a pair counts when
//! the later UAV's end position lies in the *legacy neighbourhood* of the earlier one (the
//! former UAV grid's 2.75 m columns overlapping the square of half-width `legacy_reach`
//! around it; always true for pairs closer than 1.4 m), and pairs are applied in that grid's
//! order (by earlier UAV, then the later one's column row, column, index). Only pairs closer
//! than the current minimum can change it, and those end within the minimum plus what two
//! UAVs can close in a step ([`search_radius`]); the few found are replayed in that order.
//!
//! UAV pairs come from the step's [`Neighbours`] lists, which must reach [`search_radius`];
//! obstacles from the x-sorted indexes. Everything reads a borrowed [`World`] (broad phases
//! built from the end-of-step positions, `alive` = the UAVs flying during the step);
//! [`detect_brute_force`] is the reference that [`detect`] is tested against.

use crate::geometry::{sub, swept_min_dist2, swept_min_dist2_xy, V3};
use crate::view::{Neighbours, World};

/// What UAV `i` touched this step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Contact {
    /// Another UAV.
    pub uav: bool,
    /// A pillar, ball, wall, floor or ceiling.
    pub obstacle: bool,
}

/// Where the UAVs and balls were at the start of the step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Start<'a> {
    pub pos: &'a [V3],
    pub ball_pos: &'a [V3],
}

/// A pair that may lower the minimum separation, keyed by the legacy visiting order.
#[derive(Clone, Copy, Debug)]
struct SepPair {
    order: (u32, u32, u32, u32),
    m2: f32,
}

/// Reusable buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct CollideScratch {
    pairs: Vec<SepPair>,
}

/// The constants of one configuration's checks.
struct Limits {
    r: f32,
    uav2: f32,
    ball2: f32,
    pillar2: f32,
    obstacle_reach: f32,
    legacy_reach: f32,
    /// Bound on how much two UAVs' relative position changes in one step, metres.
    step_m: f32,
}

impl Limits {
    fn of(w: World<'_>) -> Self {
        let c = w.config;
        let r = c.uav_radius_m;
        let ball_speed = if c.n_balls > 0 {
            c.ball_speed_mps[1]
        } else {
            0.0
        };
        Limits {
            r,
            uav2: (2.0 * r) * (2.0 * r),
            ball2: (r + c.ball_radius_m) * (r + c.ball_radius_m),
            pillar2: (r + c.pillar_radius_m) * (r + c.pillar_radius_m),
            // Anything that can touch UAV i this step ends within this horizontal distance.
            obstacle_reach: r
                + c.ball_radius_m.max(c.pillar_radius_m)
                + (c.max_speed_mps + ball_speed) * c.dt_s
                + 1e-3,
            // The former UAV grid's query reach (it also covered the proximity reward).
            legacy_reach: (2.0 * r + 2.0 * c.max_speed_mps * c.dt_s)
                .max(2.0 * r + c.reward.proximity_range_m)
                + 1e-3,
            // Speeds are capped at max_speed; the margin covers rounding in positions up to
            // the corridor's size (ulp(40 m) ≈ 4e-6 m) many times over.
            step_m: 2.0 * c.max_speed_mps * c.dt_s * (1.0 + 1e-4) + 1e-3,
        }
    }
}

/// Every pair that collides this step, or comes closer than `min_sep` during it, ends within
/// this centre distance (its relative position moves by at most two UAVs' steps).
pub(crate) fn search_radius(w: World<'_>, min_sep: f32) -> f32 {
    let lim = Limits::of(w);
    (2.0 * lim.r).max(min_sep) + lim.step_m
}

/// Whether UAV `k`'s end position is in UAV `i`'s legacy neighbourhood; with its order key.
#[inline]
fn legacy_order(w: World<'_>, lim: &Limits, i: usize, k: usize) -> Option<(u32, u32, u32, u32)> {
    let [[x0, x1], [y0, y1]] = w.legacy_cells.cell_range(w.pos[i], lim.legacy_reach);
    let [cx, cy] = w.legacy_cells.cell_of(w.pos[k]);
    ((x0..=x1).contains(&cx) && (y0..=y1).contains(&cy))
        .then_some((i as u32, cy as u32, cx as u32, k as u32))
}

/// One step's checks: the world at its end, its start, the limits, the minimum so far.
struct Checks<'a> {
    w: World<'a>,
    s: Start<'a>,
    lim: Limits,
    /// The minimum separation before this step, squared.
    ms2: f32,
}

impl<'a> Checks<'a> {
    fn new(w: World<'a>, s: Start<'a>, min_sep: f32) -> Self {
        Checks {
            w,
            s,
            lim: Limits::of(w),
            ms2: min_sep * min_sep,
        }
    }

    /// Handles pair `i < k`: contact flags, and a candidate for the minimum separation.
    #[inline(always)]
    fn pair(&self, i: usize, k: usize, contacts: &mut [Contact], pairs: &mut Vec<SepPair>) {
        let (w, s) = (self.w, self.s);
        // Closest approach over the step, in the former code's operand order.
        let p0 = s.pos[i];
        let disp = sub(w.pos[i], p0);
        let rel0 = sub(s.pos[k], p0);
        let d = sub(sub(w.pos[k], s.pos[k]), disp);
        let m2 = swept_min_dist2(rel0, d);
        if m2 <= self.lim.uav2 {
            contacts[i].uav = true;
            contacts[k].uav = true;
        }
        if m2 < self.ms2 {
            if let Some(order) = legacy_order(w, &self.lim, i, k) {
                pairs.push(SepPair { order, m2 });
            }
        }
    }

    /// Whether UAV `i` touches ball `k` this step.
    #[inline(always)]
    fn ball_hit(&self, i: usize, k: usize) -> bool {
        let (w, s) = (self.w, self.s);
        let p0 = s.pos[i];
        let disp = sub(w.pos[i], p0);
        let rel0 = sub(s.ball_pos[k], p0);
        let d = sub(sub(w.balls[k].pos_m, s.ball_pos[k]), disp);
        swept_min_dist2(rel0, d) <= self.lim.ball2
    }

    /// Whether UAV `i` touches pillar `k` this step.
    #[inline(always)]
    fn pillar_hit(&self, i: usize, k: usize) -> bool {
        let (w, s) = (self.w, self.s);
        let p0 = s.pos[i];
        let disp = sub(w.pos[i], p0);
        let rel0 = [w.pillars[k][0] - p0[0], w.pillars[k][1] - p0[1]];
        swept_min_dist2_xy(rel0, [-disp[0], -disp[1]]) <= self.lim.pillar2
    }

    /// Whether UAV `i` touches a wall, the floor or the ceiling at the end of the step.
    fn touches_wall(&self, i: usize) -> bool {
        let c = self.w.config;
        let (lo, hi, r) = (c.corridor_min_m, c.corridor_max_m, self.lim.r);
        let p1 = self.w.pos[i];
        (0..3).any(|a| p1[a] - lo[a] <= r || hi[a] - p1[a] <= r)
    }
}

/// Applies the candidate pairs to the minimum separation in the legacy order.
fn replay(pairs: &mut [SepPair], mut min_sep: f32, cap_m: f32) -> f32 {
    pairs.sort_unstable_by_key(|p| p.order);
    for p in pairs.iter() {
        if p.m2 < min_sep * min_sep {
            min_sep = p.m2.sqrt().min(cap_m);
        }
    }
    min_sep
}

/// Writes this step's contacts (one per UAV, all false for UAVs not flying) and returns the
/// lowered minimum separation (`min_sep` is the episode's so far). The close pairs of `nb`
/// must reach at least [`search_radius`]`(w, min_sep)`.
pub(crate) fn detect(
    w: World<'_>,
    s: Start<'_>,
    nb: &Neighbours,
    min_sep: f32,
    contacts: &mut [Contact],
    scratch: &mut CollideScratch,
) -> f32 {
    let ch = Checks::new(w, s, min_sep);
    let pairs = &mut scratch.pairs;
    pairs.clear();
    contacts.iter_mut().for_each(|c| *c = Contact::default());
    for &(i, k) in nb.close_pairs() {
        ch.pair(i as usize, k as usize, contacts, pairs);
    }
    for (i, contact) in contacts.iter_mut().enumerate() {
        if !w.alive[i] {
            continue;
        }
        let x = w.pos[i][0];
        let mut hit = false;
        let reach = ch.lim.obstacle_reach;
        w.balls_by_x
            .for_each_near(x, reach, |k| hit |= ch.ball_hit(i, k));
        w.pillars_by_x
            .for_each_near(x, reach, |k| hit |= ch.pillar_hit(i, k));
        contact.obstacle = hit || ch.touches_wall(i);
    }
    replay(pairs, min_sep, w.config.sensing_radius_m)
}

/// [`detect`] by checking every pair of flying UAVs and every obstacle, without the grids.
#[cfg(test)]
pub(crate) fn detect_brute_force(
    w: World<'_>,
    s: Start<'_>,
    min_sep: f32,
    contacts: &mut [Contact],
) -> f32 {
    let ch = Checks::new(w, s, min_sep);
    let mut pairs = Vec::new();
    contacts.iter_mut().for_each(|c| *c = Contact::default());
    let n = w.pos.len();
    for i in (0..n).filter(|&i| w.alive[i]) {
        for k in (i + 1..n).filter(|&k| w.alive[k]) {
            ch.pair(i, k, contacts, &mut pairs);
        }
        let hit = (0..w.balls.len()).any(|k| ch.ball_hit(i, k))
            || (0..w.pillars.len()).any(|k| ch.pillar_hit(i, k));
        contacts[i].obstacle = hit || ch.touches_wall(i);
    }
    replay(&mut pairs, min_sep, w.config.sensing_radius_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order of the minimum-separation updates is the former grid's: by the earlier UAV,
    /// then the later one's column row (y), column (x), index. It matters only when rounding
    /// makes the update rule order-dependent, as for two adjacent squared distances `a < b`
    /// with `fl(√a · √a) > b`: applying `b` first ends at `√a`, applying `a` first at `√b`.
    #[test]
    fn separation_updates_follow_the_former_grid_order() {
        let mut a = 0.5f32;
        let b = loop {
            let b = f32::from_bits(a.to_bits() + 1);
            if a.sqrt() * a.sqrt() > b && a.sqrt() != b.sqrt() {
                break b;
            }
            a = b;
        };
        let apply = |order: [f32; 2]| {
            let mut ms = 5.0f32;
            for m2 in order {
                if m2 < ms * ms {
                    ms = m2.sqrt().min(5.0);
                }
            }
            ms
        };
        assert_ne!(apply([b, a]), apply([a, b]), "the two orders differ");
        // b's partner is in row 0, column 5; a's in row 1, column 0: row first, so b first.
        let mut pairs = [
            SepPair {
                order: (0, 1, 0, 2),
                m2: a,
            },
            SepPair {
                order: (0, 0, 5, 1),
                m2: b,
            },
        ];
        assert_eq!(replay(&mut pairs, 5.0, 5.0), apply([b, a]));
        // And the earlier UAV comes first of all.
        let mut pairs = [
            SepPair {
                order: (1, 0, 0, 2),
                m2: a,
            },
            SepPair {
                order: (0, 4, 9, 3),
                m2: b,
            },
        ];
        assert_eq!(replay(&mut pairs, 5.0, 5.0), apply([b, a]));
    }

    #[test]
    fn the_legacy_order_key_is_row_column_index() {
        use crate::config::ScenarioConfig;
        use crate::grid::{LegacyCells, UavGrid, XIndex};
        let c = ScenarioConfig::pathway_v1();
        // Former grid: 2.75 m columns from (0, -6); UAV 0's square of 1.401 m spans columns
        // x 3..=4, y 1..=2. UAV 1 is in column (4, 1), UAV 2 in (3, 2), UAV 3 outside.
        let pos = [
            [10.0, 0.0, 3.0],
            [12.5, -1.0, 3.0],
            [9.0, 1.5, 3.0],
            [14.0, 0.0, 3.0],
        ];
        let (vel, alive) = ([[0.0; 3]; 4], [true; 4]);
        let (grid, ix) = (
            UavGrid::new(c.corridor_min_m, c.corridor_max_m, [40.0; 3]),
            XIndex::default(),
        );
        let legacy = LegacyCells::new([0.0, -6.0], [40.0, 6.0], 2.75);
        let w = World {
            config: &c,
            pos: &pos,
            vel: &vel,
            alive: &alive,
            balls: &[],
            pillars: &[],
            uav_grid: &grid,
            balls_by_x: &ix,
            pillars_by_x: &ix,
            legacy_cells: &legacy,
        };
        let lim = Limits::of(w);
        assert_eq!(legacy_order(w, &lim, 0, 1), Some((0, 1, 4, 1)));
        assert_eq!(legacy_order(w, &lim, 0, 2), Some((0, 2, 3, 2)));
        assert_eq!(legacy_order(w, &lim, 0, 3), None);
    }
}
