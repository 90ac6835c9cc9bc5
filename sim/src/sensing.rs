//! Sensing: up to `max_uavs_sensed` UAVs and `max_obstacles_sensed` obstacles whose nearest
//! surface point is within `sensing_radius_m` of the UAV's centre, nearest first.
//!
//! "Nearest" is the surface distance (centre distance minus the entity's radius; for a pillar,
//! the horizontal distance to its axis minus its radius). Ties are broken by a stable id (UAV
//! index; balls before pillars, each by index), so the selection is a total order and the grid
//! query and the brute-force reference return exactly the same entities in the same order.
//!
//! Entities: a UAV with its centre, relative velocity and radius; a ball likewise; a pillar
//! as its nearest surface point at the UAV's height, radius 0, relative velocity −own velocity.
//! Walls, floor and ceiling are not entities: they are in the own state's clearances.
//!
//! Everything here is a function of a borrowed [`World`]; the env owns the buffers.
//!
//! **The UAV selection** looks at the UAVs within some radius `h` of the observer, and that
//! is provably enough once the list is full and its farthest entry is within `h`: nothing
//! outside can be nearer (ties included: an outside UAV's key is strictly larger). During a
//! step the UAVs within `h` are the step's [`Neighbours`] list, gathered with `h` = last
//! step's farthest sensed UAV plus [`HINT_SLACK_M`]; when that does not fill the list (a
//! neighbour left, or moved away), the grid is searched at twice the radius, and so on up to
//! the full sensing reach. After a reset the search starts at half a grid cell. So in a crowd
//! a UAV looks at its few nearest neighbours, not at the crowd.

use dsrnet_runtime::{Entity, EntityKind};

use crate::config::ScenarioConfig;
use crate::geometry::{dot, scale, sub, V3};
use crate::view::{Neighbours, World};
use crate::world::Ball;

/// `x`'s bits mapped so that unsigned order is float order (for every non-NaN `x`; −0 before
/// +0, which never arise as keys: squared distances and `sqrt(d2) − r` are never −0).
#[inline(always)]
fn ordered_bits(x: f32) -> u32 {
    let b = x.to_bits();
    // Negative: all bits flipped; positive: the sign bit set.
    b ^ (((b as i32 >> 31) as u32) | 0x8000_0000)
}

/// Inverse of [`ordered_bits`].
#[inline(always)]
fn from_ordered_bits(b: u32) -> f32 {
    f32::from_bits(b ^ (!((b as i32 >> 31) as u32) | 0x8000_0000))
}

/// A selection entry: (key, id) packed so that integer order is the lexicographic order of
/// (key, id), the total order of the selection (ties in distance broken by the lower id).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct Ranked(u64);

impl Ranked {
    /// Marks a free slot of a [`Nearest`] list; after every real entry (whose key is finite).
    const FREE: Ranked = Ranked(u64::MAX);

    #[inline(always)]
    fn new(key: f32, id: u32) -> Self {
        Ranked((u64::from(ordered_bits(key)) << 32) | u64::from(id))
    }

    /// The distance key.
    #[inline(always)]
    pub fn key(self) -> f32 {
        from_ordered_bits((self.0 >> 32) as u32)
    }

    /// The id.
    #[inline(always)]
    pub fn id(self) -> u32 {
        self.0 as u32
    }
}

/// Selects the `cap` first entries (nearest first) of those offered; the result does not
/// depend on the order of offers.
///
/// No branch depends on the data: in a crowd, which candidate gets in and where is close to
/// random, so branches on it would be mispredicted about half the time. Each offer runs
/// through the whole list, every slot keeping the smaller of itself and the carried entry and
/// passing the larger on (selects, not a loop that stops at the slot). Up to 8 entries
/// (`pathway-v1` senses 8 of each kind) the list is a local array the compiler keeps in
/// registers.
struct Nearest<'a> {
    list: &'a mut Vec<Ranked>,
    cap: usize,
    top: [Ranked; 8],
}

