//! One pathway-v1 world step with observations for every UAV, at N = 2, 8, 32, 128 and 1024.
//!
//! Throughput is reported in UAV-steps per second (`Throughput::Elements(N)` per step). The
//! measured state is mid-episode: ORCA flies the swarm for 70 steps (the two groups are about
//! to meet among the pillars), that state is snapshotted, and each sample steps a copy of it
//! 10 times with ORCA's commands held, so the cost of ORCA and of copying is not measured and
//! almost every UAV is still flying. The simulator's cost per UAV-step should not grow with N
//! (the corridor gets denser, but each UAV senses at most 8 UAVs and 8 obstacles).
//!
//! On a shared machine, compare versions by CPU time instead:
//! `sim/examples/step_cost.rs` times the same state.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use dsrnet_sim::baselines::orca_mid_episode;
use dsrnet_sim::Env;

const WARMUP_STEPS: usize = 70;
const STEPS_PER_SAMPLE: usize = 10;

fn mid_episode(n: usize) -> (Env, Vec<[f32; 3]>) {
    orca_mid_episode(n, WARMUP_STEPS)
}

fn sim_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim_step");
    for n in [2usize, 8, 32, 128, 1024] {
        let (snapshot, cmds) = mid_episode(n);
        group.throughput(Throughput::Elements((n * STEPS_PER_SAMPLE) as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter_batched_ref(
                || snapshot.clone(),
                |env| {
                    for _ in 0..STEPS_PER_SAMPLE {
                        black_box(env.step_velocities(&cmds));
                    }
                    black_box(env.observation(0).entities.len())
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, sim_step);
criterion_main!(benches);
