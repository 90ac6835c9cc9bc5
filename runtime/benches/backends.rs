//! `Model::decide` on each kernel backend (blocked, nalgebra, faer) for the reference teacher and
//! student with 0, 4 and 12 entities; throughput in FLOPs of the forward pass (`Gelem/s`
//! reads as GFLOP/s). The cross-crate benchmark is `benches/decide.rs` at the workspace root.

use std::hint::black_box;

use dsrnet_runtime::scenes::crowded;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dsrnet_runtime::kernels::{Blocked, Faer, Kernels, Nalgebra};
use dsrnet_runtime::{
    random_model_bytes, Architecture, Model, Observation, Scratch, MAX_D_MODEL, MAX_HIDDEN,
};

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
            let (own, entities) = crowded(n);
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
