//! `dsrnet train`.

use std::path::PathBuf;

use anyhow::Context;

use crate::config::{LearnerKind, TrainConfig};
use crate::train::{train, TrainOptions};

/// Arguments of `train`; flags override the config file.
#[derive(clap::Args, Debug, Clone)]
pub struct TrainArgs {
    /// TOML config (see configs/); fields it omits take their defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// UAVs per episode (overrides `n_uavs`).
    #[arg(long)]
    pub uavs: Option<usize>,
    /// Env steps to train for in total (overrides `total_env_steps`; with --resume, extends
    /// or shortens the stored run).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Run seed (overrides `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Learning algorithm (overrides `learner`).
    #[arg(long, value_enum)]
    pub learner: Option<LearnerKind>,
    /// Run directory; default `runs/{scenario}__{exp}__{seed}`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in --out from its checkpoint (its stored config wins, except --steps).
    #[arg(long)]
    pub resume: bool,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `train`.
pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    let mut cfg = match &args.config {
        Some(p) => TrainConfig::from_toml_file(p)
            .with_context(|| format!("reading config {}", p.display()))?,
        None => TrainConfig::default(),
    };
    if let Some(n) = args.uavs {
        cfg.n_uavs = n;
    }
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if let Some(l) = args.learner {
        cfg.learner = l;
    }
    cfg.validate()?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(cfg.run_name()));
    let opts = TrainOptions {
        out_dir,
        resume: args.resume,
        progress: !args.quiet,
    };
    let s = train(cfg, &opts, args.steps)?;
    println!(
        "trained {} env steps, {} episodes, {} updates; last eval success {}; run in {}",
        s.counters.env_steps,
        s.counters.episodes,
        s.counters.updates,
        s.last_eval_success
            .map_or("n/a".into(), |v| format!("{v:.3}")),
        s.out_dir.display()
    );
    Ok(())
}
