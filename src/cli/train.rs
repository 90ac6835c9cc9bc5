//! `dsrnet train`.

use std::path::PathBuf;

use anyhow::Context;

use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::config::{LearnerKind, TrainConfig};
use dsrnet_trainer::phases::PhaseTimes;
use dsrnet_trainer::train::{resume, train, transfer, TrainOptions, TrainSummary};

use super::progress::{Bar, TRAIN_TEMPLATE};

/// Arguments of `train`; flags override the config file.
#[derive(clap::Args, Debug, Clone)]
pub struct TrainArgs {
    /// TOML config (see configs/); fields it omits take their defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// UAVs per episode (overrides `n_uavs`, and replaces a config's `n_uavs_choices`: every
    /// episode has this size).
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
    /// Continue the run in --out from its checkpoint, as it was configured: its stored config
    /// and step budget (--steps sets another budget; --config, --uavs, --seed and --learner
    /// are refused, since they would not apply).
    #[arg(long)]
    pub resume: bool,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `transfer`: a `train` run that starts from another run's weights.
#[derive(clap::Args, Debug, Clone)]
pub struct TransferArgs {
    /// Checkpoint of the source run: `runs/<4-UAV run>/best.bin` (its best validation
    /// snapshot) or `checkpoint.bin` (its last state); its agent and mixer weights are the
    /// starting point, its optimizer, replay and counters are not.
    #[arg(long)]
    pub from: PathBuf,
    /// The new run: without --config, the source run's stored config is used, so that only
    /// --uavs (and what else you override) differs from it.
    #[command(flatten)]
    pub train: TrainArgs,
}

/// Runs `train`.
pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    if args.resume {
        return run_resume(args);
    }
    let cfg = match &args.config {
        Some(p) => TrainConfig::from_toml_file(p)
            .with_context(|| format!("reading config {}", p.display()))?,
        None => TrainConfig::default(),
    };
    let (cfg, opts) = resolve(args, cfg)?;
    let bar = Bar::new(!args.quiet, TRAIN_TEMPLATE);
    let summary = train(cfg, &opts, args.steps, &bar)?;
    report(&summary);
    Ok(())
}

/// Runs `train --resume`: the stored run continues; only its budget may change.
fn run_resume(args: &TrainArgs) -> anyhow::Result<()> {
    let ignored = [
        ("--config", args.config.is_some()),
        ("--uavs", args.uavs.is_some()),
        ("--seed", args.seed.is_some()),
        ("--learner", args.learner.is_some()),
    ];
    if let Some((flag, _)) = ignored.iter().find(|(_, given)| *given) {
        anyhow::bail!(
            "--resume continues the stored run as it was configured; {flag} would not apply \
             (only --steps changes the run: its step budget)"
        );
    }
    let Some(out) = &args.out else {
        anyhow::bail!("--resume needs --out <run directory> (the one holding checkpoint.bin)");
    };
    let bar = Bar::new(!args.quiet, TRAIN_TEMPLATE);
    let summary = resume(out, args.steps, &bar)?;
    report(&summary);
    Ok(())
}

/// Runs `transfer`.
pub fn run_transfer(args: &TransferArgs) -> anyhow::Result<()> {
    if args.train.resume {
        anyhow::bail!(
            "--resume continues a run with `train --resume`; `transfer` starts a new one"
        );
    }
    let cfg = match &args.train.config {
        Some(p) => TrainConfig::from_toml_file(p)
            .with_context(|| format!("reading config {}", p.display()))?,
        None => {
            let ck = Checkpoint::load(&args.from)
                .with_context(|| format!("loading {}", args.from.display()))?;
            TrainConfig::from_toml_str(&ck.config_toml).context("config stored in the source")?
        }
    };
    let (cfg, opts) = resolve(&args.train, cfg)?;
    let bar = Bar::new(!args.train.quiet, TRAIN_TEMPLATE);
    let summary = transfer(cfg, &args.from, &opts, args.train.steps, &bar)?;
    report(&summary);
    Ok(())
}

/// Applies the command-line overrides to `cfg` and picks the run directory.
fn resolve(args: &TrainArgs, mut cfg: TrainConfig) -> anyhow::Result<(TrainConfig, TrainOptions)> {
    if let Some(n) = args.uavs {
        cfg.n_uavs = n;
        // One size on the command line means one size, also from a config (or a transfer
        // source) that trained across several.
        cfg.n_uavs_choices = None;
        cfg.n_uavs_weights = None;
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
    };
    Ok((cfg, opts))
}

fn report(s: &TrainSummary) {
    println!(
        "trained {} env steps, {} episodes, {} updates; last eval success {}; run in {}",
        s.counters.env_steps,
        s.counters.episodes,
        s.counters.updates,
        s.last_eval_success
            .map_or("n/a".into(), |v| format!("{v:.3}")),
        s.out_dir.display()
    );
    println!("{}", phase_line(&s.phases));
}

/// This invocation's wall time by phase, largest share first: where a run's time went.
fn phase_line(p: &PhaseTimes) -> String {
    let total = p.total_s();
    let mut named = p.named();
    named.sort_by(|a, b| b.1.total_cmp(&a.1));
    let parts: Vec<String> = named
        .iter()
        .map(|(name, s)| {
            format!(
                "{name} {s:.1} s ({:.1} %)",
                100.0 * s / total.max(f64::MIN_POSITIVE)
            )
        })
        .collect();
    format!("wall time {total:.2} s by phase: {}", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uavs_on_the_command_line_replaces_a_set_of_sizes() {
        let args = TrainArgs {
            config: None,
            uavs: Some(32),
            steps: None,
            seed: None,
            learner: None,
            out: None,
            resume: false,
            quiet: true,
        };
        let mixed =
            TrainConfig::from_toml_str("n_uavs_choices = [4, 8]\nn_uavs_weights = [1, 2]\n")
                .unwrap();
        let (cfg, _) = resolve(&args, mixed).unwrap();
        assert_eq!(
            (cfg.n_uavs, cfg.n_uavs_choices, cfg.n_uavs_weights),
            (32, None, None)
        );
    }
}
