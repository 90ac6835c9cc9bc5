//! Rough throughput of the teacher DsrNet on the reference QMIX-update workload: 25,600
//! agent-steps with 12 entities each. Prints agent-steps/s for forward, forward+backward and
//! a target-network forward. (Benchmarks proper live in criterion; this is a quick probe.)
//!
//! `cargo run --release -p dsrnet-trainer --example nn_throughput [n_agents] [repeats]`

use std::time::Instant;

use dsrnet_runtime::{EntityKind, Features};
use dsrnet_trainer::nn::{AgentBatch, DsrCache, DsrNet, DsrNetConfig, DsrScratch, ParametersExt};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N_ENTITIES: usize = 12;

/// CPU time of this process in seconds (user + system of all its threads, from
/// /proc/self/stat: the network runs two shards on two threads), so the
/// figures mean something on a machine shared with compilers; wall time when unavailable.
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let after = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    let fields: Vec<&str> = after.split_whitespace().collect();
    match (
        fields.get(11).and_then(|f| f.parse::<f64>().ok()),
        fields.get(12).and_then(|f| f.parse::<f64>().ok()),
    ) {
        (Some(u), Some(s)) => (u + s) / 100.0,
        _ => START.with(|t| t.elapsed().as_secs_f64()),
    }
}

thread_local! {
    static START: Instant = Instant::now();
}

/// Runs `f` `repeats` times; returns the best wall time and the mean CPU time, seconds.
fn time(repeats: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut best = f64::INFINITY;
    let c0 = cpu_s();
    for _ in 0..repeats {
        let t0 = Instant::now();
        f();
        best = best.min(t0.elapsed().as_secs_f64());
    }
    (best, (cpu_s() - c0) / repeats as f64)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n_agents: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(25_600);
    let repeats: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(5);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let feats: Vec<Features> = (0..n_agents)
        .map(|_| {
            let mut f = Features {
                n_entities: N_ENTITIES,
                ..Features::default()
            };
            f.own
                .iter_mut()
                .for_each(|v| *v = rng.random_range(-1.0..1.0));
            for j in 0..N_ENTITIES {
                f.entities[j]
                    .iter_mut()
                    .for_each(|v| *v = rng.random_range(-1.0..1.0));
                f.kinds[j] = if j % 2 == 0 {
                    EntityKind::Uav
                } else {
                    EntityKind::Obstacle
                };
            }
            f
        })
        .collect();
    let batch = AgentBatch::from_features(&feats);
    for (label, cfg) in [
        ("teacher", DsrNetConfig::teacher()),
        ("student", DsrNetConfig::student()),
    ] {
        let net = DsrNet::init(&cfg, &mut rng).expect("reference config");
        let mut grads = net.zeros_like();
        let mut cache = DsrCache::new();
        let mut target_cache = DsrCache::new();
        let mut scratch = DsrScratch::default();
        let dq: Vec<f32> = (0..n_agents * net.n_actions())
            .map(|i| ((i % 7) as f32 - 3.0) * 1e-3)
            .collect();
        net.forward_into(&batch, &mut cache);
        let fwd = time(repeats, || {
            net.forward_into(&batch, &mut cache);
        });
        let bwd = time(repeats, || {
            grads.fill(0.0);
            net.backward_into(&cache, &dq, &mut grads, &mut scratch);
        });
        let tgt = time(repeats, || {
            net.forward_into(&batch, &mut target_cache);
        });
        let rate = |s: f64| n_agents as f64 / s;
        println!("{label}: {n_agents} agent-steps x {N_ENTITIES} entities, {repeats} repeats (wall best / cpu mean):");
        println!(
            "  forward         {:7.1} / {:7.1} ms",
            fwd.0 * 1e3,
            fwd.1 * 1e3
        );
        println!(
            "  backward        {:7.1} / {:7.1} ms",
            bwd.0 * 1e3,
            bwd.1 * 1e3
        );
        println!(
            "  forward+backward: {:.0} / {:.0} agent-steps/s; + target forward: {:.0} / {:.0} agent-steps/s (|g|² {:.3e})",
            rate(fwd.0 + bwd.0),
            rate(fwd.1 + bwd.1),
            rate(fwd.0 + bwd.0 + tgt.0),
            rate(fwd.1 + bwd.1 + tgt.1),
            grads.sq_norm()
        );
    }
}
