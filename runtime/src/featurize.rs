//! Raw observation → network features (feature spec version [`FEATURE_SPEC_VERSION`]).
//!
//! Everything is expressed in the goal-aligned frame ([`GoalFrame`]) and scaled to order 1.
//!
//! Own features (`D_OWN` = 13):
//! | i | feature |
//! |---|---|
//! | 0 | horizontal goal distance / [`GOAL_SCALE_M`] |
//! | 1 | goal height difference / [`HEIGHT_SCALE_M`] |
//! | 2..5 | own velocity in the goal frame / [`VEL_SCALE_MPS`] |
//! | 5, 6 | cos, sin of the goal heading (so the world-axis walls can be placed) |
//! | 7..13 | wall clearances `[x_lo, x_hi, y_lo, y_hi, z_lo, z_hi]`, min(c, [`CLEARANCE_CAP_M`]) / cap |
//!
//! Entity features (`D_ENT` = 10), kind passed separately:
//! | i | feature |
//! |---|---|
//! | 0..3 | relative position in the goal frame / [`POS_SCALE_M`] |
//! | 3..6 | relative velocity in the goal frame / [`VEL_SCALE_MPS`] |
//! | 6 | surface distance (centre distance − both radii) / [`POS_SCALE_M`] |
//! | 7 | entity radius / 1 m |
//! | 8 | closing speed (positive when approaching) / [`VEL_SCALE_MPS`] |
//! | 9 | predicted surface distance at closest approach within [`CPA_HORIZON_S`] / [`POS_SCALE_M`] |
//!
//! At most [`MAX_UAVS_SENSED`] UAVs and [`MAX_OBSTACLES_SENSED`] obstacles are kept: the
//! nearest by surface distance, ties broken by position in the input slice. Output order is
//! UAVs nearest-first, then obstacles nearest-first (the network does not depend on order).
//! Every feature is clamped to ±[`FEATURE_CLIP`].

use crate::frame::GoalFrame;
use crate::observation::{Entity, EntityKind, Observation};

/// Version of this feature definition; recorded in every model file and checked at load.
pub const FEATURE_SPEC_VERSION: u16 = 1;
/// Own feature size `d_s`.
pub const D_OWN: usize = 13;
/// Entity feature size `d_e`.
pub const D_ENT: usize = 10;
/// Most neighbouring UAVs kept.
pub const MAX_UAVS_SENSED: usize = 8;
/// Most obstacles kept.
pub const MAX_OBSTACLES_SENSED: usize = 8;
/// Most entities in one feature set (`K_max`).
pub const MAX_ENTITIES: usize = MAX_UAVS_SENSED + MAX_OBSTACLES_SENSED;

/// Scale of relative positions and distances (the sensing radius), metres.
pub const POS_SCALE_M: f32 = 5.0;
/// Scale of velocities (the UAV speed limit), m/s.
pub const VEL_SCALE_MPS: f32 = 2.0;
/// Scale of the horizontal goal distance (the corridor length), metres.
pub const GOAL_SCALE_M: f32 = 40.0;
/// Scale of the goal height difference (the corridor height), metres.
pub const HEIGHT_SCALE_M: f32 = 6.0;
/// Wall clearances beyond this are reported as this, metres.
pub const CLEARANCE_CAP_M: f32 = 5.0;
/// Horizon of the closest-approach prediction, seconds.
pub const CPA_HORIZON_S: f32 = 3.0;
/// Every feature is clamped to ±this.
pub const FEATURE_CLIP: f32 = 10.0;
/// Largest accepted |position| component, metres; beyond it the input is rejected.
pub const MAX_ABS_POS_M: f32 = 10_000.0;
/// Largest accepted |velocity| component, m/s.
pub const MAX_ABS_VEL_MPS: f32 = 1_000.0;
/// Largest accepted radius, metres.
pub const MAX_RADIUS_M: f32 = 100.0;

/// Why an observation could not be featurized; the runtime then hovers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FallbackReason {
    /// A NaN or infinite value in the own state.
    NonFiniteOwnState,
    /// A NaN or infinite value in an entity.
    NonFiniteEntity,
    /// A finite value outside the accepted range (see the `MAX_*` constants).
    OutOfRange,
    /// The network produced a NaN or infinite Q-value (an overflow in the weights' range).
    NonFiniteOutput,
    /// The [`crate::Scratch`] passed to `decide` is too small for the model's `d_model` or
    /// MLP width (see [`crate::Model::fits_scratch`]).
    ScratchTooSmall,
}

