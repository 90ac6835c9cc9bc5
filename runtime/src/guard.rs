//! An optional boundary guard: keeps a UAV able to stop before the flight box's faces.
//!
//! The network has no hard notion of the walls, floor and ceiling; it learned them from
//! crashes, and in crowds it still flies into them now and then. Their distances, though, are
//! exact in the own state ([`OwnState::wall_clearance_m`]), and the UAV's dynamics are known:
//! each step the velocity moves toward the command by at most `a_max · dt` and is capped at
//! `v_max`, then the UAV flies straight at it for `dt`. So for every action the guard predicts
//! where one step of it leaves the UAV, and how far it would still travel if it braked
//! ([`Action::Hover`]) from then on, and calls the action *safe* when, at the end of that
//! braking, every face is still more than the UAV radius plus a margin away.
//!
//! [`BoundaryGuard::choose`] keeps the policy's action when it is safe, and otherwise flies the
//! safe action with the highest Q-value (the lowest index on ties, like the policy's argmax).
//! The plan is recursively feasible: whatever safe action was flown, braking from the next
//! state is by construction safe, so once a UAV starts inside the safe set, a guarded UAV never
//! touches a face under these dynamics. Only when no action is safe (a UAV started too close,
//! or the dynamics differ from the guard's) does it fly the action that ends farthest from the
//! faces.
//!
//! Like PX4's collision prevention it is a layer *after* the policy, so it is off unless the
//! caller uses it: [`crate::Model::decide`] is unchanged. It is plain `f32` arithmetic
//! (with `libm`'s `sqrtf` and `floorf`), so its choice is the same on every IEEE-754 target.
use crate::action::{Action, ActionSet, MAX_ACTIONS};
use crate::model::Decision;
use crate::observation::OwnState;

/// Most braking steps a valid guard plans: `v_max / (a_max · dt)` may not exceed it, so the
/// braking sum below is over a bounded count.
pub const MAX_BRAKING_STEPS: f32 = 1024.0;

/// The UAV dynamics and margin the guard plans with; see the [module docs](self).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryGuard {
    /// Speed limit, m/s: what [`Action::velocity_command`] is given, and the cap on the
    /// velocity after each step.
    pub v_max_mps: f32,
    /// Acceleration limit the velocity tracks the command under, m/s².
    pub a_max_mps2: f32,
    /// Decision and integration step, seconds.
    pub dt_s: f32,
    /// Clearance kept beyond the UAV radius at the end of braking, metres. It absorbs the
    /// rounding between the guard's prediction and the flight (micrometres in the sim) and
    /// any error in the sensed clearances on a real UAV.
    pub margin_m: f32,
}

/// A guard parameter that is not a finite positive number (or a zero-or-positive margin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InvalidGuard {
    /// The parameter's field name.
    pub field: &'static str,
    /// Its value.
    pub value: f32,
}

impl core::fmt::Display for InvalidGuard {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.field == "v_max_mps / (a_max_mps2 * dt_s)" {
            write!(
                f,
                "boundary guard: {} = {} is above {MAX_BRAKING_STEPS} braking steps",
                self.field, self.value
            )
        } else if self.field == "margin_m" {
            write!(
                f,
                "boundary guard: margin_m must be finite and ≥ 0, found {}",
                self.value
            )
        } else {
            write!(
                f,
                "boundary guard: {} must be finite and > 0, found {}",
                self.field, self.value
            )
        }
    }
}

impl core::error::Error for InvalidGuard {}

/// What the guard flies for one decision.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Guarded {
    /// The action to fly.
    pub action: Action,
    /// Whether it differs from the policy's [`Decision::action`].
    pub overridden: bool,
}

impl BoundaryGuard {
    /// The margin [`BoundaryGuard::new`] keeps, metres: 5 cm.
    pub const DEFAULT_MARGIN_M: f32 = 0.05;

    /// The guard for `pathway-v1`'s dynamics (2 m/s, 4 m/s², 0.1 s) with the default margin.
    pub const PATHWAY_V1: BoundaryGuard = BoundaryGuard::new(2.0, 4.0, 0.1);