impl<'a> Nearest<'a> {
    fn new(list: &'a mut Vec<Ranked>, cap: usize) -> Self {
        list.clear();
        if cap > 8 {
            list.resize(cap, Ranked::FREE);
        }
        Nearest {
            list,
            cap,
            top: [Ranked::FREE; 8],
        }
    }

    /// Offers `(key, id)` if `keep`.
    #[inline(always)]
    fn offer_if(&mut self, keep: bool, key: f32, id: u32) {
        let x = if keep {
            Ranked::new(key, id)
        } else {
            Ranked::FREE
        };
        if self.cap <= 8 {
            carry(&mut self.top, x);
        } else {
            carry(self.list, x);
        }
    }

    /// Leaves the selection in the list, nearest first.
    fn finish(self) {
        if self.cap <= 8 {
            let n = self.top[..self.cap].partition_point(|e| *e != Ranked::FREE);
            self.list.extend_from_slice(&self.top[..n]);
        } else {
            let n = self.list.partition_point(|e| *e != Ranked::FREE);
            self.list.truncate(n);
        }
    }
}

/// Inserts `x` into the sorted `list` (which keeps its length: the last entry falls off, or
/// `x` if it is last); a no-op for [`Ranked::FREE`].
#[inline(always)]
fn carry(list: &mut [Ranked], x: Ranked) {
    let mut c = x;
    for e in list.iter_mut() {
        let here = *e;
        let take = c < here;
        *e = if take { c } else { here };
        c = if take { here } else { c };
    }
}

/// Reusable selection buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct SenseScratch {
    uavs: Vec<Ranked>,
    obstacles: Vec<Ranked>,
}

/// Every UAV's sensed entities, UAV `i` at `start[i]..start[i] + len[i]` of `ents`.
#[derive(Clone, Debug, Default)]
pub(crate) struct Sensed {
    pub ents: Vec<Entity>,
    pub start: Vec<u32>,
    pub len: Vec<u32>,
}

impl Sensed {
    pub fn new(n: usize, cap_per_uav: usize) -> Self {
        Sensed {
            ents: Vec::with_capacity(cap_per_uav * n),
            start: vec![0; n],
            len: vec![0; n],
        }
    }

    pub fn of(&self, i: usize) -> &[Entity] {
        let s = self.start[i] as usize;
        &self.ents[s..s + self.len[i] as usize]
    }
}

/// Per-UAV search hint kept between steps: the distance of the farthest sensed UAV last time
/// the list was full; +∞ when it was not full (search the full reach at once); NaN when
/// unknown (after a reset: start at half a grid cell and grow).
pub(crate) const HINT_UNKNOWN: f32 = f32::NAN;

/// Slack added to last step's farthest sensed UAV for the step's neighbour lists, metres.
pub(crate) const HINT_SLACK_M: f32 = 0.1;

/// The radius of UAV `i`'s neighbour list for sensing with `hint` (see [`HINT_UNKNOWN`]).
#[inline]
pub(crate) fn list_radius(w: World<'_>, hint: f32) -> f32 {
    let c = w.config;
    let full = c.sensing_radius_m + c.uav_radius_m;
    if hint.is_nan() {
        // Half a cell (a one-cell grid: the full reach; searches double from here).
        (0.5 * w.uav_grid.cell_m()).min(full)
    } else {
        (hint + HINT_SLACK_M).min(full)
    }
}

/// Refills every flying UAV's entities by searching the grid (after a reset, and for tests
/// that script a world). Returns the smallest squared centre distance to a sensed UAV,
/// starting from `min_sep2`.
pub(crate) fn sense_all_searching(
    w: World<'_>,
    hints: &mut [f32],
    scratch: &mut SenseScratch,
    out: &mut Sensed,
    min_sep2: f32,
) -> f32 {
    sense_each(w, scratch, out, min_sep2, |i, list| {
        let (hint, _, _) = select_uavs(w, i, list_radius(w, hints[i]), list);
        hints[i] = hint;
    })
}

