//! CPU cost of one pathway-v1 world step per UAV, for comparing versions on a loaded machine.
//!
//! The same state as `benches/sim_step.rs` (ORCA flies 70 steps, then 10 steps of a fresh copy
//! with ORCA's commands held). It prints the median and minimum wall nanoseconds per UAV-step
//! over `reps` samples; on a loaded machine, compare CPU time instead: run one N under
//! `perf stat -e task-clock` with `reps` samples and with 0, and divide the difference by
//! `reps · 10 · N` (the copy made per sample is a few per cent of a step at most).
//!
//! `cargo run --release -p dsrnet-sim --example step_cost -- [reps] [N ...]`
//!
//! With `STEP_COST_EPISODES=1` it instead times every step of whole ORCA episodes (seeds
//! `1_000_000 + k`, `reps` episodes per N; ORCA's time not counted): states that never repeat,
//! as in training, where the bench's repeated samples let the branch predictor learn a small
//! swarm by heart.

use std::hint::black_box;
use std::time::Instant;

use dsrnet_sim::baselines::{orca_mid_episode, Orca, OrcaConfig};
use dsrnet_sim::{Controller, Env, ScenarioConfig};

const WARMUP_STEPS: usize = 70;
const STEPS_PER_SAMPLE: usize = 10;

fn mid_episode(n: usize) -> (Env, Vec<[f32; 3]>) {
    orca_mid_episode(n, WARMUP_STEPS)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let reps: usize = args.next().map_or(200, |a| a.parse().expect("reps"));
    let mut ns: Vec<usize> = args.map(|a| a.parse().expect("N")).collect();
    if ns.is_empty() {
        ns = vec![8, 32, 128, 1024];
    }
    if std::env::var_os("STEP_COST_EPISODES").is_some() {
        episodes(reps, &ns);
        return;
    }
    println!("per UAV-step, wall ns over {reps} samples of {STEPS_PER_SAMPLE} steps");
    for n in ns {
        let (snapshot, cmds) = mid_episode(n);
        let mut per: Vec<f64> = Vec::with_capacity(reps);
        for _ in 0..reps {
            let mut env = snapshot.clone();
            let t0 = Instant::now();
            for _ in 0..STEPS_PER_SAMPLE {
                black_box(env.step_velocities(&cmds));
            }
            black_box(env.observation(0).entities.len());
            let taken = t0.elapsed().as_nanos() as f64;
            per.push(taken / (n * STEPS_PER_SAMPLE) as f64);
        }
        if per.is_empty() {
            continue;
        }
        per.sort_by(f64::total_cmp);
        println!(
            "N = {n:5}: median {:8.1} ns, min {:8.1} ns  ({:.2}M UAV-steps/s at the median)",
            per[per.len() / 2],
            per[0],
            1e3 / per[per.len() / 2]
        );
    }
}

/// Times `Env::step_velocities` over whole ORCA episodes: wall ns per flying UAV-step. Each
/// episode is flown three times (it is deterministic) and every step keeps its fastest run, so
/// a step the machine's other work interrupted does not count.
fn episodes(reps: usize, ns: &[usize]) {
    println!("per flying UAV-step, wall ns over {reps} whole ORCA episodes (per step: best of 3)");
    for &n in ns {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), n).expect("valid swarm size");
        let mut cmds = vec![[0.0f32; 3]; n];
        let (mut ns_total, mut uav_steps) = (0u128, 0usize);
        for k in 0..reps {
            let mut best: Vec<u128> = Vec::new();
            for run in 0..3 {
                let mut orca = Orca::new(OrcaConfig::default());
                env.reset(1_000_000 + k as u64);
                let mut step = 0;
                while !env.is_done() {
                    orca.commands(&env, &mut cmds);
                    if run == 0 {
                        uav_steps += env.alive().iter().filter(|a| **a).count();
                    }
                    let t0 = Instant::now();
                    black_box(env.step_velocities(&cmds));
                    let t = t0.elapsed().as_nanos();
                    if run == 0 {
                        best.push(t);
                    } else {
                        best[step] = best[step].min(t);
                    }
                    step += 1;
                }
            }
            ns_total += best.iter().sum::<u128>();
        }
        println!(
            "N = {n:5}: {:8.1} ns per flying UAV-step ({uav_steps} UAV-steps)",
            ns_total as f64 / uav_steps.max(1) as f64
        );
    }
}
