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

use dsrnet_runtime::{Entity, EntityKind};

use crate::env::Env;
use crate::geometry::{dot, scale, sub, V3};
use crate::grid::{Item, ItemKind};

/// Nearest-first bounded list keyed by (key, id); `key` is any monotone distance measure
/// (finite: positions are finite for every UAV in the world).
struct Nearest<'a> {
    list: &'a mut Vec<(f32, u32)>,
    cap: usize,
    /// Key of the last entry once full, else +∞: anything farther is rejected at once.
    worst: f32,
}

#[inline]
fn precedes(a: (f32, u32), b: (f32, u32)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

impl<'a> Nearest<'a> {
    fn new(list: &'a mut Vec<(f32, u32)>, cap: usize) -> Self {
        list.clear();
        Nearest {
            list,
            cap,
            worst: if cap == 0 {
                f32::NEG_INFINITY
            } else {
                f32::INFINITY
            },
        }
    }

    #[inline]
    fn offer(&mut self, key: f32, id: u32) {
        // Most candidates are farther than the current worst: one comparison rejects them.
        if key > self.worst {
            return;
        }
        let x = (key, id);
        if self.list.len() == self.cap {
            match self.list.last() {
                Some(&last) if precedes(x, last) => {
                    self.list.pop();
                }
                _ => return,
            }
        }
        // Insertion from the end keeps the list sorted without a memmove call.
        // (Shifting, not swapping: a swap chain stalls on store-to-load forwarding.)
        self.list.push(x);
        let mut j = self.list.len() - 1;
        while j > 0 {
            let prev = self.list[j - 1];
            if !precedes(x, prev) {
                break;
            }
            self.list[j] = prev;
            j -= 1;
        }
        self.list[j] = x;
        if self.list.len() == self.cap {
            self.worst = self.list[self.cap - 1].0;
        }
    }
}

/// Reusable selection buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct SenseScratch {
    uavs: Vec<(f32, u32)>,
    obstacles: Vec<(f32, u32)>,
}

impl Env {
    /// Offers UAV item `it` to UAV `i`'s selection, keyed by squared centre distance (all
    /// UAVs share one radius, so this orders like the surface distance, without a root).
    #[inline(always)]
    fn consider_uav(&self, i: usize, p: V3, it: &Item, u: &mut Nearest<'_>) {
        let k = it.index as usize;
        let d = sub(it.pos, p);
        let reach = self.config.sensing_radius_m + self.config.uav_radius_m;
        let d2 = dot(d, d);
        if d2 <= reach * reach && d2 <= u.worst && k != i && self.alive[k] {
            u.offer(d2, k as u32);
        }
    }

    /// Offers obstacle item `it` to the selection, keyed by surface distance; balls have ids
    /// `0..n_balls`, pillars the ids after.
    #[inline(always)]
    fn consider_obstacle(&self, p: V3, it: &Item, o: &mut Nearest<'_>) {
        let c = &self.config;
        let range = c.sensing_radius_m;
        let k = it.index as usize;
        match it.kind {
            ItemKind::Ball => {
                let d = sub(it.pos, p);
                let reach = range + c.ball_radius_m;
                let d2 = dot(d, d);
                if d2 <= reach * reach {
                    o.offer(d2.sqrt() - c.ball_radius_m, k as u32);
                }
            }
            ItemKind::Pillar => {
                let d = [it.pos[0] - p[0], it.pos[1] - p[1]];
                let reach = range + c.pillar_radius_m;
                let d2 = d[0] * d[0] + d[1] * d[1];
                if d2 <= reach * reach {
                    o.offer(d2.sqrt() - c.pillar_radius_m, (self.balls.len() + k) as u32);
                }
            }
            ItemKind::Uav => {}
        }
    }

    /// Appends UAV `i`'s entities for the selected ids to `out`, UAVs first.
    fn emit(&self, i: usize, s: &SenseScratch, out: &mut Vec<Entity>) {
        let c = &self.config;
        let p = self.pos[i];
        let v = self.vel[i];
        out.extend(s.uavs.iter().map(|&(_, j)| Entity {
            kind: EntityKind::Uav,
            rel_pos_m: sub(self.pos[j as usize], p),
            rel_vel_mps: sub(self.vel[j as usize], v),
            radius_m: c.uav_radius_m,
        }));
        let n_balls = self.balls.len();
        out.extend(s.obstacles.iter().map(|&(surface, id)| {
            let id = id as usize;
            if id < n_balls {
                let b = &self.balls[id];
                Entity {
                    kind: EntityKind::Obstacle,
                    rel_pos_m: sub(b.pos_m, p),
                    rel_vel_mps: sub(b.vel_mps, v),
                    radius_m: c.ball_radius_m,
                }
            } else {
                let axis = self.pillars[id - n_balls];
                let d = [axis[0] - p[0], axis[1] - p[1], 0.0];
                let dist = surface + c.pillar_radius_m;
                // The surface point facing the UAV; a UAV on the axis would have crashed, but
                // keep the entity defined (and deterministic) anyway.
                let rel = if dist > 1e-6 {
                    scale(d, surface / dist)
                } else {
                    [c.pillar_radius_m, 0.0, 0.0]
                };
                Entity {
                    kind: EntityKind::Obstacle,
                    rel_pos_m: rel,
                    rel_vel_mps: scale(v, -1.0),
                    radius_m: 0.0,
                }
            }
        }));
    }