/// Refills every flying UAV's entities from the step's neighbour lists, which were gathered
/// before the UAVs that left this step were removed (they are in the lists but not sensed).
/// Returns the smallest squared centre distance to a sensed UAV, starting from `min_sep2`.
///
/// With `gaps = (g, gap_reach)`, also writes to `g[i]`, for every flying UAV, the surface gap
/// to the nearest UAV of the lists' grid (flying or not): exact when that one is within
/// `gap_reach`; otherwise some value ≥ `gap_reach − 2 · uav_radius` or +∞. That is the
/// proximity reward's input.
pub(crate) fn sense_all_from(
    w: World<'_>,
    nb: &Neighbours,
    hints: &mut [f32],
    scratch: &mut SenseScratch,
    out: &mut Sensed,
    min_sep2: f32,
    mut gaps: Option<(&mut [f32], f32)>,
) -> f32 {
    sense_each(w, scratch, out, min_sep2, |i, list| {
        let (near, radius) = nb.of(i);
        let (hint, exact_within, nearest2) = select_uavs_from(w, i, near, radius, list);
        hints[i] = hint;
        if let Some((g, gap_reach)) = gaps.as_mut() {
            let nearest2 = if exact_within >= *gap_reach {
                nearest2
            } else {
                nearest_in_grid2(w, i, *gap_reach)
            };
            g[i] = gap_from(w.config, nearest2);
        }
    })
}

/// The loop of both `sense_all_*`: `uavs(i, list)` fills UAV `i`'s UAV selection.
#[inline(always)]
fn sense_each(
    w: World<'_>,
    scratch: &mut SenseScratch,
    out: &mut Sensed,
    mut min_sep2: f32,
    mut uavs: impl FnMut(usize, &mut Vec<Ranked>),
) -> f32 {
    out.ents.clear();
    for i in 0..w.pos.len() {
        out.start[i] = out.ents.len() as u32;
        if !w.alive[i] {
            out.len[i] = 0;
            continue;
        }
        select_obstacles(w, w.pos[i], &mut scratch.obstacles);
        uavs(i, &mut scratch.uavs);
        if let Some(first) = scratch.uavs.first() {
            min_sep2 = min_sep2.min(first.key());
        }
        emit(w, i, scratch, &mut out.ents);
        out.len[i] = out.ents.len() as u32 - out.start[i];
    }
    min_sep2
}

/// The surface gap for a squared centre distance (+∞ stays +∞).
#[inline]
pub(crate) fn gap_from(c: &ScenarioConfig, d2: f32) -> f32 {
    if d2 == f32::INFINITY {
        f32::INFINITY
    } else {
        d2.sqrt() - 2.0 * c.uav_radius_m
    }
}

/// Squared centre distance from UAV `i` to the nearest other UAV in the grid if that one is
/// within `reach`, else any larger value or +∞.
pub(crate) fn nearest_in_grid2(w: World<'_>, i: usize, reach: f32) -> f32 {
    let p = w.pos[i];
    let mut best = f32::INFINITY;
    w.uav_grid.for_each_in_ball(p, reach, |it| {
        if it.index as usize != i {
            let d = sub(it.pos, p);
            best = best.min(dot(d, d));
        }
    });
    best
}

/// Offers UAV `k` (squared centre distance `d2`) to UAV `i`'s selection, keyed by `d2` (all
/// UAVs share one radius, so this orders like the surface distance, without a root).
#[inline(always)]
fn consider_uav(w: World<'_>, i: usize, k: usize, d2: f32, u: &mut Nearest<'_>) {
    let reach = w.config.sensing_radius_m + w.config.uav_radius_m;
    u.offer_if((d2 <= reach * reach) & (k != i) & w.alive[k], d2, k as u32);
}

