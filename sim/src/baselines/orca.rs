//! ORCA baseline on `dodgy_3d` 0.5, built only from what a UAV senses ([`Env::observation`]).
//!
//! Per flying UAV, every step, in the UAV's own frame (itself at the origin):
//! - sensed UAVs are reciprocal agents (equal responsibility, each takes half the avoidance);
//! - sensed balls are non-reciprocal moving agents with their velocity (responsibility 0, so
//!   the UAV takes all of it);
//! - a sensed pillar point is turned back into a static sphere proxy: centre on the pillar
//!   axis at the UAV's height, radius the pillar radius, so the proxy touches the pillar's
//!   nearest point and matches its cross-section there;
//! - each wall, the floor and the ceiling closer than [`OrcaConfig::wall_range_m`] is a static
//!   sphere proxy of radius [`OrcaConfig::wall_proxy_radius_m`] touching the face at the
//!   UAV's nearest point from outside the corridor (locally close to the plane).
//!
//! The preferred velocity is full speed at the goal; the answer is at most `max_speed`.
//! ORCA assumes velocity changes are instant, but ours are limited to 0.4 m/s per step, so the
//! own radius is inflated by [`OrcaConfig::safety_margin_m`].
//!
//! Determinism: `dodgy_3d` draws from the thread RNG in exactly one case — two overlapping
//! agents whose relative velocity equals their offset divided by the time step (e.g. both at
//! the same point with the same velocity). That case is detected and the neighbour's proxy is
//! moved 1 mm up before the call, so every run of a seed is identical.

use std::borrow::Cow;

use dodgy_3d::{Agent, AvoidanceOptions, Vec3};
use dsrnet_runtime::EntityKind;

use crate::controller::Controller;
use crate::env::Env;

/// ORCA parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct OrcaConfig {
    /// How far ahead collisions are avoided, seconds (one horizon for all constraints in
    /// `dodgy_3d` 0.5). Default 2.0 s: long enough to turn away from a head-on neighbour at
    /// 4 m/s closing speed and 0.4 m/s per step of velocity change, short enough not to freeze
    /// in the crowded start zones.
    pub time_horizon_s: f32,
    /// Added to the own radius, metres. Default 0.1 m.
    pub safety_margin_m: f32,
    /// Faces with a clearance below this become proxies, metres. Default 2.0 m.
    pub wall_range_m: f32,
    /// Radius of a face's sphere proxy, metres. Default 5.0 m.
    pub wall_proxy_radius_m: f32,
}

impl Default for OrcaConfig {
    fn default() -> Self {
        OrcaConfig {
            time_horizon_s: 2.0,
            safety_margin_m: 0.1,
            wall_range_m: 2.0,
            wall_proxy_radius_m: 5.0,
        }
    }
}

/// The ORCA controller.
#[derive(Clone, Debug)]
pub struct Orca {
    config: OrcaConfig,
    neighbours: Vec<Agent>,
}

impl Orca {
    /// An ORCA controller with `config`.
    pub fn new(config: OrcaConfig) -> Self {
        Orca {
            config,
            neighbours: Vec::new(),
        }
    }

    /// Fills `self.neighbours` for UAV `i`; returns the UAV's own agent.
    fn build(&mut self, env: &Env, i: usize) -> Agent {
        let c = env.config();
        let obs = env.observation(i);
        let own_vel = Vec3::from_array(obs.own.vel_mps);
        let me = Agent {
            position: Vec3::ZERO,
            velocity: own_vel,
            radius: obs.own.radius_m + self.config.safety_margin_m,
            avoidance_responsibility: 1.0,
        };
        self.neighbours.clear();
        for e in obs.entities {
            let rel = Vec3::from_array(e.rel_pos_m);
            let vel = own_vel + Vec3::from_array(e.rel_vel_mps);
            let agent = match e.kind {
                EntityKind::Uav => Agent {
                    position: rel,
                    velocity: vel,
                    radius: e.radius_m,
                    avoidance_responsibility: 1.0,
                },
                EntityKind::Obstacle if e.radius_m > 0.0 => Agent {
                    position: rel,
                    velocity: vel,
                    radius: e.radius_m,
                    avoidance_responsibility: 0.0,
                },
                EntityKind::Obstacle => {
                    // A pillar's nearest point: push it back to the axis.
                    let h = Vec3::new(rel.x, rel.y, 0.0);
                    let dir = h.try_normalize().unwrap_or(Vec3::X);
                    Agent {
                        position: rel + dir * c.pillar_radius_m,
                        velocity: Vec3::ZERO,
                        radius: c.pillar_radius_m,
                        avoidance_responsibility: 0.0,
                    }
                }
            };
            self.neighbours.push(agent);
        }
        let rw = self.config.wall_proxy_radius_m;
        for (face, &clearance) in obs.own.wall_clearance_m.iter().enumerate() {
            if clearance >= self.config.wall_range_m {
                continue;
            }
            // Faces are [x_lo, x_hi, y_lo, y_hi, z_lo, z_hi]; the proxy sits outside the face.
            let sign = if face % 2 == 0 { -1.0 } else { 1.0 };
            let mut p = [0.0f32; 3];
            p[face / 2] = sign * (clearance + rw);
            self.neighbours.push(Agent {
                position: Vec3::from_array(p),
                velocity: Vec3::ZERO,
                radius: rw,
                avoidance_responsibility: 0.0,
            });
        }
        let dt = c.dt_s;
        for n in &mut self.neighbours {
            guard_coincident(&me, n, dt);
        }
        me
    }
}

