//! The goal-aligned frame shared by the featurizer and the action mapping.
//!
//! x̂ points at the goal's horizontal direction, ẑ is world up, ŷ = ẑ × x̂ (to the left).
//! Using one frame for what the network sees and what its actions mean makes the policy
//! invariant to the corridor's heading, which is what lets it generalise across start sides.

/// Rotation about world z taking world-frame vectors into the goal-aligned frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalFrame {
    /// cos of the goal heading (angle of the goal's horizontal direction from world x).
    pub cos_heading: f32,
    /// sin of the goal heading.
    pub sin_heading: f32,
}

/// Below this horizontal goal distance (metres) the heading is undefined; world x is used so the
/// frame stays deterministic.
const MIN_HEADING_DIST_M: f32 = 1e-6;

impl GoalFrame {
    /// The frame whose x̂ points at `goal_rel_m`'s horizontal direction.
    pub fn from_goal(goal_rel_m: [f32; 3]) -> Self {
        let d = libm::sqrtf(goal_rel_m[0] * goal_rel_m[0] + goal_rel_m[1] * goal_rel_m[1]);
        if d.is_finite() && d > MIN_HEADING_DIST_M {
            GoalFrame {
                cos_heading: goal_rel_m[0] / d,
                sin_heading: goal_rel_m[1] / d,
            }
        } else {
            GoalFrame {
                cos_heading: 1.0,
                sin_heading: 0.0,
            }
        }
    }

    /// World-frame vector → goal frame.
    pub fn to_local(&self, v: [f32; 3]) -> [f32; 3] {
        let (c, s) = (self.cos_heading, self.sin_heading);
        [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
    }

    /// Goal-frame vector → world frame.
    pub fn to_world(&self, v: [f32; 3]) -> [f32; 3] {
        let (c, s) = (self.cos_heading, self.sin_heading);
        [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_goal_on_local_x() {
        let g = [3.0, -4.0, 1.0];
        let f = GoalFrame::from_goal(g);
        let l = f.to_local(g);
        assert!((l[0] - 5.0).abs() < 1e-5 && l[1].abs() < 1e-5 && (l[2] - 1.0).abs() < 1e-6);
        let w = f.to_world([0.3, 0.7, -0.2]);
        let back = f.to_local(w);
        for (a, b) in back.iter().zip([0.3, 0.7, -0.2]) {
            assert!((a - b).abs() < 1e-6);
        }
    }

    #[test]
    fn degenerate_goal_uses_world_x() {
        let f = GoalFrame::from_goal([0.0, 0.0, 2.0]);
        assert_eq!((f.cos_heading, f.sin_heading), (1.0, 0.0));
        let f = GoalFrame::from_goal([f32::NAN, 0.0, 0.0]);
        assert_eq!((f.cos_heading, f.sin_heading), (1.0, 0.0));
    }
}