/// Selects UAV `i`'s UAVs into `list` from its neighbour list `near` (every UAV of the grid
/// within `radius`, and no other), searching the grid when that is not enough. Returns what
/// [`select_uavs`] returns.
fn select_uavs_from(
    w: World<'_>,
    i: usize,
    near: &[(u32, f32)],
    radius: f32,
    list: &mut Vec<Ranked>,
) -> (f32, f32, f32) {
    let c = w.config;
    let cap = c.max_uavs_sensed;
    let full = c.sensing_radius_m + c.uav_radius_m;
    let mut u = Nearest::new(list, cap);
    let mut nearest2 = f32::INFINITY;
    for &(k, d2) in near {
        nearest2 = nearest2.min(d2);
        consider_uav(w, i, k as usize, d2, &mut u);
    }
    u.finish();
    // Every entry is within `radius`, and every UAV of the grid within it is in `near`: a
    // full selection is exact, since any other UAV is farther than all of it.
    if cap > 0 && list.len() == cap {
        return (list[cap - 1].key().sqrt(), f32::INFINITY, nearest2);
    }
    if radius >= full || cap == 0 {
        return (f32::INFINITY, radius, nearest2);
    }
    // Not full: sensed UAVs may lie beyond `radius` (a neighbour left, or moved away).
    select_uavs(w, i, 2.0 * radius, list)
}

/// Selects UAV `i`'s UAVs into `list` by searching the grid, first within `h`, growing as
/// the module doc says. Returns the next hint, a radius `R`, and the squared distance to the
/// nearest other UAV in the grid if that one is within `R` (else any larger value, or +∞).
/// `R` is the radius of the last query, or +∞ when the list filled: the nearest UAV in the
/// grid is then no farther than the nearest listed one, hence inside the query.
fn select_uavs(w: World<'_>, i: usize, mut h: f32, list: &mut Vec<Ranked>) -> (f32, f32, f32) {
    let c = w.config;
    let cap = c.max_uavs_sensed;
    let full = c.sensing_radius_m + c.uav_radius_m;
    let p = w.pos[i];
    if cap == 0 {
        list.clear();
        return (f32::INFINITY, 0.0, f32::INFINITY);
    }
    loop {
        let h_now = h.min(full);
        let mut u = Nearest::new(list, cap);
        let mut nearest2 = f32::INFINITY;
        w.uav_grid.for_each_in_ball(p, h_now, |it| {
            let k = it.index as usize;
            let d = sub(it.pos, p);
            let d2 = dot(d, d);
            consider_uav(w, i, k, d2, &mut u);
            if k != i {
                nearest2 = nearest2.min(d2);
            }
        });
        u.finish();
        let full_list = list.len() == cap;
        if full_list {
            let worst2 = list[cap - 1].key();
            if worst2 <= h_now * h_now || h_now >= full {
                return (worst2.sqrt(), f32::INFINITY, nearest2);
            }
            h = worst2.sqrt() * (1.0 + 1e-6) + 1e-6;
        } else if h_now >= full {
            return (f32::INFINITY, h_now, nearest2);
        } else {
            h = (2.0 * h_now).max(0.25);
        }
    }
}

/// Selects the obstacles near `p` into `list`.
#[inline(always)]
fn select_obstacles(w: World<'_>, p: V3, list: &mut Vec<Ranked>) {
    let c = w.config;
    let mut o = Nearest::new(list, c.max_obstacles_sensed);
    let ball_reach = c.sensing_radius_m + c.ball_radius_m;
    w.balls_by_x
        .for_each_near(p[0], ball_reach, |k| consider_ball(w, p, k, &mut o));
    let pillar_reach = c.sensing_radius_m + c.pillar_radius_m;
    w.pillars_by_x
        .for_each_near(p[0], pillar_reach, |k| consider_pillar(w, p, k, &mut o));
    o.finish();
}

