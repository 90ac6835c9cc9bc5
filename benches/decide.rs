//! `Model::decide` latency for the reference teacher and student (seeded random weights),
//! with 0, 4 and 12 entities of mixed kinds, single thread, default (`Blocked`) kernels.
//!
//! Throughput is reported in elements = FLOPs (multiply and add counted separately, from
//! `Architecture::flops_per_forward`), so criterion's `Gelem/s` reads as GFLOP/s of the
//! forward pass (featurizing is not counted in the FLOPs but is in the time).

use std::hint::black_box;

use dsrnet_runtime::scenes::crowded;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dsrnet_runtime::{
    featurize, random_model_bytes, Architecture, Features, Model, Observation, Scratch,
};

fn presets() -> [(&'static str, Architecture); 2] {
    [
        ("student", Architecture::student()),
        ("teacher", Architecture::teacher()),
    ]
}

fn bench_decide(c: &mut Criterion) {
    let mut group = c.benchmark_group("decide");
    for (name, arch) in presets() {
        let bytes = random_model_bytes(&arch, 42).expect("valid preset");
        let model = Model::from_bytes_owned(&bytes).expect("valid model");
        let mut scratch = Scratch::new();
        for n in [0, 4, 12] {
            let flops = arch.flops_per_forward(n);
            println!(
                "decide/{name}/{n}: {flops} FLOPs per decision, {} parameters",
                arch.param_count()
            );
            let (own, entities) = crowded(n);
            let obs = Observation {
                own,
                entities: &entities,
            };
            assert!(model.decide(&obs, &mut scratch).fallback.is_none());
            group.throughput(Throughput::Elements(flops));
            group.bench_with_input(BenchmarkId::new(name, n), &obs, |b, obs| {
                b.iter(|| model.decide(black_box(obs), &mut scratch))
            });
        }
    }
    group.finish();
}

/// The parts of a 12-entity decision: featurizing alone and the forward pass alone.
fn bench_parts(c: &mut Criterion) {
    let (own, entities) = crowded(12);
    let obs = Observation {
        own,
        entities: &entities,
    };
    let mut features = Features::default();
    c.bench_function("featurize/12", |b| {
        b.iter(|| featurize(black_box(&obs), &mut features))
    });
    let mut group = c.benchmark_group("forward");
    for (name, arch) in presets() {
        let bytes = random_model_bytes(&arch, 42).expect("valid preset");
        let model = Model::from_bytes_owned(&bytes).expect("valid model");
        let mut scratch = Scratch::new();
        group.throughput(Throughput::Elements(arch.flops_per_forward(12)));
        group.bench_with_input(BenchmarkId::new(name, 12), &features, |b, f| {
            b.iter(|| model.q_values(black_box(f), &mut scratch))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_decide, bench_parts);
criterion_main!(benches);
