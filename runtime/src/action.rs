//! The discrete action sets and their mapping to a world-frame velocity command.
//!
//! Actions are defined in the goal-aligned frame ([`crate::frame::GoalFrame`]): "forward" is
//! toward the goal, "left" is to the left of that horizontally. The sim and the UAV both call
//! [`Action::velocity_command`], so what the policy chose is exactly what is flown.
//!
//! A model is trained for one [`ActionSet`], recorded in its file (`docs/FORMAT.md`):
//!
//! | Q-value index | [`ActionSet::V1`] (9 actions) | [`ActionSet::V2`] (17 actions) |
//! |---|---|---|
//! | 0 | [`Action::Hover`] | [`Action::Hover`] |
//! | 1 ..= 8 | the eight directions at full speed | the same |
//! | 9 ..= 16 | — | the same eight directions, in the same order, at half speed |
//!
//! Set 2 extends set 1, so an index names the same action in both, and the safe fallback,
//! [`Action::Hover`], is index 0 in both.

use serde::{Deserialize, Serialize};

use crate::frame::GoalFrame;
use crate::observation::OwnState;

/// Largest number of discrete actions in any set ([`ActionSet::V2`]): the length of every
/// Q-value buffer in the runtime, of which a model uses the first [`ActionSet::len`].
pub const MAX_ACTIONS: usize = 17;

/// Fraction of `v_max` the half-speed actions of [`ActionSet::V2`] fly at. A power of two, so
/// the half-speed command is the full-speed one with its exponent lowered: exact, and the
/// same bits on every IEEE-754 target.
const HALF_SPEED: f32 = 0.5;

/// A discrete velocity command.
///
/// The discriminant is the action's Q-value index ([`Action::index`]), the same in every
/// [`ActionSet`] that contains it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Action {
    /// Zero velocity: the safe fallback, and the brake.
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
    /// [`Action::Forward`] at half speed (set 2 only).
    SlowForward = 9,
    /// [`Action::ForwardLeft`] at half speed (set 2 only).
    SlowForwardLeft = 10,
    /// [`Action::ForwardRight`] at half speed (set 2 only).
    SlowForwardRight = 11,
    /// [`Action::Left`] at half speed (set 2 only).
    SlowLeft = 12,
    /// [`Action::Right`] at half speed (set 2 only).
    SlowRight = 13,
    /// [`Action::Up`] at half speed (set 2 only).
    SlowUp = 14,
    /// [`Action::Down`] at half speed (set 2 only).
    SlowDown = 15,
    /// [`Action::Backward`] at half speed (set 2 only).
    SlowBackward = 16,
}

/// Every action, indexed by its Q-value position; each set is a prefix of it.
const ACTIONS: [Action; MAX_ACTIONS] = [
    Action::Hover,
    Action::Forward,
    Action::ForwardLeft,
    Action::ForwardRight,
    Action::Left,
    Action::Right,
    Action::Up,
    Action::Down,
    Action::Backward,
    Action::SlowForward,
    Action::SlowForwardLeft,
    Action::SlowForwardRight,
    Action::SlowLeft,
    Action::SlowRight,
    Action::SlowUp,
    Action::SlowDown,
    Action::SlowBackward,
];

/// Number of actions of [`ActionSet::V1`]: hover and the eight full-speed directions.
const N_V1: usize = 9;

/// [`ActionSet::V1`]'s actions, the first [`N_V1`] of [`ACTIONS`]; cut at compile time, so
/// [`ActionSet::actions`] has no slicing (and no panic path) at run time.
const V1_ACTIONS: &[Action] = ACTIONS.split_at(N_V1).0;

/// Which discrete actions a model chooses from; recorded in every model file as
/// `action_set_version` ([`ActionSet::version`]) with `architecture.n_actions`
/// ([`ActionSet::len`]).
///
/// In a TOML config it is written as its version, `action_set = 1` or `2`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "u16", into = "u16")]
pub enum ActionSet {
    /// Version 1, 9 actions: [`Action::Hover`], then the eight directions at full speed
    /// (every shipped model).
    #[default]
    V1,
    /// Version 2, 17 actions: set 1, then the same eight directions at half speed, so a UAV
    /// can slow down in a queue without stopping.
    V2,
}

impl ActionSet {
    /// Every set, oldest first.
    pub const ALL: [ActionSet; 2] = [ActionSet::V1, ActionSet::V2];

    /// The version a model file records: 1 or 2.
    pub const fn version(self) -> u16 {
        match self {
            ActionSet::V1 => 1,
            ActionSet::V2 => 2,
        }
    }

    /// The set a model file's `action_set_version` names, if this runtime knows it.
    pub const fn from_version(version: u16) -> Option<Self> {
        match version {
            1 => Some(ActionSet::V1),
            2 => Some(ActionSet::V2),
            _ => None,
        }
    }

    /// Number of actions, `A`: the length of the model's Q-value head (9 or 17).
    pub const fn len(self) -> usize {
        match self {
            ActionSet::V1 => N_V1,
            ActionSet::V2 => MAX_ACTIONS,
        }
    }

