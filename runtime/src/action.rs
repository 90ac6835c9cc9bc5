//! The discrete action set and its mapping to a world-frame velocity command.
//!
//! Actions are defined in the goal-aligned frame ([`crate::frame::GoalFrame`]): "forward" is
//! toward the goal, "left" is to the left of that horizontally. The sim and the UAV both call
//! [`Action::velocity_command`], so what the policy chose is exactly what is flown.

use crate::frame::GoalFrame;
use crate::observation::OwnState;

/// Version of the action set; recorded in every model file.
pub const ACTION_SET_VERSION: u16 = 1;

/// Number of discrete actions (`A`).
pub const N_ACTIONS: usize = 9;

/// A discrete velocity command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Action {
    /// Zero velocity: the safe fallback.
    Hover = 0,
    /// Full speed straight at the goal (3-D, so the goal's height is reached too).
    Forward = 1,
    /// Full speed, 45° left of the goal direction (horizontal), keeping the goal's climb rate.
    ForwardLeft = 2,
    /// Full speed, 45° right of the goal direction.
    ForwardRight = 3,
    /// Full speed sideways to the left.
    Left = 4,
    /// Full speed sideways to the right.
    Right = 5,
    /// Full speed straight up.
    Up = 6,
    /// Full speed straight down.
    Down = 7,
    /// Full speed horizontally away from the goal.
    Backward = 8,
}

/// Every action, indexed by its Q-value position.
pub const ALL_ACTIONS: [Action; N_ACTIONS] = [
    Action::Hover,
    Action::Forward,
    Action::ForwardLeft,
    Action::ForwardRight,
    Action::Left,
    Action::Right,
    Action::Up,
    Action::Down,
    Action::Backward,
];

impl Action {
    /// The action at Q-value index `i`, or `None` when `i >= N_ACTIONS`.
    pub fn from_index(i: usize) -> Option<Action> {
        ALL_ACTIONS.get(i).copied()
    }

    /// This action's Q-value index.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// World-frame velocity command (m/s) for a UAV in `own` state with speed limit `v_max_mps`.
    ///
    /// Every command has speed `v_max_mps` except `Hover` (0). Non-finite state gives hover.
    pub fn velocity_command(self, own: &OwnState, v_max_mps: f32) -> [f32; 3] {
        let frame = GoalFrame::from_goal(own.goal_rel_m);
        let g = frame.to_local(own.goal_rel_m);
        let goal_dist = libm::sqrtf(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        // Unit goal direction in the goal frame: (cos θ, 0, sin θ) with θ the climb angle.
        let (fwd_h, fwd_z) = if goal_dist.is_finite() && goal_dist > 1e-6 {
            (g[0] / goal_dist, g[2] / goal_dist)
        } else {
            (1.0, 0.0)
        };
        const DIAG: f32 = core::f32::consts::FRAC_1_SQRT_2;
        let local = match self {
            Action::Hover => [0.0, 0.0, 0.0],
            Action::Forward => [fwd_h, 0.0, fwd_z],
            Action::ForwardLeft => scale_to_unit([fwd_h * DIAG, fwd_h.max(0.0) * DIAG, fwd_z]),
            Action::ForwardRight => scale_to_unit([fwd_h * DIAG, -fwd_h.max(0.0) * DIAG, fwd_z]),
            Action::Left => [0.0, 1.0, 0.0],
            Action::Right => [0.0, -1.0, 0.0],
            Action::Up => [0.0, 0.0, 1.0],
            Action::Down => [0.0, 0.0, -1.0],
            Action::Backward => [-1.0, 0.0, 0.0],
        };
        let w = frame.to_world(local);
        let out = [w[0] * v_max_mps, w[1] * v_max_mps, w[2] * v_max_mps];
        if out.iter().all(|c| c.is_finite()) {
            out
        } else {
            [0.0; 3]
        }
    }
}

/// `v / |v|`, or `v` unchanged when it is (near) zero.
fn scale_to_unit(v: [f32; 3]) -> [f32; 3] {
    let n = libm::sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if n > 1e-6 {
        [v[0] / n, v[1] / n, v[2] / n]
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn own(goal: [f32; 3]) -> OwnState {
        OwnState {
            vel_mps: [0.0; 3],
            goal_rel_m: goal,
            wall_clearance_m: [5.0; 6],
            radius_m: 0.2,
        }
    }

    fn norm(v: [f32; 3]) -> f32 {
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }

    #[test]
    fn forward_points_at_goal_at_full_speed() {
        let o = own([-30.0, 4.0, 1.0]);
        let v = Action::Forward.velocity_command(&o, 2.0);
        assert!((norm(v) - 2.0).abs() < 1e-5);
        let g = o.goal_rel_m;
        let cos = (v[0] * g[0] + v[1] * g[1] + v[2] * g[2]) / (norm(v) * norm(g));
        assert!(cos > 0.99999, "cos = {cos}");
    }

    #[test]
    fn every_action_has_its_speed_and_left_is_left() {
        let o = own([10.0, 0.0, 0.0]);
        for a in ALL_ACTIONS {
            let v = a.velocity_command(&o, 2.0);
            let want = if a == Action::Hover { 0.0 } else { 2.0 };
            assert!((norm(v) - want).abs() < 1e-5, "{a:?}: {v:?}");
            assert_eq!(Action::from_index(a.index()), Some(a));
        }
        // Goal due east: left is north (+y).
        assert!(Action::Left.velocity_command(&o, 2.0)[1] > 1.99);
        // Goal due west: left is south.
        assert!(Action::Left.velocity_command(&own([-10.0, 0.0, 0.0]), 2.0)[1] < -1.99);
        assert_eq!(Action::from_index(N_ACTIONS), None);
    }

    #[test]
    fn non_finite_state_gives_hover() {
        let o = own([f32::NAN, 1.0, 0.0]);
        for a in ALL_ACTIONS {
            assert!(a.velocity_command(&o, 2.0).iter().all(|c| c.is_finite()));
        }
        assert_eq!(
            Action::Forward.velocity_command(&o, f32::INFINITY),
            [0.0; 3]
        );
    }
}
