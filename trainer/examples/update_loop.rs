//! A fixed number of QMIX updates on the `qmix_update` bench's workload (teacher network,
//! 32 episodes × 100 steps × 8 UAVs, 12 entities each), for counting instructions rather
//! than timing: on a shared machine `valgrind --tool=callgrind` (or
//! `perf stat -e instructions:u`) over K and 2K updates, difference / K, is the cost of one
//! update without the setup. Prints the last update's statistics so a change that alters
//! the results shows up.
//!
//! `cargo run --release -p dsrnet-trainer --example update_loop -- <updates> [uavs] [episodes] [steps] [n_step]`
//!
//! `steps` (default 100, the bench's whole episodes) set to 8 gives a training run's batch:
//! 32 chunks of `chunk_steps = 8`; `n_step` (default 1, the bench's) set to 3 gives the
//! teacher config's targets, whose target network runs on frames 3..=8 only.
//!
//! One warm-up update (which grows the learner's buffers) runs before the counted ones, in
//! [`counted_updates`], so `valgrind --tool=callgrind --collect-atstart=no
//! --toggle-collect='*counted_updates*'` counts only the steady-state updates in one run.

use dsrnet_sim::GLOBAL_STATE_DIM;
use dsrnet_trainer::config::TrainConfig;
use dsrnet_trainer::learner::{Learner, UpdateStats};
use dsrnet_trainer::nn::ParametersExt;
use dsrnet_trainer::replay::Episode;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Steps per episode unless given.
const STEPS: usize = 100;
const ENTITIES: usize = 12;

/// `updates` learner updates on `episodes`, each printing its statistics. Not inlined, so
/// callgrind can toggle its collection on this function's name.
#[inline(never)]
fn counted_updates(learner: &mut Learner, episodes: &[Episode], updates: usize) {
    for _ in 0..updates {
        print_stats(learner.update(episodes.iter().collect()));
    }
}

fn print_stats(stats: UpdateStats) {
    println!(
        "loss {:.9e} grad_norm {:.9e} q {:.9e}",
        stats.loss_td, stats.grad_norm, stats.q_taken_mean
    );
}

fn main() {
    let mut args = std::env::args().skip(1);
    let updates: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(2);
    let n_uavs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(8);
    let n_episodes: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(32);
    let steps: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(STEPS);
    let n_step: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let episodes: Vec<Episode> = (0..n_episodes)
        .map(|_| Episode::synthetic(&mut rng, n_uavs, GLOBAL_STATE_DIM, steps, ENTITIES))
        .collect();
    let cfg = TrainConfig {
        n_uavs,
        n_step,
        ..TrainConfig::default()
    };
    let mut learner = Learner::init(&cfg, &mut rng).expect("the default config builds");
    print_stats(learner.update(episodes.iter().collect()));
    counted_updates(&mut learner, &episodes, updates);
    // FNV-1a over the weights' bits: equal only if every weight is bit-identical.
    let hash = learner
        .agent
        .flatten()
        .iter()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, w| {
            (h ^ u64::from(w.to_bits())).wrapping_mul(0x0100_0000_01b3)
        });
    println!("agent weights fnv1a {hash:016x}");
}