    /// Always false: every set holds at least [`Action::Hover`].
    pub const fn is_empty(self) -> bool {
        false
    }

    /// The set's actions, indexed by Q-value position.
    pub const fn actions(self) -> &'static [Action] {
        match self {
            ActionSet::V1 => V1_ACTIONS,
            ActionSet::V2 => &ACTIONS,
        }
    }

    /// The action at Q-value index `i` of this set, or `None` when `i >= self.len()`.
    pub fn action(self, i: usize) -> Option<Action> {
        self.actions().get(i).copied()
    }

    /// Whether `action` is one of this set's.
    pub const fn contains(self, action: Action) -> bool {
        action.index() < self.len()
    }
}

/// A number that is no [`ActionSet::version`] (from a config or a Python caller).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownActionSet(pub u16);

impl core::fmt::Display for UnknownActionSet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "action set: expected 1 (9 actions) or 2 (17 actions), found {}",
            self.0
        )
    }
}

impl core::error::Error for UnknownActionSet {}

impl TryFrom<u16> for ActionSet {
    type Error = UnknownActionSet;

    fn try_from(version: u16) -> Result<Self, Self::Error> {
        ActionSet::from_version(version).ok_or(UnknownActionSet(version))
    }
}

impl From<ActionSet> for u16 {
    fn from(set: ActionSet) -> u16 {
        set.version()
    }
}

impl core::fmt::Display for ActionSet {
    /// The version number, as a config writes it.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}", self.version())
    }
}

impl Action {
    /// The action at Q-value index `i` (of [`ActionSet::V2`], which every set is a prefix
    /// of), or `None` when `i >= MAX_ACTIONS`. Use [`ActionSet::action`] to stay within one
    /// model's set.
    pub fn from_index(i: usize) -> Option<Action> {
        ACTIONS.get(i).copied()
    }

    /// This action's Q-value index.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The full-speed action with this one's direction: itself for [`Action::Hover`] and the
    /// full-speed actions, [`Action::Forward`] for [`Action::SlowForward`], and so on.
    pub const fn full_speed(self) -> Action {
        match self {
            Action::SlowForward => Action::Forward,
            Action::SlowForwardLeft => Action::ForwardLeft,
            Action::SlowForwardRight => Action::ForwardRight,
            Action::SlowLeft => Action::Left,
            Action::SlowRight => Action::Right,
            Action::SlowUp => Action::Up,
            Action::SlowDown => Action::Down,
            Action::SlowBackward => Action::Backward,
            other => other,
        }
    }

    /// Whether this is one of the half-speed actions of [`ActionSet::V2`].
    pub const fn is_half_speed(self) -> bool {
        self.index() >= N_V1
    }

    /// World-frame velocity command (m/s) for a UAV in `own` state with speed limit `v_max_mps`.
    ///
    /// Every full-speed command has speed `v_max_mps`, `Hover` 0. A half-speed action's
    /// command is its [`Action::full_speed`] command with every component multiplied by 0.5
    /// (one plain `f32` multiply each, exact, so bit-identical on every target). Non-finite
    /// state gives hover.
    pub fn velocity_command(self, own: &OwnState, v_max_mps: f32) -> [f32; 3] {
        let full = full_speed_command(self.full_speed(), own, v_max_mps);
        if self.is_half_speed() {
            [
                full[0] * HALF_SPEED,
                full[1] * HALF_SPEED,
                full[2] * HALF_SPEED,
            ]
        } else {
            full
        }
    }
}