impl core::fmt::Display for FallbackReason {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            FallbackReason::NonFiniteOwnState => "own state holds a NaN or infinite value",
            FallbackReason::NonFiniteEntity => "an entity holds a NaN or infinite value",
            FallbackReason::OutOfRange => "an input value is outside the accepted range",
            FallbackReason::NonFiniteOutput => "the network produced a NaN or infinite Q-value",
            FallbackReason::ScratchTooSmall => "the scratch memory is too small for the model",
        })
    }
}

/// Fixed-capacity network input for one UAV.
#[derive(Clone, Debug, PartialEq)]
pub struct Features {
    /// Own features.
    pub own: [f32; D_OWN],
    /// Entity features; rows `n_entities..` are zero and unused.
    pub entities: [[f32; D_ENT]; MAX_ENTITIES],
    /// Kind of each entity row.
    pub kinds: [EntityKind; MAX_ENTITIES],
    /// Number of valid entity rows.
    pub n_entities: usize,
}

impl Default for Features {
    fn default() -> Self {
        Features {
            own: [0.0; D_OWN],
            entities: [[0.0; D_ENT]; MAX_ENTITIES],
            kinds: [EntityKind::Uav; MAX_ENTITIES],
            n_entities: 0,
        }
    }
}

impl Features {
    /// The valid entity rows.
    pub fn entity_rows(&self) -> &[[f32; D_ENT]] {
        &self.entities[..self.n_entities]
    }
}

/// `x.clamp(lo, hi)` spelled as two selects (what `f32::clamp` does, NaN passing through),
/// which LLVM turns into packed compare-and-blend in the batched featurizer instead of a
/// branch per lane.
#[inline(always)]
fn clamp(x: f32, lo: f32, hi: f32) -> f32 {
    let x = if x < lo { lo } else { x };
    if x > hi {
        hi
    } else {
        x
    }
}

fn clip(x: f32) -> f32 {
    clamp(x, -FEATURE_CLIP, FEATURE_CLIP)
}

fn norm3(v: [f32; 3]) -> f32 {
    libm::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
}

