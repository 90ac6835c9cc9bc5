//! Swept collision checks for one step (positions move linearly from `prev_pos` to `pos`).
//!
//! - UAV–UAV: closest approach of the two centres over the step ≤ 2 · UAV radius.
//! - UAV–ball: closest approach of UAV centre and ball centre (the ball moving along the chord
//!   of its step, exact except in a step where it bounces) ≤ UAV radius + ball radius.
//! - UAV–pillar: horizontal closest approach to the axis ≤ UAV radius + pillar radius
//!   (pillars span floor to ceiling).
//! - UAV–wall: clearance to any face ≤ UAV radius at the end of the step (the distance to a
//!   plane along a straight path is smallest at an end, and the start was checked last step).

use crate::env::{Env, UavEvent};
use crate::geometry::{dot, sub, swept_min_dist2, swept_min_dist2_xy};
use crate::grid::ItemKind;

impl Env {
    /// Marks this step's collisions in `events` and fills `nearest_gap_m` for the reward.
    pub(crate) fn detect_collisions(&mut self, events: &mut [UavEvent]) {
        let c = &self.config;
        let r = c.uav_radius_m;
        let ball_speed = if c.n_balls > 0 {
            c.ball_speed_mps[1]
        } else {
            0.0
        };
        // Anything that can touch UAV i this step ends within these horizontal distances of
        // it (the UAV reach also covers the proximity-reward range).
        let uav_reach = (2.0 * r + 2.0 * c.max_speed_mps * c.dt_s)
            .max(2.0 * r + c.reward.proximity_range_m)
            + 1e-3;
        let obstacle_reach = r
            + c.ball_radius_m.max(c.pillar_radius_m)
            + (c.max_speed_mps + ball_speed) * c.dt_s
            + 1e-3;
        let uav2 = (2.0 * r) * (2.0 * r);
        let ball2 = (r + c.ball_radius_m) * (r + c.ball_radius_m);
        let pillar2 = (r + c.pillar_radius_m) * (r + c.pillar_radius_m);
        let (lo, hi) = (c.corridor_min_m, c.corridor_max_m);
        let cap_m = c.sensing_radius_m;

        let Env {
            uav_grid,
            obstacle_grid,
            pos,
            prev_pos,
            alive,
            balls,
            prev_ball_pos,
            pillars,
            nearest_gap_m,
            min_separation_m,
            n,
            ..
        } = self;
        nearest_gap_m.iter_mut().for_each(|g| *g = f32::INFINITY);
        for i in 0..*n {
            if !alive[i] {
                continue;
            }
            let p0 = prev_pos[i];
            let p1 = pos[i];
            let disp = sub(p1, p0);
            uav_grid.for_each_near(p1, uav_reach, |it| {
                let k = it.index as usize;
                if k <= i {
                    return;
                }
                let rel0 = sub(prev_pos[k], p0);
                let d = sub(sub(pos[k], prev_pos[k]), disp);
                let m2 = swept_min_dist2(rel0, d);
                if m2 <= uav2 {
                    events[i].uav_collision = true;
                    events[k].uav_collision = true;
                }
                if m2 < *min_separation_m * *min_separation_m {
                    *min_separation_m = m2.sqrt().min(cap_m);
                }
                let e = sub(pos[k], p1);
                let gap = dot(e, e).sqrt() - 2.0 * r;
                nearest_gap_m[i] = nearest_gap_m[i].min(gap);
                nearest_gap_m[k] = nearest_gap_m[k].min(gap);
            });
            obstacle_grid.for_each_near(p1, obstacle_reach, |it| {
                let k = it.index as usize;
                let hit = match it.kind {
                    ItemKind::Ball => {
                        let rel0 = sub(prev_ball_pos[k], p0);
                        let d = sub(sub(balls[k].pos_m, prev_ball_pos[k]), disp);
                        swept_min_dist2(rel0, d) <= ball2
                    }
                    ItemKind::Pillar => {
                        let rel0 = [pillars[k][0] - p0[0], pillars[k][1] - p0[1]];
                        swept_min_dist2_xy(rel0, [-disp[0], -disp[1]]) <= pillar2
                    }
                    ItemKind::Uav => false,
                };
                events[i].obstacle_collision |= hit;
            });
            let touches_wall = (0..3).any(|a| p1[a] - lo[a] <= r || hi[a] - p1[a] <= r);
            if touches_wall {
                events[i].obstacle_collision = true;
            }
        }
    }
}