/// Moves `n` 1 mm up when `dodgy_3d` would otherwise pick a random direction (see module doc).
fn guard_coincident(me: &Agent, n: &mut Agent, dt: f32) {
    let rel = n.position - me.position;
    let sum_r = me.radius + n.radius;
    if rel.length_squared() > sum_r * sum_r {
        return;
    }
    let w = (me.velocity - n.velocity) - rel / dt;
    let recip = w.length_recip();
    if !(recip.is_finite() && recip > 0.0) {
        n.position += Vec3::new(0.0, 0.0, 1e-3);
    }
}

impl Controller for Orca {
    fn commands(&mut self, env: &Env, out: &mut [[f32; 3]]) {
        let c = env.config();
        let v_max = c.max_speed_mps;
        let options = AvoidanceOptions {
            time_horizon: self.config.time_horizon_s,
        };
        for (i, cmd) in out.iter_mut().enumerate() {
            if !env.alive()[i] {
                *cmd = [0.0; 3];
                continue;
            }
            let me = self.build(env, i);
            let goal = Vec3::from_array(env.own_state(i).goal_rel_m);
            let preferred = goal.normalize_or_zero() * v_max;
            let cows: Vec<Cow<'_, Agent>> = self.neighbours.iter().map(Cow::Borrowed).collect();
            let v = me.compute_avoiding_velocity(&cows, preferred, v_max, c.dt_s, &options);
            *cmd = if v.is_finite() {
                v.to_array()
            } else {
                [0.0; 3]
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn agent(p: [f32; 3], v: [f32; 3], r: f32) -> Agent {
        Agent {
            position: Vec3::from_array(p),
            velocity: Vec3::from_array(v),
            radius: r,
            avoidance_responsibility: 1.0,
        }
    }

    #[test]
    fn coincident_agents_are_separated_before_dodgy_could_draw_randomly() {
        let me = agent([0.0; 3], [1.0, 0.0, 0.0], 0.3);
        let mut n = agent([0.0; 3], [1.0, 0.0, 0.0], 0.2);
        guard_coincident(&me, &mut n, 0.1);
        assert_eq!(n.position, Vec3::new(0.0, 0.0, 1e-3));
        // The same call twice gives the same answer (no thread-RNG draw).
        let opts = AvoidanceOptions { time_horizon: 2.0 };
        let run =
            || me.compute_avoiding_velocity(&[Cow::Borrowed(&n)], Vec3::X * 2.0, 2.0, 0.1, &opts);
        assert_eq!(run(), run());
        // Agents apart are left alone.
        let mut far = agent([3.0, 0.0, 0.0], [0.0; 3], 0.2);
        guard_coincident(&me, &mut far, 0.1);
        assert_eq!(far.position, Vec3::new(3.0, 0.0, 0.0));
    }

    /// Under the robustness presets ORCA's neighbours are the corrupted observation's
    /// entities (what every controller is given), not the exact world.
    #[test]
    fn neighbours_come_from_the_corrupted_observation() {
        use crate::config::ScenarioConfig;
        for c in [
            ScenarioConfig::pathway_v1_noise(),
            ScenarioConfig::pathway_v1_latency(),
        ] {
            let mut env = Env::new(c, 8).unwrap();
            env.reset(4);
            let mut orca = Orca::new(OrcaConfig::default());
            let mut cmds = vec![[0.0f32; 3]; 8];
            let mut differs = false;
            for _ in 0..10 {
                for i in (0..8).filter(|&i| env.alive()[i]) {
                    orca.build(&env, i);
                    let obs = env.observation(i);
                    let own = Vec3::from_array(obs.own.vel_mps);
                    let uavs = obs.entities.iter().filter(|e| e.kind == EntityKind::Uav);
                    for (agent, e) in orca.neighbours.iter().zip(uavs) {
                        assert_eq!(agent.position, Vec3::from_array(e.rel_pos_m));
                        assert_eq!(agent.velocity, own + Vec3::from_array(e.rel_vel_mps));
                    }
                    differs |= obs.entities != env.clean_observation(i).entities;
                }
                orca.commands(&env, &mut cmds);
                env.step_velocities(&cmds);
            }
            assert!(differs, "the faults should corrupt something");
        }
    }
}
