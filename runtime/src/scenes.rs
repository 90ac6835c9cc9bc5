//! Deterministic example scenes for benchmarks and examples (feature `alloc`), so the
//! runtime's latency figures in BENCHMARKS.md (`decide_loop`, the `decide` bench) are
//! measured on the same input.

use alloc::vec::Vec;

use crate::observation::{Entity, EntityKind, OwnState};

/// A UAV mid-corridor with `n` entities within the 5 m sensing radius, alternating kinds
/// (UAVs of radius 0.2 m, balls of radius 0.5 m), spread around it on a spiral.
pub fn crowded(n: usize) -> (OwnState, Vec<Entity>) {
    let own = OwnState {
        vel_mps: [1.5, 0.2, 0.0],
        goal_rel_m: [25.0, -1.0, 0.5],
        wall_clearance_m: [8.0, 32.0, 4.0, 8.0, 2.5, 3.5],
        radius_m: 0.2,
    };
    let entities = (0..n)
        .map(|i| {
            let a = i as f32 * 0.9;
            Entity {
                kind: if i % 2 == 0 {
                    EntityKind::Uav
                } else {
                    EntityKind::Obstacle
                },
                rel_pos_m: [
                    3.5 * libm::cosf(a),
                    3.5 * libm::sinf(a),
                    0.3 * (i % 3) as f32 - 0.3,
                ],
                rel_vel_mps: [-1.0 + 0.1 * i as f32, 0.5 * libm::cosf(a), 0.0],
                radius_m: if i % 2 == 0 { 0.2 } else { 0.5 },
            }
        })
        .collect();
    (own, entities)
}