    /// Refills every flying UAV's entity buffer through the grid; also tracks min separation.
    pub(crate) fn sense_all(&mut self) {
        let mut scratch = std::mem::take(&mut self.sense_scratch);
        let mut ents = std::mem::take(&mut self.ents);
        ents.clear();
        let mut min_sep2 = self.min_separation_m * self.min_separation_m;
        for i in 0..self.n {
            self.ent_start[i] = ents.len() as u32;
            if !self.alive[i] {
                self.ent_len[i] = 0;
                continue;
            }
            let p = self.pos[i];
            self.uav_query_hint_m[i] = self.select(i, p, &mut scratch);
            if let Some(&(d2, _)) = scratch.uavs.first() {
                min_sep2 = min_sep2.min(d2);
            }
            self.emit(i, &scratch, &mut ents);
            self.ent_len[i] = ents.len() as u32 - self.ent_start[i];
        }
        self.min_separation_m = self.min_separation_m.min(min_sep2.sqrt());
        self.ents = ents;
        self.sense_scratch = scratch;
    }

    /// Selects UAV `i`'s entities into `s`.
    ///
    /// Obstacles: one grid query at the full reach. UAVs: two phases. When the UAV list was
    /// full last step, a first query uses a short reach `h` (last step's farthest sensed UAV
    /// plus what two UAVs can close in a step); if that fills the list with every kept UAV
    /// within `h`, no UAV outside the short query's square can be nearer (it is more than `h`
    /// away), so the result is exact. Otherwise the full-reach query runs from scratch. In
    /// crowds this skips most candidates; the brute-force test checks the exactness.
    fn select(&self, i: usize, p: V3, s: &mut SenseScratch) -> f32 {
        let c = &self.config;
        let full_reach = c.sensing_radius_m + c.max_entity_radius_m();
        let mut o = Nearest::new(&mut s.obstacles, c.max_obstacles_sensed);
        self.obstacle_grid
            .for_each_near(p, full_reach, |it| self.consider_obstacle(p, it, &mut o));

        let sensed_uav_reach = c.sensing_radius_m + c.uav_radius_m;
        let hint = self.uav_query_hint_m[i] + 2.0 * c.max_speed_mps * c.dt_s + 0.05;
        // Only worth it when the short square is much smaller than the full one.
        if hint < 0.6 * sensed_uav_reach {
            let mut u = Nearest::new(&mut s.uavs, c.max_uavs_sensed);
            self.uav_grid
                .for_each_near(p, hint, |it| self.consider_uav(i, p, it, &mut u));
            if let Some(&(worst2, _)) = s.uavs.last() {
                if s.uavs.len() == c.max_uavs_sensed && worst2 <= hint * hint {
                    return worst2.sqrt();
                }
            }
        }
        let mut u = Nearest::new(&mut s.uavs, c.max_uavs_sensed);
        self.uav_grid.for_each_near(p, sensed_uav_reach, |it| {
            self.consider_uav(i, p, it, &mut u)
        });
        match s.uavs.last() {
            Some(&(worst2, _)) if s.uavs.len() == c.max_uavs_sensed => worst2.sqrt(),
            _ => f32::INFINITY,
        }
    }

    /// Reference implementation of sensing: scans every UAV, ball and pillar without the grid.
    /// Returns exactly what [`Env::observation`] holds for UAV `i` (tested on random worlds).
    pub fn sensed_entities_brute_force(&self, i: usize) -> Vec<Entity> {
        if !self.alive[i] {
            return Vec::new();
        }
        let c = &self.config;
        let mut s = SenseScratch::default();
        let mut u = Nearest::new(&mut s.uavs, c.max_uavs_sensed);
        let mut o = Nearest::new(&mut s.obstacles, c.max_obstacles_sensed);
        let p = self.pos[i];
        let items = (0..self.n)
            .map(|k| (ItemKind::Uav, k, self.pos[k]))
            .chain(
                self.balls
                    .iter()
                    .enumerate()
                    .map(|(k, b)| (ItemKind::Ball, k, b.pos_m)),
            )
            .chain(
                self.pillars
                    .iter()
                    .enumerate()
                    .map(|(k, a)| (ItemKind::Pillar, k, [a[0], a[1], 0.0])),
            );
        for (kind, k, pos) in items {
            let it = Item {
                pos,
                kind,
                index: k as u32,
            };
            match kind {
                ItemKind::Uav => self.consider_uav(i, p, &it, &mut u),
                _ => self.consider_obstacle(p, &it, &mut o),
            }
        }
        let mut out = Vec::new();
        self.emit(i, &s, &mut out);
        out
    }
}