/// The command of a full-speed action or hover (the version-1 mapping, unchanged).
fn full_speed_command(action: Action, own: &OwnState, v_max_mps: f32) -> [f32; 3] {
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
    let local = match action {
        Action::Forward => [fwd_h, 0.0, fwd_z],
        Action::ForwardLeft => scale_to_unit([fwd_h * DIAG, fwd_h.max(0.0) * DIAG, fwd_z]),
        Action::ForwardRight => scale_to_unit([fwd_h * DIAG, -fwd_h.max(0.0) * DIAG, fwd_z]),
        Action::Left => [0.0, 1.0, 0.0],
        Action::Right => [0.0, -1.0, 0.0],
        Action::Up => [0.0, 0.0, 1.0],
        Action::Down => [0.0, 0.0, -1.0],
        Action::Backward => [-1.0, 0.0, 0.0],
        // The half-speed actions never get here: the caller passes `Action::full_speed`.
        Action::Hover
        | Action::SlowForward
        | Action::SlowForwardLeft
        | Action::SlowForwardRight
        | Action::SlowLeft
        | Action::SlowRight
        | Action::SlowUp
        | Action::SlowDown
        | Action::SlowBackward => [0.0, 0.0, 0.0],
    };
    let w = frame.to_world(local);
    let out = [w[0] * v_max_mps, w[1] * v_max_mps, w[2] * v_max_mps];
    if out.iter().all(|c| c.is_finite()) {
        out
    } else {
        [0.0; 3]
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
        for a in ActionSet::V2.actions().iter().copied() {
            let v = a.velocity_command(&o, 2.0);
            let want = match a {
                Action::Hover => 0.0,
                a if a.is_half_speed() => 1.0,
                _ => 2.0,
            };
            assert!((norm(v) - want).abs() < 1e-5, "{a:?}: {v:?}");
            assert_eq!(Action::from_index(a.index()), Some(a));
        }
        // Goal due east: left is north (+y).
        assert!(Action::Left.velocity_command(&o, 2.0)[1] > 1.99);
        // Goal due west: left is south.
        assert!(Action::Left.velocity_command(&own([-10.0, 0.0, 0.0]), 2.0)[1] < -1.99);
        assert_eq!(Action::from_index(MAX_ACTIONS), None);
    }

    #[test]
    fn set_2_is_set_1_then_the_eight_directions_at_half_speed() {
        let (v1, v2) = (ActionSet::V1.actions(), ActionSet::V2.actions());
        assert_eq!((v1.len(), v2.len()), (9, 17));
        assert_eq!((ActionSet::V1.len(), ActionSet::V2.len()), (9, MAX_ACTIONS));
        assert_eq!(
            v1,
            [
                Action::Hover,
                Action::Forward,
                Action::ForwardLeft,
                Action::ForwardRight,
                Action::Left,
                Action::Right,
                Action::Up,
                Action::Down,
                Action::Backward,
            ]
        );
        assert_eq!(&v2[..9], v1);
        // 9..=16: Forward, ForwardLeft, ForwardRight, Left, Right, Up, Down, Backward.
        let full: Vec<Action> = v2[9..].iter().map(|a| a.full_speed()).collect();
        assert_eq!(full, &v1[1..]);
        for (i, &a) in v2.iter().enumerate() {
            assert_eq!(a.index(), i);
            assert_eq!(a.is_half_speed(), i >= 9, "{a:?}");
            assert_eq!(ActionSet::V2.action(i), Some(a));
            assert_eq!(ActionSet::V1.action(i), (i < 9).then_some(a));
            assert_eq!(ActionSet::V1.contains(a), i < 9);
        }
        assert_eq!(ActionSet::V2.action(17), None);
        for set in ActionSet::ALL {
            assert_eq!(ActionSet::from_version(set.version()), Some(set));
            assert_eq!(ActionSet::try_from(u16::from(set)), Ok(set));
            assert_eq!(set.actions()[0], Action::Hover);
        }
        for bad in [0, 3, u16::MAX] {
            assert_eq!(ActionSet::from_version(bad), None);
            let e = ActionSet::try_from(bad).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains("expected 1") && msg.contains(&format!("found {bad}")),
                "{msg}"
            );
        }
    }

    #[test]
    fn half_speed_is_exactly_half_the_full_speed_command() {
        let goals = [
            [10.0, 0.0, 0.0],
            [-30.0, 4.0, 1.0],
            [0.3, -7.0, -2.5],
            [0.0, 0.0, 5.0],
            [1e-3, 2e-3, 0.0],
            [0.0, 0.0, 0.0],
            [12.5, 3.25, -40.0],
        ];
        for goal in goals {
            let o = own(goal);
            for v_max in [2.0, 1.0, 0.37, 5.5] {
                for &slow in &ActionSet::V2.actions()[9..] {
                    let full = slow.full_speed().velocity_command(&o, v_max);
                    let half = slow.velocity_command(&o, v_max);
                    for k in 0..3 {
                        // Bit for bit: the multiply by 0.5 is exact.
                        assert_eq!(
                            half[k].to_bits(),
                            (full[k] * 0.5).to_bits(),
                            "{slow:?} goal {goal:?} v_max {v_max}"
                        );
                        assert_eq!(half[k] * 2.0, full[k]);
                    }
                    assert!((norm(half) - 0.5 * v_max).abs() < 1e-5 * v_max, "{slow:?}");
                }
                assert_eq!(Action::Hover.velocity_command(&o, v_max), [0.0; 3]);
            }
        }
    }

    #[test]
    fn non_finite_state_gives_hover() {
        // A non-finite goal falls back to the world x axis: a finite command, never NaN.
        for goal in [
            [f32::NAN, 1.0, 0.0],
            [f32::INFINITY, 0.0, 0.0],
            [0.0, f32::NAN, 1.0],
        ] {
            let o = own(goal);
            for &a in ActionSet::V2.actions() {
                let v = a.velocity_command(&o, 2.0);
                assert!(v.iter().all(|c| c.is_finite()), "{a:?} {goal:?}: {v:?}");
                let full = a.full_speed().velocity_command(&o, 2.0);
                if a.is_half_speed() {
                    assert_eq!(v, full.map(|c| c * 0.5), "{a:?}");
                }
            }
        }
        // A non-finite command is replaced by hover, at either speed.
        for &a in ActionSet::V2.actions() {
            for v_max in [f32::INFINITY, f32::NAN, f32::NEG_INFINITY] {
                assert_eq!(
                    a.velocity_command(&own([3.0, 1.0, 0.5]), v_max),
                    [0.0; 3],
                    "{a:?}"
                );
            }
        }
    }
}
