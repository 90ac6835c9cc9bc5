//! A fixed number of QMIX updates on the `qmix_update` bench's workload (teacher network,
//! 32 episodes × 100 steps × 8 UAVs, 12 entities each), for counting instructions rather
//! than timing: on a shared machine `valgrind --tool=callgrind` (or
//! `perf stat -e instructions:u`) over K and 2K updates, difference / K, is the cost of one
//! update without the setup. Prints the last update's statistics so a change that alters
//! the results shows up.
//!
//! `cargo run --release -p dsrnet-trainer --example update_loop -- <updates> [uavs] [episodes] [steps] [n_step] [stay]`
//!
//! `steps` (default 100, the bench's whole episodes) set to 8 gives a training run's batch:
//! 32 chunks of `chunk_steps = 8`; `n_step` (default 1, the bench's) set to 3 gives the
//! teacher config's targets, whose target network runs on frames 3..=8 only.
//!
//! `stay` (default 1: every agent alive in every frame) is the share of agents that fly the
//! whole episode; each of the others leaves at a frame drawn uniformly, so the batch has the
//! dead slots and the smaller shards of a real run's batches (at N = 16, `stay` 0.3 gives
//! about 60 % alive rows, near what a 500k-step run trains on). The alive share is printed.
//!
//! One warm-up update (which grows the learner's buffers) runs before the counted ones, in
//! [`counted_updates`], so `valgrind --tool=callgrind --collect-atstart=no
//! --toggle-collect='*counted_updates*'` counts only the steady-state updates in one run.

use dsrnet_sim::GLOBAL_STATE_DIM;
use dsrnet_trainer::config::TrainConfig;
use dsrnet_trainer::learner::{Learner, UpdateStats};
use dsrnet_trainer::nn::ParametersExt;
use dsrnet_trainer::replay::Episode;
use rand::{Rng, SeedableRng};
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

/// `ep` with agent i alive only in frames before `leave[i]` (its steps after that are a dead
/// agent's: action 0, reward 0).
fn with_departures(ep: &Episode, leave: &[usize]) -> Episode {
    let n = ep.n_agents;
    let mut out = Episode::new(n, ep.d_global);
    for t in 0..ep.n_frames() {
        let feats: Vec<_> = (0..n).map(|i| ep.features(t, i)).collect();
        let global = &ep.global[t * n * ep.d_global..(t + 1) * n * ep.d_global];
        let alive: Vec<bool> = (0..n).map(|i| t < leave[i]).collect();
        out.push_frame(&feats, global, &alive);
        if t + 1 < ep.n_frames() {
            let acts: Vec<u8> = (0..n)
                .map(|i| if alive[i] { ep.action(t, i) as u8 } else { 0 })
                .collect();
            let r: Vec<f32> = (0..n)
                .map(|i| if alive[i] { ep.agent_reward(t, i) } else { 0.0 })
                .collect();
            out.push_step(&acts, ep.rewards[t], &r, false);
        }
    }
    out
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
    let stay: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let episodes: Vec<Episode> = (0..n_episodes)
        .map(|_| {
            let ep = Episode::synthetic(&mut rng, n_uavs, GLOBAL_STATE_DIM, steps, ENTITIES);
            if stay >= 1.0 {
                return ep;
            }
            let leave: Vec<usize> = (0..n_uavs)
                .map(|_| {
                    if rng.random_bool(stay.max(0.0)) {
                        steps + 1
                    } else {
                        rng.random_range(0..=steps)
                    }
                })
                .collect();
            with_departures(&ep, &leave)
        })
        .collect();
    let (alive, slots) = episodes.iter().fold((0, 0), |(a, s), ep| {
        let n = ep.n_frames() * ep.n_agents;
        (
            a + (0..ep.n_frames())
                .map(|t| (0..ep.n_agents).filter(|&i| ep.is_alive(t, i)).count())
                .sum::<usize>(),
            s + n,
        )
    });
    println!(
        "alive rows {alive} of {slots} ({:.1} %)",
        100.0 * alive as f64 / slots as f64
    );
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
