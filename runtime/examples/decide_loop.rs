//! Runs `decide` in a tight loop for CPU-time measurement under a loaded machine, where
//! criterion's wall-clock numbers are unreliable:
//! `perf stat -e task-clock target/release/examples/decide_loop teacher 12 blocked 200000`
//! (CPU time / iterations = time per decision; the setup is a few milliseconds).

use std::hint::black_box;

use dsrnet_runtime::kernels::{Blocked, Kernels, Nalgebra};
use dsrnet_runtime::{
    random_model_bytes, Architecture, Entity, EntityKind, Model, Observation, OwnState, Scratch,
    MAX_D_MODEL, MAX_HIDDEN,
};

fn scene(n: usize) -> (OwnState, Vec<Entity>) {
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
                rel_pos_m: [3.5 * a.cos(), 3.5 * a.sin(), 0.3 * (i % 3) as f32 - 0.3],
                rel_vel_mps: [-1.0 + 0.1 * i as f32, 0.5 * a.cos(), 0.0],
                radius_m: if i % 2 == 0 { 0.2 } else { 0.5 },
            }
        })
        .collect();
    (own, entities)
}

fn run<K: Kernels>(model: &Model<'_>, obs: &Observation<'_>, iters: u64) -> u32 {
    let mut scratch = Scratch::new();
    let mut acc = 0u32;
    for _ in 0..iters {
        acc = acc.wrapping_add(
            model
                .decide_with::<K, MAX_D_MODEL, MAX_HIDDEN>(black_box(obs), &mut scratch)
                .action as u32,
        );
    }
    acc
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arch = match args.get(1).map(String::as_str) {
        Some("teacher") => Architecture::teacher(),
        _ => Architecture::student(),
    };
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(12);
    let backend = args.get(3).map(String::as_str).unwrap_or("blocked");
    let iters: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let bytes = random_model_bytes(&arch, 42).expect("valid preset");
    let model = Model::from_bytes_owned(&bytes).expect("valid model");
    let (own, entities) = scene(n);
    let obs = Observation {
        own,
        entities: &entities,
    };
    let acc = match backend {
        "nalgebra" => run::<Nalgebra>(&model, &obs, iters),
        _ => run::<Blocked>(&model, &obs, iters),
    };
    black_box(acc);
}
