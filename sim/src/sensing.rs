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

/// Nearest-first bounded list keyed by (surface distance, id).
struct Nearest<'a> {
    list: &'a mut Vec<(f32, u32, Entity)>,
    cap: usize,
}

impl Nearest<'_> {
    #[inline]
    fn admits(&self, key: f32, id: u32) -> bool {
        if self.list.len() < self.cap {
            return true;
        }
        match self.list.last() {
            Some(&(k, j, _)) => key.total_cmp(&k).then(id.cmp(&j)).is_lt(),
            None => false,
        }
    }

    #[inline]
    fn offer(&mut self, key: f32, id: u32, e: Entity) {
        if !self.admits(key, id) {
            return;
        }
        if self.list.len() == self.cap {
            self.list.pop();
        }
        let at = self
            .list
            .iter()
            .position(|&(k, j, _)| key.total_cmp(&k).then(id.cmp(&j)).is_lt())
            .unwrap_or(self.list.len());
        self.list.insert(at, (key, id, e));
    }
}

/// Reusable selection buffers.
#[derive(Debug, Default)]
pub(crate) struct SenseScratch {
    uavs: Vec<(f32, u32, Entity)>,
    obstacles: Vec<(f32, u32, Entity)>,
}

impl Env {
    /// Offers one world item to UAV `i`'s selection.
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
                let d = sub(self.pos[k], p);
                let reach = range + c.uav_radius_m;
                let d2 = dot(d, d);
                if d2 > reach * reach {
                    return;
                }
                let key = d2.sqrt() - c.uav_radius_m;
                if u.admits(key, k as u32) {
                    u.offer(
                        key,
                        k as u32,
                        Entity {
                            kind: EntityKind::Uav,
                            rel_pos_m: d,
                            rel_vel_mps: sub(self.vel[k], self.vel[i]),
                            radius_m: c.uav_radius_m,
                        },
                    );
                }
            }
            ItemKind::Ball => {
                let b = &self.balls[k];
                let d = sub(b.pos_m, p);
                let reach = range + c.ball_radius_m;
                let d2 = dot(d, d);
                if d2 > reach * reach {
                    return;
                }
                let key = d2.sqrt() - c.ball_radius_m;
                o.offer(
                    key,
                    k as u32,
                    Entity {
                        kind: EntityKind::Obstacle,
                        rel_pos_m: d,
                        rel_vel_mps: sub(b.vel_mps, self.vel[i]),
                        radius_m: c.ball_radius_m,
                    },
                );
            }
            ItemKind::Pillar => {
                let axis = self.pillars[k];
                let d = [axis[0] - p[0], axis[1] - p[1], 0.0];
                let reach = range + c.pillar_radius_m;
                let d2 = d[0] * d[0] + d[1] * d[1];
                if d2 > reach * reach {
                    return;
                }
                let dist = d2.sqrt();
                let key = dist - c.pillar_radius_m;
                let id = (self.balls.len() + k) as u32;
                if !o.admits(key, id) {
                    return;
                }
                // The surface point facing the UAV; a UAV on the axis would have crashed, but
                // keep the entity defined (and deterministic) anyway.
                let rel = if dist > 1e-6 {
                    scale(d, key / dist)
                } else {
                    [c.pillar_radius_m, 0.0, 0.0]
                };
                o.offer(
                    key,
                    id,
                    Entity {
                        kind: EntityKind::Obstacle,
                        rel_pos_m: rel,
                        rel_vel_mps: scale(self.vel[i], -1.0),
                        radius_m: 0.0,
                    },
                );
            }
        }
    }

    /// Refills every flying UAV's entity buffer through the grid; also tracks min separation.
    pub(crate) fn sense_all(&mut self) {
        let mut scratch = std::mem::take(&mut self.sense_scratch);
        let mut ents = std::mem::take(&mut self.ents);
        ents.clear();
        let c = &self.config;
        let reach = c.sensing_radius_m + c.max_entity_radius_m();
        let mut min_sep = self.min_separation_m;
        for i in 0..self.n {
            self.ent_start[i] = ents.len() as u32;
            if !self.alive[i] {
                self.ent_len[i] = 0;
                continue;
            }
            let p = self.pos[i];
            scratch.uavs.clear();
            scratch.obstacles.clear();
            let mut u = Nearest {
                list: &mut scratch.uavs,
                cap: c.max_uavs_sensed,
            };
            let mut o = Nearest {
                list: &mut scratch.obstacles,
                cap: c.max_obstacles_sensed,
            };
            self.grid
                .for_each_near(p, reach, |it| self.consider(i, p, it, &mut u, &mut o));
            if let Some(&(key, _, _)) = scratch.uavs.first() {
                // key = centre distance − one radius; the nearest sensed UAV is the nearest UAV.
                min_sep = min_sep.min(key + c.uav_radius_m);
            }
            ents.extend(scratch.uavs.iter().map(|x| x.2));
            ents.extend(scratch.obstacles.iter().map(|x| x.2));
            self.ent_len[i] = ents.len() as u32 - self.ent_start[i];
        }
        self.min_separation_m = min_sep;
        self.ents = ents;
        self.sense_scratch = scratch;
    }

    /// Reference implementation of sensing: scans every UAV, ball and pillar without the grid.
    /// Returns exactly what [`Env::observation`] holds for UAV `i` (tested on random worlds).
    pub fn sensed_entities_brute_force(&self, i: usize) -> Vec<Entity> {
        if !self.alive[i] {
            return Vec::new();
        }
        let c = &self.config;
        let mut uavs = Vec::new();
        let mut obstacles = Vec::new();
        let mut u = Nearest {
            list: &mut uavs,
            cap: c.max_uavs_sensed,
        };
        let mut o = Nearest {
            list: &mut obstacles,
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
        uavs.iter().chain(obstacles.iter()).map(|x| x.2).collect()
    }
}
