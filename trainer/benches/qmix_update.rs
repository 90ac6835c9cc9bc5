//! One QMIX learner update on the reference workload: teacher network (d 64, 4 heads,
//! MLP 128, 128), a batch of 32 episodes × 100 steps × 8 UAVs = 25,600 agent-steps, 12
//! entities per UAV. Measured: batch layout, online forward + backward, target forward,
//! mixer forward/backward, clipping, RMSprop step and target sync. Throughput is reported
//! in agent-steps per second.
//!
//! Run: `cargo bench -p dsrnet-trainer --bench qmix_update`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dsrnet_runtime::{EntityKind, Features, D_ENT};
use dsrnet_trainer::config::TrainConfig;
use dsrnet_trainer::learner::Learner;
use dsrnet_trainer::replay::Episode;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const EPISODES: usize = 32;
const STEPS: usize = 100;
const UAVS: usize = 8;
const ENTITIES: usize = 12;

fn episode(rng: &mut ChaCha8Rng) -> Episode {
    let d_u = dsrnet_sim::GLOBAL_STATE_DIM;
    let mut ep = Episode::new(UAVS, d_u);
    for t in 0..=STEPS {
        let feats: Vec<Features> = (0..UAVS)
            .map(|_| {
                let mut f = Features::default();
                f.own
                    .iter_mut()
                    .for_each(|x| *x = rng.random_range(-1.0..1.0));
                f.n_entities = ENTITIES;
                for j in 0..ENTITIES {
                    f.entities[j] = [0.0; D_ENT].map(|_| rng.random_range(-1.0..1.0));
                    f.kinds[j] = if j % 2 == 0 {
                        EntityKind::Uav
                    } else {
                        EntityKind::Obstacle
                    };
                }
                f
            })
            .collect();
        let global: Vec<f32> = (0..UAVS * d_u)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        ep.push_frame(&feats, &global, &[true; UAVS]);
        if t < STEPS {
            let actions: Vec<u8> = (0..UAVS).map(|_| rng.random_range(0..9u8)).collect();
            let r: Vec<f32> = (0..UAVS).map(|_| rng.random_range(-0.1..0.1)).collect();
            ep.push_step(&actions, r.iter().sum::<f32>() / UAVS as f32, &r, false);
        }
    }
    ep
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let episodes: Vec<Episode> = (0..EPISODES).map(|_| episode(&mut rng)).collect();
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
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
