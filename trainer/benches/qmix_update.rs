//! One QMIX learner update on the reference workload: teacher network (d 64, 4 heads,
//! MLP 128, 128), a batch of 32 episodes × 100 steps × 8 UAVs = 25,600 agent-steps, 12
//! entities per UAV. Measured: batch layout, online forward + backward, target forward,
//! mixer forward/backward, clipping, RMSprop step and target sync. Throughput is reported
//! in agent-steps per second.
//!
//! Two measurements of the same update: `teacher_32x100x8_12ent` is wall-clock time (what a
//! training run waits for, with the network's two threads), `..._cpu` is the CPU time of the
//! whole process summed over its threads (from `/proc/self/stat`, 10 ms ticks), which is
//! what to compare on a machine shared with other jobs.
//!
//! Run: `cargo bench -p dsrnet-trainer --bench qmix_update`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dsrnet_sim::GLOBAL_STATE_DIM;
use dsrnet_trainer::config::TrainConfig;
use dsrnet_trainer::learner::Learner;
use dsrnet_trainer::replay::Episode;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Duration;

const EPISODES: usize = 32;
const STEPS: usize = 100;
const UAVS: usize = 8;
const ENTITIES: usize = 12;

/// CPU time of this process (user + system, all threads) in seconds, from /proc/self/stat;
/// `None` where that file does not exist.
fn cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let after = stat.rsplit_once(')')?.1;
    let mut fields = after.split_whitespace().skip(11);
    let utime: f64 = fields.next()?.parse().ok()?;
    let stime: f64 = fields.next()?.parse().ok()?;
    // USER_HZ is 100 on every Linux ABI Rust targets.
    Some((utime + stime) / 100.0)
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let episodes: Vec<Episode> = (0..EPISODES)
        .map(|_| Episode::synthetic(&mut rng, UAVS, GLOBAL_STATE_DIM, STEPS, ENTITIES))
        .collect();
    let cfg = TrainConfig {
        n_uavs: UAVS,
        ..TrainConfig::default()
    };
    let mut learner = Learner::init(&cfg, &mut rng).unwrap();
    let mut group = c.benchmark_group("qmix_update");
    group.throughput(Throughput::Elements((EPISODES * STEPS * UAVS) as u64));
    group.sample_size(10);
    group.bench_function("teacher_32x100x8_12ent", |b| {
        b.iter(|| learner.update(episodes.iter().collect()))
    });
    if cpu_s().is_some() {
        group.bench_function("teacher_32x100x8_12ent_cpu", |b| {
            b.iter_custom(|iters| {
                let c0 = cpu_s().unwrap_or(0.0);
                for _ in 0..iters {
                    std::hint::black_box(learner.update(episodes.iter().collect()));
                }
                Duration::from_secs_f64(cpu_s().unwrap_or(0.0) - c0)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