/// Offers ball `k` to the selection, keyed by surface distance, id `k`.
#[inline(always)]
fn consider_ball(w: World<'_>, p: V3, k: usize, o: &mut Nearest<'_>) {
    let c = w.config;
    let d = sub(w.balls[k].pos_m, p);
    let reach = c.sensing_radius_m + c.ball_radius_m;
    let d2 = dot(d, d);
    o.offer_if(d2 <= reach * reach, d2.sqrt() - c.ball_radius_m, k as u32);
}

/// Offers pillar `k` to the selection, keyed by surface distance, id `n_balls + k`.
#[inline(always)]
fn consider_pillar(w: World<'_>, p: V3, k: usize, o: &mut Nearest<'_>) {
    let c = w.config;
    let a = w.pillars[k];
    let d = [a[0] - p[0], a[1] - p[1]];
    let reach = c.sensing_radius_m + c.pillar_radius_m;
    let d2 = d[0] * d[0] + d[1] * d[1];
    let id = (w.balls.len() + k) as u32;
    o.offer_if(d2 <= reach * reach, d2.sqrt() - c.pillar_radius_m, id);
}

/// Appends UAV `i`'s entities for the selected ids to `out`, UAVs first.
fn emit(w: World<'_>, i: usize, s: &SenseScratch, out: &mut Vec<Entity>) {
    let c = w.config;
    let p = w.pos[i];
    let v = w.vel[i];
    out.extend(s.uavs.iter().map(|e| {
        let j = e.id() as usize;
        Entity {
            kind: EntityKind::Uav,
            rel_pos_m: sub(w.pos[j], p),
            rel_vel_mps: sub(w.vel[j], v),
            radius_m: c.uav_radius_m,
        }
    }));
    let n_balls = w.balls.len();
    out.extend(s.obstacles.iter().map(|e| {
        let (surface, id) = (e.key(), e.id() as usize);
        // Balls and pillars interleave by distance, so both are computed and one is
        // selected, rather than branching on the kind.
        let is_ball = id < n_balls;
        let ball = w.balls[id.min(n_balls.saturating_sub(1))..]
            .first()
            .copied()
            .unwrap_or(Ball {
                pos_m: p,
                vel_mps: v,
            });
        let axis = w.pillars[id
            .saturating_sub(n_balls)
            .min(w.pillars.len().saturating_sub(1))..]
            .first()
            .copied()
            .unwrap_or([p[0], p[1]]);
        let d = [axis[0] - p[0], axis[1] - p[1], 0.0];
        let dist = surface + c.pillar_radius_m;
        // The surface point facing the UAV; a UAV on the axis would have crashed, but keep
        // the entity defined (and deterministic) anyway.
        let pillar_rel = if dist > 1e-6 {
            scale(d, surface / dist)
        } else {
            [c.pillar_radius_m, 0.0, 0.0]
        };
        let pick = |b: V3, q: V3| if is_ball { b } else { q };
        Entity {
            kind: EntityKind::Obstacle,
            rel_pos_m: pick(sub(ball.pos_m, p), pillar_rel),
            rel_vel_mps: pick(sub(ball.vel_mps, v), scale(v, -1.0)),
            radius_m: if is_ball { c.ball_radius_m } else { 0.0 },
        }
    }));
}

/// The selected ids of UAV `i` by searching the grid from radius `h` and by selecting from
/// the neighbour list `nb` (if given), `(uav ids, obstacle ids)` nearest first (obstacle ids:
/// balls `0..n_balls`, then pillars); for the tests.
#[cfg(test)]
pub(crate) fn selected_ids(
    w: World<'_>,
    i: usize,
    h: f32,
    nb: Option<&Neighbours>,
) -> (Vec<u32>, Vec<u32>) {
    let mut s = SenseScratch::default();
    select_obstacles(w, w.pos[i], &mut s.obstacles);
    match nb {
        Some(nb) => {
            let (near, radius) = nb.of(i);
            select_uavs_from(w, i, near, radius, &mut s.uavs);
        }
        None => {
            select_uavs(w, i, h, &mut s.uavs);
        }
    }
    let ids = |l: &[Ranked]| l.iter().map(|e| e.id()).collect();
    (ids(&s.uavs), ids(&s.obstacles))
}