    /// A guard for these dynamics with the [default margin](Self::DEFAULT_MARGIN_M).
    pub const fn new(v_max_mps: f32, a_max_mps2: f32, dt_s: f32) -> Self {
        BoundaryGuard {
            v_max_mps,
            a_max_mps2,
            dt_s,
            margin_m: Self::DEFAULT_MARGIN_M,
        }
    }

    /// Checks every parameter; a guard that passes never divides by zero or loops unbounded.
    pub fn validate(&self) -> Result<(), InvalidGuard> {
        let positive = [
            ("v_max_mps", self.v_max_mps),
            ("a_max_mps2", self.a_max_mps2),
            ("dt_s", self.dt_s),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(InvalidGuard { field, value });
            }
        }
        if !(self.margin_m.is_finite() && self.margin_m >= 0.0) {
            return Err(InvalidGuard {
                field: "margin_m",
                value: self.margin_m,
            });
        }
        let steps = self.v_max_mps / (self.a_max_mps2 * self.dt_s);
        if !(steps.is_finite() && steps <= MAX_BRAKING_STEPS) {
            return Err(InvalidGuard {
                field: "v_max_mps / (a_max_mps2 * dt_s)",
                value: steps,
            });
        }
        Ok(())
    }

    /// The action to fly for `decision`, made on an observation whose own state is `own`.
    ///
    /// A fallback decision ([`Decision::fallback`] set) is kept as it is: it is already
    /// [`Action::Hover`], the brake. Assumes a [validated](Self::validate) guard; an invalid
    /// one still returns one of the decision's actions, without panicking.
    pub fn choose(&self, decision: &Decision, own: &OwnState) -> Guarded {
        let keep = Guarded {
            action: decision.action,
            overridden: false,
        };
        if decision.fallback.is_some() {
            return keep;
        }
        let set = decision.action_set;
        if self.is_safe(decision.action, own) {
            return keep;
        }
        let action = self
            .best_safe(set, &decision.q, own)
            .unwrap_or_else(|| self.farthest_from_faces(set, own));
        Guarded {
            action,
            overridden: action != decision.action,
        }
    }

    /// Whether flying `action` for one step, then braking, keeps every face more than
    /// `radius + margin` away.
    pub fn is_safe(&self, action: Action, own: &OwnState) -> bool {
        // A NaN margin (non-finite state) compares false: unsafe.
        self.end_margin_m(action, own) > 0.0
    }

    /// The smallest clearance, minus the UAV radius and the margin, over the six faces at the
    /// end of one step of `action` followed by braking to a stop, metres. Positive is safe;
    /// NaN when the own state is not finite.
    pub fn end_margin_m(&self, action: Action, own: &OwnState) -> f32 {
        let state_finite = own.vel_mps.iter().all(|v| v.is_finite())
            && own.wall_clearance_m.iter().all(|c| c.is_finite())
            && own.radius_m.is_finite();
        if !state_finite {
            return f32::NAN;
        }
        let v1 = self.velocity_after_step(action.velocity_command(own, self.v_max_mps), own);
        let travel = self.braking_travel_m(v1);
        let c = own.wall_clearance_m;
        let keep = own.radius_m + self.margin_m;
        let mut worst = f32::INFINITY;
        for axis in 0..3 {
            // Moving +axis eats the high face's clearance and adds to the low face's.
            let d = v1[axis] * self.dt_s + travel[axis];
            let low = c[2 * axis] + d - keep;
            let high = c[2 * axis + 1] - d - keep;
            // `min` would drop a NaN (an invalid guard's); keep it, so it is never called safe.
            for m in [low, high] {
                if m.is_nan() {
                    return f32::NAN;
                }
                worst = worst.min(m);
            }
        }
        worst
    }

    /// The velocity after one step under `command_mps`, as the sim integrates it: move toward
    /// the command by at most `a_max · dt`, then cap at `v_max`.
    fn velocity_after_step(&self, command_mps: [f32; 3], own: &OwnState) -> [f32; 3] {
        let v0 = own.vel_mps;
        let cmd = clamp_norm(command_mps, self.v_max_mps);
        let dv = clamp_norm(
            [cmd[0] - v0[0], cmd[1] - v0[1], cmd[2] - v0[2]],
            self.a_max_mps2 * self.dt_s,
        );
        clamp_norm(
            [v0[0] + dv[0], v0[1] + dv[1], v0[2] + dv[2]],
            self.v_max_mps,
        )
    }

    /// How far a UAV at velocity `v_mps` travels while braking to a stop under hover, metres,
    /// per axis. Hover lowers the speed by `h = a_max · dt` per step along the velocity, so
    /// after `j` steps it flies at `s − j·h` for `dt`; summed over the `m = ⌊s / h⌋` steps
    /// that still move, `dt · (m·s − h·m(m+1)/2)` along the unit velocity.
    fn braking_travel_m(&self, v_mps: [f32; 3]) -> [f32; 3] {
        let speed = libm::sqrtf(v_mps[0] * v_mps[0] + v_mps[1] * v_mps[1] + v_mps[2] * v_mps[2]);
        if speed.is_nan() || speed <= 0.0 {
            return [0.0; 3];
        }
        let h = self.a_max_mps2 * self.dt_s;
        let m = libm::floorf(speed / h).min(MAX_BRAKING_STEPS);
        let distance = self.dt_s * (m * speed - h * m * (m + 1.0) * 0.5);
        let k = distance.max(0.0) / speed;
        [v_mps[0] * k, v_mps[1] * k, v_mps[2] * k]
    }

    /// The safe action of `set` with the highest Q-value (lowest index on ties), if any.
    fn best_safe(&self, set: ActionSet, q: &[f32; MAX_ACTIONS], own: &OwnState) -> Option<Action> {
        let mut best: Option<(Action, f32)> = None;
        for (&action, &value) in set.actions().iter().zip(q.iter()) {
            if !self.is_safe(action, own) {
                continue;
            }
            if best.is_none_or(|(_, b)| value > b) {
                best = Some((action, value));
            }
        }
        best.map(|(a, _)| a)
    }

    /// The action of `set` whose braking ends farthest from the faces (lowest index on ties;
    /// [`Action::Hover`] when every margin is NaN).
    fn farthest_from_faces(&self, set: ActionSet, own: &OwnState) -> Action {
        let mut best = (Action::Hover, f32::NEG_INFINITY);
        for &action in set.actions() {
            let m = self.end_margin_m(action, own);
            if m > best.1 {
                best = (action, m);
            }
        }
        best.0
    }
}

