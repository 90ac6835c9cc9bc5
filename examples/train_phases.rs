//! Where a QMIX training run's time goes, phase by phase, at several swarm sizes: the
//! figure behind the training-throughput work (`BENCHMARKS.md`, "Trainer: where a training
//! run's time goes").
//!
//! For each N it trains the given config (default `configs/teacher-4.toml`, the teacher's
//! network and schedules) until learning has started (`--warm-steps`, untimed), then resumes
//! the same run for `--steps` more env steps and prints the resumed part's wall time per env
//! step for each phase and its share: observe (featurize), act (batched forward), sim (world
//! step), replay, update, eval, checkpoint. Wall time: run it on an otherwise idle machine.
//!
//! `cargo run --release --example train_phases -- --uavs 8,16,32`

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use dsrnet_trainer::config::TrainConfig;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions};

#[derive(Parser, Debug)]
#[command(about = "Per-phase wall time of a QMIX training run at several swarm sizes")]
struct Args {
    /// Training config (the teacher's by default).
    #[arg(long, default_value = "configs/teacher-4.toml")]
    config: PathBuf,
    /// Swarm sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "8,16,32")]
    uavs: Vec<usize>,
    /// Env steps trained before timing starts (past the first update: the teacher config
    /// learns after 32 episodes, up to 12,800 steps).
    #[arg(long, default_value_t = 14_000)]
    warm_steps: u64,
    /// Env steps timed after the warm-up.
    #[arg(long, default_value_t = 6_000)]
    steps: u64,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let base = TrainConfig::from_toml_file(&args.config)
        .with_context(|| format!("reading {}", args.config.display()))?;
    println!(
        "config {}, {} env steps timed after {} warm-up steps",
        args.config.display(),
        args.steps,
        args.warm_steps
    );
    println!("| N | phase | ms per env step | share |\n|---|---|---|---|");
    for &n in &args.uavs {
        let dir = tempfile::tempdir()?;
        let cfg = TrainConfig {
            n_uavs: n,
            // One checkpoint at the warm-up's end (with replay, so the resumed part is the
            // same run), none while timing but the final one.
            checkpoint_every_steps: 0,
            checkpoint_replay: true,
            ..base.clone()
        };
        let opts = TrainOptions {
            out_dir: dir.path().to_path_buf(),
            resume: false,
        };
        let warm = train(cfg.clone(), &opts, Some(args.warm_steps), &Silent)?;
        let resumed = TrainOptions {
            resume: true,
            ..opts
        };
        let s = train(cfg, &resumed, Some(args.warm_steps + args.steps), &Silent)?;
        // The warm-up ends with its last episode, a little past `warm_steps`.
        let steps = (s.counters.env_steps - warm.counters.env_steps).max(1);
        let total = s.phases.total_s();
        for (name, secs) in s.phases.named() {
            println!(
                "| {n} | {name} | {:.3} | {:.1} % |",
                secs * 1e3 / steps as f64,
                100.0 * secs / total.max(f64::MIN_POSITIVE)
            );
        }
        println!(
            "| {n} | **total** | **{:.3}** | {} updates in {steps} env steps |",
            total * 1e3 / steps as f64,
            s.counters.updates - warm.counters.updates
        );
    }
    Ok(())
}