/// [`selected_ids`] by scanning every UAV, ball and pillar without the broad phases.
#[cfg(test)]
pub(crate) fn selected_ids_brute_force(w: World<'_>, i: usize) -> (Vec<u32>, Vec<u32>) {
    let s = brute_force_selection(w, i);
    let ids = |l: &[Ranked]| l.iter().map(|e| e.id()).collect();
    (ids(&s.uavs), ids(&s.obstacles))
}

fn brute_force_selection(w: World<'_>, i: usize) -> SenseScratch {
    let c = w.config;
    let mut s = SenseScratch::default();
    let mut u = Nearest::new(&mut s.uavs, c.max_uavs_sensed);
    let mut o = Nearest::new(&mut s.obstacles, c.max_obstacles_sensed);
    let p = w.pos[i];
    for (k, &pos) in w.pos.iter().enumerate() {
        let d = sub(pos, p);
        consider_uav(w, i, k, dot(d, d), &mut u);
    }
    for k in 0..w.balls.len() {
        consider_ball(w, p, k, &mut o);
    }
    for k in 0..w.pillars.len() {
        consider_pillar(w, p, k, &mut o);
    }
    u.finish();
    o.finish();
    s
}

/// Reference implementation of sensing: scans every UAV, ball and pillar without the broad
/// phases. Returns exactly what the env's observation holds for UAV `i` (tested on random
/// worlds).
pub(crate) fn sensed_entities_brute_force(w: World<'_>, i: usize) -> Vec<Entity> {
    if !w.alive[i] {
        return Vec::new();
    }
    let s = brute_force_selection(w, i);
    let mut out = Vec::new();
    emit(w, i, &s, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn select(offers: &[(f32, u32)], cap: usize) -> Vec<Ranked> {
        let mut list = Vec::new();
        let mut u = Nearest::new(&mut list, cap);
        for &(key, id) in offers {
            u.offer_if(true, key, id);
        }
        u.finish();
        list
    }

    proptest! {
        #[test]
        fn ordered_bits_order_like_the_floats(a in any::<f32>(), b in any::<f32>()) {
            prop_assume!(!a.is_nan() && !b.is_nan());
            prop_assume!(!(a == 0.0 && b == 0.0));
            prop_assert_eq!(a < b, ordered_bits(a) < ordered_bits(b));
            prop_assert_eq!(from_ordered_bits(ordered_bits(a)).to_bits(), a.to_bits());
        }

        #[test]
        fn nearest_keeps_the_first_entries_by_key_then_id(
            keys in prop::collection::vec(prop_oneof![
                // Few distinct keys: many ties.
                (0u8..4).prop_map(|k| f32::from(k) * 0.5 - 0.5),
                -10.0f32..10.0,
            ], 0..60),
            cap in 0usize..20,
            skip in prop::collection::vec(any::<bool>(), 60),
        ) {
            let offers: Vec<(f32, u32)> =
                keys.iter().enumerate().map(|(k, &key)| (key, k as u32)).collect();
            let mut want: Vec<(f32, u32)> = offers.clone();
            want.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            want.truncate(cap);
            let got = select(&offers, cap);
            let got: Vec<(f32, u32)> = got.iter().map(|e| (e.key(), e.id())).collect();
            prop_assert_eq!(&got, &want);
            // The order of offers does not matter, and dropped offers are not offers.
            let mut list = Vec::new();
            let mut u = Nearest::new(&mut list, cap);
            for &(key, id) in offers.iter().rev() {
                u.offer_if(true, key, id);
                u.offer_if(false, -100.0, 999);
            }
            let _ = &skip;
            u.finish();
            let rev: Vec<(f32, u32)> = list.iter().map(|e| (e.key(), e.id())).collect();
            prop_assert_eq!(rev, want);
        }
    }
}