/// `v` scaled down to length `max` if longer; zero if not finite (the sim's rule).
fn clamp_norm(v: [f32; 3], max: f32) -> [f32; 3] {
    if !v.iter().all(|c| c.is_finite()) {
        return [0.0; 3];
    }
    let n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if n2 > max * max {
        let k = max / libm::sqrtf(n2);
        [v[0] * k, v[1] * k, v[2] * k]
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn own_at(vel_mps: [f32; 3], wall_clearance_m: [f32; 6]) -> OwnState {
        OwnState {
            vel_mps,
            goal_rel_m: [20.0, 0.0, 0.0],
            wall_clearance_m,
            radius_m: 0.2,
        }
    }

    fn decision(action: Action, q: [f32; MAX_ACTIONS]) -> Decision {
        Decision {
            action,
            q,
            action_set: ActionSet::V1,
            fallback: None,
        }
    }

    #[test]
    fn braking_travel_is_the_discrete_sum() {
        let g = BoundaryGuard::PATHWAY_V1;
        // 2 m/s, 0.4 m/s per step: 1.6 + 1.2 + 0.8 + 0.4 = 4.0 m/s·steps, 0.4 m.
        let t = g.braking_travel_m([2.0, 0.0, 0.0]);
        assert!((t[0] - 0.4).abs() < 1e-6, "{t:?}");
        assert_eq!(g.braking_travel_m([0.3, 0.0, 0.0]), [0.0; 3]);
        assert_eq!(g.braking_travel_m([0.0; 3]), [0.0; 3]);
    }

    #[test]
    fn a_uav_far_from_the_faces_keeps_the_policys_action() {
        let g = BoundaryGuard::PATHWAY_V1;
        let own = own_at([2.0, 0.0, 0.0], [10.0, 30.0, 6.0, 6.0, 3.0, 3.0]);
        let mut q = [0.0; MAX_ACTIONS];
        q[Action::Forward.index()] = 1.0;
        let out = g.choose(&decision(Action::Forward, q), &own);
        assert_eq!(
            out,
            Guarded {
                action: Action::Forward,
                overridden: false
            }
        );
    }

    #[test]
    fn heading_into_a_side_wall_gives_the_next_best_safe_action() {
        let g = BoundaryGuard::PATHWAY_V1;
        // 0.7 m from the left wall (y high) and flying at it at 2 m/s: Left, ForwardLeft and
        // Forward cannot stop in time (0.85, 0.78 and 0.71 m with radius and margin); braking
        // and Right can (0.65 m).
        let own = own_at([0.0, 2.0, 0.0], [10.0, 30.0, 11.3, 0.7, 3.0, 3.0]);
        let mut q = [0.0; MAX_ACTIONS];
        q[Action::Left.index()] = 2.0;
        q[Action::ForwardLeft.index()] = 1.5;
        q[Action::Right.index()] = 1.0;
        let out = g.choose(&decision(Action::Left, q), &own);
        assert!(out.overridden);
        assert_eq!(
            out.action,
            Action::Right,
            "ForwardLeft still closes on the wall"
        );
        for a in [Action::Left, Action::ForwardLeft, Action::Forward] {
            assert!(!g.is_safe(a, &own), "{a:?}");
        }
        assert!(g.is_safe(Action::Hover, &own));
        assert!(g.is_safe(Action::Right, &own));
    }

    #[test]
    fn with_no_safe_action_it_flies_the_one_that_ends_farthest_out() {
        let g = BoundaryGuard::PATHWAY_V1;
        // At rest inside the margin of the floor: even climbing cannot get 0.25 m clear in a
        // step and its braking (0.18 + 0.06 m), but it ends farthest out.
        let own = own_at([0.0; 3], [10.0, 30.0, 6.0, 6.0, 0.18, 5.82]);
        let q = [0.0; MAX_ACTIONS];
        let out = g.choose(&decision(Action::Hover, q), &own);
        assert_eq!(out.action, Action::Up);
        assert!(out.overridden);
    }

    #[test]
    fn fallbacks_and_non_finite_state_stay_hover() {
        let g = BoundaryGuard::PATHWAY_V1;
        let own = own_at([f32::NAN, 0.0, 0.0], [10.0, 30.0, 6.0, 6.0, 3.0, 3.0]);
        assert!(g.end_margin_m(Action::Forward, &own).is_nan());
        let d = Decision {
            fallback: Some(crate::FallbackReason::NonFiniteOutput),
            ..decision(Action::Hover, [0.0; MAX_ACTIONS])
        };
        assert_eq!(g.choose(&d, &own).action, Action::Hover);
        let mut bad = own;
        bad.wall_clearance_m[3] = f32::NAN;
        bad.vel_mps = [0.0; 3];
        let out = g.choose(&decision(Action::Forward, [1.0; MAX_ACTIONS]), &bad);
        assert_eq!(out.action, Action::Hover);
    }

    #[test]
    fn invalid_parameters_are_named() {
        let mut g = BoundaryGuard::PATHWAY_V1;
        assert_eq!(g.validate(), Ok(()));
        g.dt_s = 0.0;
        let e = g.validate().unwrap_err();
        assert_eq!(e.field, "dt_s");
        assert!(e.to_string().contains("dt_s must be finite and > 0"));
        g = BoundaryGuard::PATHWAY_V1;
        g.margin_m = f32::NAN;
        assert_eq!(g.validate().unwrap_err().field, "margin_m");
        g = BoundaryGuard::PATHWAY_V1;
        g.a_max_mps2 = 1e-6;
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("braking steps"));
    }
}