fn dot3(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn within(v: &[f32], limit: f32) -> bool {
    v.iter().all(|x| x.abs() <= limit)
}

fn check_entity(e: &Entity) -> Result<(), FallbackReason> {
    // Fast path for the usual, valid entity: `|v| <= limit` is false for NaN and infinities,
    // so passing it means passing every check below (which then names the first failure).
    let in_range = |v: &[f32; 3], limit: f32| v.iter().fold(true, |ok, x| ok & (x.abs() <= limit));
    if in_range(&e.rel_pos_m, MAX_ABS_POS_M)
        & in_range(&e.rel_vel_mps, MAX_ABS_VEL_MPS)
        & (e.radius_m >= 0.0)
        & (e.radius_m <= MAX_RADIUS_M)
    {
        return Ok(());
    }
    if !(all_finite(&e.rel_pos_m) && all_finite(&e.rel_vel_mps) && e.radius_m.is_finite()) {
        return Err(FallbackReason::NonFiniteEntity);
    }
    if !within(&e.rel_pos_m, MAX_ABS_POS_M)
        || !within(&e.rel_vel_mps, MAX_ABS_VEL_MPS)
        || !(0.0..=MAX_RADIUS_M).contains(&e.radius_m)
    {
        return Err(FallbackReason::OutOfRange);
    }
    Ok(())
}

/// Surface distance used for nearest-first selection.
fn surface_distance_m(e: &Entity, own_radius_m: f32) -> f32 {
    norm3(e.rel_pos_m) - e.radius_m - own_radius_m
}

/// Indices of the `K` nearest entities of `kind`, nearest first, ties by slice position.
struct Nearest<const K: usize> {
    key: [f32; K],
    idx: [usize; K],
    len: usize,
}

impl<const K: usize> Nearest<K> {
    fn new() -> Self {
        Nearest {
            key: [0.0; K],
            idx: [0; K],
            len: 0,
        }
    }

    /// Offers entity `i` with distance `d`; entities arrive in slice order, so a later one with
    /// an equal distance never displaces an earlier one (strict `<`).
    ///
    /// `d` comes from a validated entity, so it is finite and never `−0.0` (a square root, at
    /// least `+0.0`, minus radii: `x − y` is `−0.0` only for `x = −0.0`); on such values the
    /// plain comparisons order exactly as `f32::total_cmp` would, for fewer instructions.
    fn offer(&mut self, d: f32, i: usize) {
        if self.len == K && d >= self.key[K - 1] {
            return;
        }
        let mut pos = if self.len < K { self.len } else { K - 1 };
        if self.len < K {
            self.len += 1;
        }
        while pos > 0 && d < self.key[pos - 1] {
            self.key[pos] = self.key[pos - 1];
            self.idx[pos] = self.idx[pos - 1];
            pos -= 1;
        }
        self.key[pos] = d;
        self.idx[pos] = i;
    }
}

/// Feature row of one entity as seen from an observer of radius `own_radius_m`: the
/// definition, one entity at a time. [`entity_features_x4`] computes the same four at a time
/// and is what [`featurize`] runs; a test holds the two bit-identical.
#[cfg_attr(not(any(test, target_os = "none")), allow(dead_code))]
fn entity_features(e: &Entity, frame: &GoalFrame, own_radius_m: f32) -> [f32; D_ENT] {
    let p = frame.to_local(e.rel_pos_m);
    let v = frame.to_local(e.rel_vel_mps);
    let dist = norm3(p);
    let surface = dist - e.radius_m - own_radius_m;
    let closing = if dist > 1e-6 { -dot3(p, v) / dist } else { 0.0 };
    let v2 = dot3(v, v);
    let t_cpa = if v2 > 1e-9 {
        (-dot3(p, v) / v2).clamp(0.0, CPA_HORIZON_S)
    } else {
        0.0
    };
    let cpa = [
        p[0] + v[0] * t_cpa,
        p[1] + v[1] * t_cpa,
        p[2] + v[2] * t_cpa,
    ];
    let cpa_surface = norm3(cpa) - e.radius_m - own_radius_m;
    [
        clip(p[0] / POS_SCALE_M),
        clip(p[1] / POS_SCALE_M),
        clip(p[2] / POS_SCALE_M),
        clip(v[0] / VEL_SCALE_MPS),
        clip(v[1] / VEL_SCALE_MPS),
        clip(v[2] / VEL_SCALE_MPS),
        clip(surface / POS_SCALE_M),
        clip(e.radius_m),
        clip(closing / VEL_SCALE_MPS),
        clip(cpa_surface / POS_SCALE_M),
    ]
}

/// Entities featurized together by [`entity_features_x4`] (one SSE2 / NEON register).
const BATCH: usize = 4;

/// `f(i)` for each of the `BATCH` lanes.
#[inline(always)]
fn lanes(f: impl Fn(usize) -> f32) -> [f32; BATCH] {
    core::array::from_fn(f)
}

#[cfg_attr(target_os = "none", allow(dead_code))]
/// [`entity_features`] of four entities at once, bit for bit the same: every lane does the
/// same operations in the same order (so divisions and the arithmetic compile to packed
/// instructions; `sqrtf` stays per lane), only the values are laid out structure-of-arrays.
fn entity_features_x4(
    es: [&Entity; BATCH],
    frame: &GoalFrame,
    own_radius_m: f32,
) -> [[f32; D_ENT]; BATCH] {
    let (c, s) = (frame.cos_heading, frame.sin_heading);
    let pos = |k: usize| lanes(|i| es[i].rel_pos_m[k]);
    let vel = |k: usize| lanes(|i| es[i].rel_vel_mps[k]);
    let r = lanes(|i| es[i].radius_m);
    let (wx, wy, pz) = (pos(0), pos(1), pos(2));
    let (ux, uy, vz) = (vel(0), vel(1), vel(2));
    // `GoalFrame::to_local`, lane by lane.
    let px = lanes(|i| c * wx[i] + s * wy[i]);
    let py = lanes(|i| -s * wx[i] + c * wy[i]);
    let vx = lanes(|i| c * ux[i] + s * uy[i]);
    let vy = lanes(|i| -s * ux[i] + c * uy[i]);
    let norm2 = |x: &[f32; BATCH], y: &[f32; BATCH], z: &[f32; BATCH]| {
        lanes(|i| x[i] * x[i] + y[i] * y[i] + z[i] * z[i])
    };
    let sqrt = |v: [f32; BATCH]| v.map(libm::sqrtf);
    let dist = sqrt(norm2(&px, &py, &pz));
    let surface = lanes(|i| dist[i] - r[i] - own_radius_m);
    let pv = lanes(|i| px[i] * vx[i] + py[i] * vy[i] + pz[i] * vz[i]);
    let closing = lanes(|i| {
        if dist[i] > 1e-6 {
            -pv[i] / dist[i]
        } else {
            0.0
        }
    });
    let v2 = norm2(&vx, &vy, &vz);
    let t_cpa = lanes(|i| {
        if v2[i] > 1e-9 {
            clamp(-pv[i] / v2[i], 0.0, CPA_HORIZON_S)
        } else {
            0.0
        }
    });
    let cx = lanes(|i| px[i] + vx[i] * t_cpa[i]);
    let cy = lanes(|i| py[i] + vy[i] * t_cpa[i]);
    let cz = lanes(|i| pz[i] + vz[i] * t_cpa[i]);
    let cpa = sqrt(norm2(&cx, &cy, &cz));
    let cpa_surface = lanes(|i| cpa[i] - r[i] - own_radius_m);
    let columns: [[f32; BATCH]; D_ENT] = [
        lanes(|i| clip(px[i] / POS_SCALE_M)),
        lanes(|i| clip(py[i] / POS_SCALE_M)),
        lanes(|i| clip(pz[i] / POS_SCALE_M)),
        lanes(|i| clip(vx[i] / VEL_SCALE_MPS)),
        lanes(|i| clip(vy[i] / VEL_SCALE_MPS)),
        lanes(|i| clip(vz[i] / VEL_SCALE_MPS)),
        lanes(|i| clip(surface[i] / POS_SCALE_M)),
        lanes(|i| clip(r[i])),
        lanes(|i| clip(closing[i] / VEL_SCALE_MPS)),
        lanes(|i| clip(cpa_surface[i] / POS_SCALE_M)),
    ];
    // Through memory before the transpose to rows: otherwise LLVM's SLP vectoriser packs the
    // features of one entity (the rows' stores) instead of one feature of the four entities,
    // and most divisions stay scalar. The divider (square roots and divisions) is what bounds
    // the featurizer's time, so packed divisions matter more than the round trip.
    let columns = core::hint::black_box(columns);
    core::array::from_fn(|i| core::array::from_fn(|k| columns[k][i]))
}

/// Featurizes `obs` into `out`; on `Err` the contents of `out` are unspecified.
pub fn featurize(obs: &Observation<'_>, out: &mut Features) -> Result<(), FallbackReason> {
    let own = &obs.own;
    if !(all_finite(&own.vel_mps)
        && all_finite(&own.goal_rel_m)
        && all_finite(&own.wall_clearance_m)
        && own.radius_m.is_finite())
    {
        return Err(FallbackReason::NonFiniteOwnState);
    }
    if !within(&own.vel_mps, MAX_ABS_VEL_MPS)
        || !within(&own.goal_rel_m, MAX_ABS_POS_M)
        || !within(&own.wall_clearance_m, MAX_ABS_POS_M)
        || !(0.0..=MAX_RADIUS_M).contains(&own.radius_m)
    {
        return Err(FallbackReason::OutOfRange);
    }

    let frame = GoalFrame::from_goal(own.goal_rel_m);
    let g = frame.to_local(own.goal_rel_m);
    let v = frame.to_local(own.vel_mps);
    out.own[0] = clip(g[0] / GOAL_SCALE_M);
    out.own[1] = clip(g[2] / HEIGHT_SCALE_M);
    out.own[2] = clip(v[0] / VEL_SCALE_MPS);
    out.own[3] = clip(v[1] / VEL_SCALE_MPS);
    out.own[4] = clip(v[2] / VEL_SCALE_MPS);
    out.own[5] = frame.cos_heading;
    out.own[6] = frame.sin_heading;
    for (dst, c) in out.own[7..13].iter_mut().zip(own.wall_clearance_m) {
        *dst = clip(c.min(CLEARANCE_CAP_M) / CLEARANCE_CAP_M);
    }

    let mut uavs = Nearest::<MAX_UAVS_SENSED>::new();
    let mut obstacles = Nearest::<MAX_OBSTACLES_SENSED>::new();
    for (i, e) in obs.entities.iter().enumerate() {
        check_entity(e)?;
        let d = surface_distance_m(e, own.radius_m);
        match e.kind {
            EntityKind::Uav => uavs.offer(d, i),
            EntityKind::Obstacle => obstacles.offer(d, i),
        }
    }

    // The chosen entities, UAVs then obstacles, featurized four at a time (the last batch
    // padded with repeats of its last entity, whose rows are dropped).
    let mut chosen = [0usize; MAX_ENTITIES];
    let n = uavs.len + obstacles.len;
    chosen[..uavs.len].copy_from_slice(&uavs.idx[..uavs.len]);
    chosen[uavs.len..n].copy_from_slice(&obstacles.idx[..obstacles.len]);
    // Bare-metal targets (a scalar FPU: batching gains nothing there and costs stack
    // traffic) run the one-at-a-time definition; the results are the same bit for bit.
    #[cfg(target_os = "none")]
    for (k, &i) in chosen[..n].iter().enumerate() {
        let e = &obs.entities[i];
        out.entities[k] = entity_features(e, &frame, own.radius_m);
        out.kinds[k] = e.kind;
    }
    #[cfg(not(target_os = "none"))]
    for (b, idx) in chosen[..n].chunks(BATCH).enumerate() {
        let es: [&Entity; BATCH] =
            core::array::from_fn(|l| &obs.entities[idx[l.min(idx.len() - 1)]]);
        let rows = entity_features_x4(es, &frame, own.radius_m);
        let at = b * BATCH;
        // A whole batch is one fixed-size copy (vector moves); the last one row by row.
        match out.entities.get_mut(at..at + BATCH) {
            Some(dst) if idx.len() == BATCH => {
                dst.copy_from_slice(&rows);
                for (k, e) in out.kinds[at..at + BATCH].iter_mut().zip(es) {
                    *k = e.kind;
                }
            }
            _ => {
                for (l, (row, e)) in rows.iter().zip(es).take(idx.len()).enumerate() {
                    out.entities[at + l] = *row;
                    out.kinds[at + l] = e.kind;
                }
            }
        }
    }
    for row in out.entities[n..].iter_mut() {
        *row = [0.0; D_ENT];
    }
    out.n_entities = n;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::OwnState;

    fn own() -> OwnState {
        OwnState {
            vel_mps: [1.0, 0.0, 0.0],
            goal_rel_m: [20.0, 0.0, 1.0],
            wall_clearance_m: [3.0, 30.0, 6.0, 6.0, 2.0, 4.0],
            radius_m: 0.2,
        }
    }

    fn uav_at(x: f32) -> Entity {
        Entity {
            kind: EntityKind::Uav,
            rel_pos_m: [x, 0.0, 0.0],
            rel_vel_mps: [-1.0, 0.0, 0.0],
            radius_m: 0.2,
        }
    }

    #[test]
    fn keeps_nearest_per_kind_in_order() {
        let mut ents = [uav_at(0.0); 12];
        for (i, e) in ents.iter_mut().enumerate() {
            *e = uav_at(12.0 - i as f32);
        }
        let obs = Observation {
            own: own(),
            entities: &ents,
        };
        let mut f = Features::default();
        featurize(&obs, &mut f).unwrap();
        assert_eq!(f.n_entities, MAX_UAVS_SENSED);
        let xs: [f32; MAX_UAVS_SENSED] = core::array::from_fn(|k| f.entities[k][0] * POS_SCALE_M);
        for (k, x) in xs.iter().enumerate() {
            assert!((x - (1.0 + k as f32)).abs() < 1e-5, "{xs:?}");
        }
    }

    #[test]
    fn ties_keep_earliest_and_result_is_order_independent_of_far_ones() {
        let mut ents = [uav_at(2.0); 10];
        ents[0] = uav_at(9.0);
        // Nine entities tie at 2 m: the first eight by slice position are kept.
        let obs = Observation {
            own: own(),
            entities: &ents,
        };
        let mut f = Features::default();
        featurize(&obs, &mut f).unwrap();
        assert_eq!(f.n_entities, 8);
        assert!(f
            .entity_rows()
            .iter()
            .all(|r| (r[0] * POS_SCALE_M - 2.0).abs() < 1e-5));
    }

    #[test]
    fn selection_matches_a_stable_sort_by_total_order() {
        // Many ties (coarse positions, equal radii) and distances down to exactly 0.
        let mut state = 0x5851_f42d_4c95_7f2du64;
        let mut next = move |m: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 33) % m
        };
        for _ in 0..500 {
            let n = next(30) as usize;
            let own_radius_m = [0.0, 0.2][next(2) as usize];
            let ds: std::vec::Vec<f32> = (0..n)
                .map(|_| {
                    let e = Entity {
                        kind: EntityKind::Uav,
                        rel_pos_m: [next(5) as f32 - 2.0, next(3) as f32 - 1.0, 0.0],
                        rel_vel_mps: [0.0; 3],
                        radius_m: [0.0, 0.2, 0.5][next(3) as usize],
                    };
                    surface_distance_m(&e, own_radius_m)
                })
                .collect();
            let mut nearest = Nearest::<MAX_UAVS_SENSED>::new();
            for (i, &d) in ds.iter().enumerate() {
                nearest.offer(d, i);
            }
            let mut order: std::vec::Vec<usize> = (0..n).collect();
            order.sort_by(|&a, &b| ds[a].total_cmp(&ds[b]).then(a.cmp(&b)));
            order.truncate(MAX_UAVS_SENSED);
            assert_eq!(&nearest.idx[..nearest.len], &order[..], "{ds:?}");
        }
    }

    #[test]
    fn head_on_neighbour_closes_and_predicts_contact() {
        let ents = [uav_at(3.0)];
        let obs = Observation {
            own: own(),
            entities: &ents,
        };
        let mut f = Features::default();
        featurize(&obs, &mut f).unwrap();
        let r = f.entities[0];
        assert!(r[8] > 0.0, "closing speed positive: {r:?}");
        assert!(r[9] < 0.0, "predicted overlap at closest approach: {r:?}");
    }

    #[test]
    fn batched_entity_features_are_bit_identical_to_one_at_a_time() {
        // Spread over signs, magnitudes, the near-zero branches and the clip.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |scale: f32| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * scale
        };
        for round in 0..2_000 {
            let scale = [1e-4, 0.3, 3.0, 60.0][round % 4];
            let es: [Entity; BATCH] = core::array::from_fn(|i| Entity {
                kind: EntityKind::Uav,
                rel_pos_m: [next(scale), next(scale), next(scale)],
                rel_vel_mps: if i == 3 {
                    [0.0; 3]
                } else {
                    [next(2.0), next(2.0), next(1.0)]
                },
                radius_m: next(0.5).abs(),
            });
            let frame = GoalFrame::from_goal([next(40.0), next(40.0), next(3.0)]);
            let batch = entity_features_x4(core::array::from_fn(|i| &es[i]), &frame, 0.2);
            for (e, row) in es.iter().zip(&batch) {
                let one = entity_features(e, &frame, 0.2);
                assert_eq!(one.map(f32::to_bits), row.map(f32::to_bits), "{e:?}");
            }
        }
    }

    #[test]
    fn bad_inputs_are_rejected() {
        let mut f = Features::default();
        let mut o = own();
        o.vel_mps[1] = f32::NAN;
        let obs = Observation {
            own: o,
            entities: &[],
        };
        assert_eq!(
            featurize(&obs, &mut f),
            Err(FallbackReason::NonFiniteOwnState)
        );
        let mut e = uav_at(1.0);
        e.rel_vel_mps[2] = f32::INFINITY;
        let ents = [e];
        let obs = Observation {
            own: own(),
            entities: &ents,
        };
        assert_eq!(
            featurize(&obs, &mut f),
            Err(FallbackReason::NonFiniteEntity)
        );
        let mut e = uav_at(1.0);
        e.radius_m = -1.0;
        let ents = [e];
        let obs = Observation {
            own: own(),
            entities: &ents,
        };
        assert_eq!(featurize(&obs, &mut f), Err(FallbackReason::OutOfRange));
    }
}
