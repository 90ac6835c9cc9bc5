//! `Model::decide` on each kernel backend (blocked, nalgebra, faer) for the reference teacher and
//! student with 0, 4 and 12 entities; throughput in FLOPs of the forward pass (`Gelem/s`
//! reads as GFLOP/s). The cross-crate benchmark is `benches/decide.rs` at the workspace root.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dsrnet_runtime::kernels::{Blocked, Faer, Kernels, Nalgebra};
use dsrnet_runtime::{
    random_model_bytes, Architecture, Entity, EntityKind, Model, Observation, OwnState, Scratch,
    MAX_D_MODEL, MAX_HIDDEN,
};

/// A deterministic scene: `n` entities within the sensing radius, alternating kinds.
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

fn bench_backend<K: Kernels>(c: &mut Criterion, backend: &str) {
    let mut group = c.benchmark_group(format!("decide_{backend}"));
    for (name, arch) in [
        ("student", Architecture::student()),
        ("teacher", Architecture::teacher()),
    ] {
        let bytes = random_model_bytes(&arch, 42).expect("valid preset");
        let model = Model::from_bytes_owned(&bytes).expect("valid model");
        let mut scratch = Scratch::new();
        for n in [0, 4, 12] {
            let (own, entities) = scene(n);
            let obs = Observation {
                own,
                entities: &entities,
            };
            assert!(model
                .decide_with::<K, MAX_D_MODEL, MAX_HIDDEN>(&obs, &mut scratch)
                .fallback
                .is_none());
            group.throughput(Throughput::Elements(arch.flops_per_forward(n)));
            group.bench_with_input(BenchmarkId::new(name, n), &obs, |b, obs| {
                b.iter(|| {
                    model.decide_with::<K, MAX_D_MODEL, MAX_HIDDEN>(black_box(obs), &mut scratch)
                })
            });
        }
    }
    group.finish();
}

fn backends(c: &mut Criterion) {
    bench_backend::<Blocked>(c, "blocked");
    bench_backend::<Nalgebra>(c, "nalgebra");
    bench_backend::<Faer>(c, "faer");
}

criterion_group!(benches, backends);
criterion_main!(benches);
