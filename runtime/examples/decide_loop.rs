//! Runs `decide` in a tight loop for CPU-time measurement under a loaded machine, where
//! criterion's wall-clock numbers are unreliable:
//! `perf stat -e task-clock target/release/examples/decide_loop teacher 12 blocked 200000`
//! (CPU time / iterations = time per decision; the setup is a few milliseconds).
//! Backends: `blocked` (the default of `Model::decide`), `nalgebra`; `featurize` and
//! `forward` time the two halves of a decision alone.

use std::hint::black_box;

use dsrnet_runtime::scenes::crowded;

use dsrnet_runtime::kernels::{Blocked, Kernels, Nalgebra};
use dsrnet_runtime::{
    random_model_bytes, Architecture, Model, Observation, Scratch, MAX_D_MODEL, MAX_HIDDEN,
};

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
    let (own, entities) = crowded(n);
    let obs = Observation {
        own,
        entities: &entities,
    };
    let acc = match backend {
        // Featurizing alone (the model is unused): the featurizer's share of a decision.
        "featurize" => {
            let mut features = dsrnet_runtime::Features::default();
            let mut acc = 0u32;
            for _ in 0..iters {
                let ok = dsrnet_runtime::featurize(black_box(&obs), &mut features).is_ok();
                acc = acc.wrapping_add(u32::from(ok) + features.n_entities as u32);
            }
            acc
        }
        // The forward pass alone, on the scene's features.
        "forward" => {
            let mut features = dsrnet_runtime::Features::default();
            dsrnet_runtime::featurize(&obs, &mut features).expect("valid scene");
            let mut scratch = Scratch::new();
            let mut acc = 0.0f32;
            for _ in 0..iters {
                acc += model.q_values(black_box(&features), &mut scratch)[0];
            }
            acc as u32
        }
        "nalgebra" => run::<Nalgebra>(&model, &obs, iters),
        _ => run::<Blocked>(&model, &obs, iters),
    };
    black_box(acc);
}
