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

/// Nearest-first bounded list keyed by (key, id); `key` is any monotone distance measure.
struct Nearest<'a> {
    list: &'a mut Vec<(f32, u32)>,
    cap: usize,
}

impl Nearest<'_> {
    #[inline]
    fn offer(&mut self, key: f32, id: u32) {
        let before = |&(k, j): &(f32, u32)| key.total_cmp(&k).then(id.cmp(&j)).is_lt();
        if self.list.len() == self.cap {
            match self.list.last() {
                Some(last) if before(last) => {
                    self.list.pop();
                }
                _ => return,
            }
        }
        let at = self.list.iter().position(before).unwrap_or(self.list.len());
        self.list.insert(at, (key, id));
    }
}

/// Reusable selection buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct SenseScratch {
    uavs: Vec<(f32, u32)>,
    obstacles: Vec<(f32, u32)>,
}

impl Env {
    /// Offers one world item to UAV `i`'s selection. UAVs are keyed by squared centre
    /// distance (all UAVs share one radius, so this orders like the surface distance without
    /// a square root); obstacles by surface distance, balls with ids `0..n_balls`, pillars after.
    #[inline]
    fn consider(&self, i: usize, p: V3, it: &Item, u: &mut Nearest<'_>, o: &mut Nearest<'_>) {
        let c = &self.config;
        let range = c.sensing_radius_m;
        let k = it.index as usize;
        match it.kind {
            ItemKind::Uav => {
                if k == i || !self.alive[k] {
                    return;
                }
                let d = sub(it.pos, p);
                let reach = range + c.uav_radius_m;
                let d2 = dot(d, d);
                if d2 <= reach * reach {
                    u.offer(d2, k as u32);
                }
            }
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
        let c = &self.config;
        let reach = c.sensing_radius_m + c.max_entity_radius_m();
        let mut min_sep2 = self.min_separation_m * self.min_separation_m;
        for i in 0..self.n {
            self.ent_start[i] = ents.len() as u32;
            if !self.alive[i] {
                self.ent_len[i] = 0;
                continue;
            }
            let p = self.pos[i];
            self.select(i, p, reach, &mut scratch);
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

    fn select(&self, i: usize, p: V3, reach: f32, s: &mut SenseScratch) {
        let c = &self.config;
        s.uavs.clear();
        s.obstacles.clear();
        let mut u = Nearest {
            list: &mut s.uavs,
            cap: c.max_uavs_sensed,
        };
        let mut o = Nearest {
            list: &mut s.obstacles,
            cap: c.max_obstacles_sensed,
        };
        self.grid
            .for_each_near(p, reach, |it| self.consider(i, p, it, &mut u, &mut o));
    }

    /// Reference implementation of sensing: scans every UAV, ball and pillar without the grid.
    /// Returns exactly what [`Env::observation`] holds for UAV `i` (tested on random worlds).
    pub fn sensed_entities_brute_force(&self, i: usize) -> Vec<Entity> {
        if !self.alive[i] {
            return Vec::new();
        }
        let c = &self.config;
        let mut s = SenseScratch::default();
        let mut u = Nearest {
            list: &mut s.uavs,
            cap: c.max_uavs_sensed,
        };
        let mut o = Nearest {
            list: &mut s.obstacles,
            cap: c.max_obstacles_sensed,
        };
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
            self.consider(i, p, &it, &mut u, &mut o);
        }
        let mut out = Vec::new();
        self.emit(i, &s, &mut out);
        out
    }
}
