//! `dsrnet distill`: distill a `.dsr` teacher into a small student.
//!
//! ```text
//! dsrnet distill --teacher models/pathway-v1/teacher.dsr --student-config student \
//!     --loss kl --tau 0.01 --uavs 2,4,8,16,32 --rounds 4 --steps-per-round 2000 \
//!     --seed 0 --out runs/distill-kl [--compare-losses] [--final-fit kl]
//! ```
//! Writes `student.dsr`, `metrics.jsonl`, `config.toml` and `report.md` into `--out` (with
//! a final fit also `student_dagger.dsr` and `student_final_fit.dsr`, with several candidates
//! `student_final_fit_1.dsr`, …).

use std::path::PathBuf;

use anyhow::Context;

use dsrnet_trainer::distill::run::read_teacher;
use dsrnet_trainer::distill::{
    distill, parse_student_spec, DistillConfig, DistillLoss, DistillOptions, FinalFit,
    SampleWeighting,
};

use super::progress::{Bar, DISTILL_TEMPLATE};

/// Arguments of `distill`; flags override the config file.
#[derive(clap::Args, Debug, Clone)]
pub struct DistillArgs {
    /// Teacher policy to distill (a `.dsr` model file, e.g. from `dsrnet export`).
    #[arg(long)]
    pub teacher: PathBuf,
    /// TOML distillation config (see configs/distill.toml); omitted fields take defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Student size: a preset (`student`, `teacher`) or a TOML file with d_model, n_heads
    /// and mlp_hidden (overrides the config's `[student]`).
    #[arg(long)]
    pub student_config: Option<String>,
    /// Distillation loss (overrides `loss`).
    #[arg(long, value_enum)]
    pub loss: Option<DistillLoss>,
    /// Temperature τ sharpening the teacher's softmax in the KL loss (overrides `tau`).
    #[arg(long)]
    pub tau: Option<f32>,
    /// Swarm sizes to collect and evaluate at, comma-separated (overrides `uavs`).
    #[arg(long, value_delimiter = ',')]
    pub uavs: Option<Vec<usize>>,
    /// DAgger rounds; round 0 flies the teacher only (overrides `rounds`).
    #[arg(long)]
    pub rounds: Option<u32>,
    /// Env steps collected per swarm size per round (overrides `steps_per_round`).
    #[arg(long)]
    pub steps_per_round: Option<u64>,
    /// Training epochs over the dataset after each round (overrides `epochs_per_round`).
    #[arg(long)]
    pub epochs_per_round: Option<u32>,
    /// Most training samples kept, reservoir-sampled (overrides `dataset_capacity`).
    #[arg(long)]
    pub dataset_capacity: Option<usize>,
    /// Evaluation episodes per swarm size, seeds 0..E; 0 skips the sim evaluation
    /// (overrides `eval_episodes`).
    #[arg(long)]
    pub eval_episodes: Option<u64>,
    /// After the DAgger rounds, also fit a fresh student with this loss on the final
    /// dataset and ship whichever flies better on validation worlds (sets `[final_fit]`;
    /// its other fields keep the config's values or the defaults: 48 epochs, 100 episodes).
    #[arg(long, value_enum)]
    pub final_fit: Option<DistillLoss>,
    /// Epochs of the final fit (overrides `final_fit.epochs`; needs a final fit).
    #[arg(long)]
    pub final_fit_epochs: Option<u32>,
    /// Final-fit candidates, each with its own seed; the best on validation worlds ships
    /// (overrides `final_fit.candidates`; needs a final fit).
    #[arg(long)]
    pub final_fit_candidates: Option<u32>,
    /// Sample weighting of the final fit (overrides `final_fit.weighting`; needs a final fit).
    #[arg(long, value_enum)]
    pub final_fit_weighting: Option<SampleWeighting>,
    /// Threads for the fits on the final dataset (final-fit candidates, loss comparison);
    /// results do not depend on it. Default: the machine's cores.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run seed (overrides `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run directory; default `runs/{scenario}__{exp}-{loss}__{seed}`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also train one fresh student per loss (KL, NLL, MSE) on the same collected dataset
    /// and add a comparison table to the report.
    #[arg(long)]
    pub compare_losses: bool,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl DistillArgs {
    /// The config file (or the defaults) with every given flag applied.
    pub fn resolve(&self) -> anyhow::Result<DistillConfig> {
        let mut cfg = match &self.config {
            Some(p) => DistillConfig::from_toml_file(p)
                .with_context(|| format!("reading config {}", p.display()))?,
            None => DistillConfig::default(),
        };
        if let Some(s) = &self.student_config {
            cfg.student = parse_student_spec(s)?;
        }
        if let Some(v) = self.loss {
            cfg.loss = v;
        }
        if let Some(v) = self.tau {
            cfg.tau = v;
        }
        if let Some(v) = &self.uavs {
            cfg.uavs = v.clone();
        }
        if let Some(v) = self.rounds {
            cfg.rounds = v;
        }
        if let Some(v) = self.steps_per_round {
            cfg.steps_per_round = v;
        }
        if let Some(v) = self.epochs_per_round {
            cfg.epochs_per_round = v;
        }
        if let Some(v) = self.dataset_capacity {
            cfg.dataset_capacity = v;
        }
        if let Some(v) = self.eval_episodes {
            cfg.eval_episodes = v;
        }
        if let Some(v) = self.seed {
            cfg.seed = v;
        }
        if let Some(loss) = self.final_fit {
            cfg.final_fit.get_or_insert_with(FinalFit::default).loss = loss;
        }
        if let Some(epochs) = self.final_fit_epochs {
            final_fit_of(&mut cfg, "--final-fit-epochs")?.epochs = epochs;
        }
        if let Some(k) = self.final_fit_candidates {
            final_fit_of(&mut cfg, "--final-fit-candidates")?.candidates = k;
        }
        if let Some(w) = self.final_fit_weighting {
            final_fit_of(&mut cfg, "--final-fit-weighting")?.weighting = w;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// The config's final fit, for a `flag` that refines one (an error naming the flag without).
fn final_fit_of<'a>(cfg: &'a mut DistillConfig, flag: &str) -> anyhow::Result<&'a mut FinalFit> {
    cfg.final_fit.as_mut().ok_or_else(|| {
        anyhow::anyhow!(
            "{flag} needs a final fit: pass --final-fit <loss> or set [final_fit] in the config"
        )
    })
}

/// Runs `distill`.
pub fn run(args: &DistillArgs) -> anyhow::Result<()> {
    let cfg = args.resolve()?;
    let teacher = read_teacher(&args.teacher)?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(cfg.run_name()));
    let opts = DistillOptions {
        out_dir,
        compare_losses: args.compare_losses,
        teacher_name: args.teacher.display().to_string(),
        jobs: args.jobs.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
        }),
    };
    let bar = Bar::new(!args.quiet, DISTILL_TEMPLATE);
    let s = distill(&cfg, &teacher, &opts, &bar)?;
    println!(
        "distilled {} → {} parameters; agreement {:.1}% held out, {:.1}% training set; \
         student {}, report {}",
        s.params.0,
        s.params.1,
        100.0 * s.held_out.agreement,
        100.0 * s.train.agreement,
        s.student_path.display(),
        s.report_path.display()
    );
    for e in &s.eval {
        println!(
            "  N = {:>2}: success teacher {:.3}, student {:.3}",
            e.n_uavs, e.teacher.success.value, e.student.success.value
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: DistillArgs,
    }

    #[test]
    fn cli_flags_override_the_config() {
        let dir = tempfile::tempdir().unwrap();
        let student = dir.path().join("s.toml");
        std::fs::write(&student, "d_model = 8\nn_heads = 2\nmlp_hidden = [8]\n").unwrap();
        let cfg_path = dir.path().join("d.toml");
        std::fs::write(&cfg_path, "rounds = 7\ntau = 0.5\n").unwrap();
        let cli = <Cli as clap::Parser>::try_parse_from([
            "distill",
            "--teacher",
            "t.dsr",
            "--config",
            cfg_path.to_str().unwrap(),
            "--student-config",
            student.to_str().unwrap(),
            "--loss",
            "mse",
            "--uavs",
            "2,8",
            "--tau",
            "0.02",
        ])
        .unwrap();
        let cfg = cli.args.resolve().unwrap();
        assert_eq!(cfg.rounds, 7);
        assert_eq!(cfg.tau, 0.02);
        assert_eq!(cfg.uavs, vec![2, 8]);
        assert_eq!(cfg.student.mlp_hidden, vec![8]);
        assert_eq!(cfg.loss, DistillLoss::Mse);
        assert_eq!(cfg.final_fit, None);

        let parse = |extra: &[&str]| {
            let mut argv = vec!["distill", "--teacher", "t.dsr"];
            argv.extend_from_slice(extra);
            <Cli as clap::Parser>::try_parse_from(argv)
                .unwrap()
                .args
                .resolve()
        };
        let fit = parse(&["--final-fit", "nll", "--final-fit-epochs", "9"])
            .unwrap()
            .final_fit
            .unwrap();
        assert_eq!(
            (fit.loss, fit.epochs, fit.selection_episodes),
            (DistillLoss::Nll, 9, 100)
        );
        let err = parse(&["--final-fit-epochs", "9"]).unwrap_err().to_string();
        assert!(err.contains("--final-fit"), "{err}");
        let several = parse(&[
            "--final-fit",
            "kl",
            "--final-fit-candidates",
            "3",
            "--final-fit-weighting",
            "q-range",
        ])
        .unwrap()
        .final_fit
        .unwrap();
        assert_eq!(
            (several.candidates, several.weighting),
            (3, SampleWeighting::QRange)
        );
        for flag in ["--final-fit-candidates", "--final-fit-weighting"] {
            let value = if flag.ends_with("candidates") {
                "3"
            } else {
                "q-range"
            };
            let err = parse(&[flag, value]).unwrap_err().to_string();
            assert!(err.contains(flag), "{err}");
        }
        let err = parse(&["--final-fit", "kl", "--final-fit-candidates", "0"])
            .unwrap_err()
            .to_string();
        assert!(err.contains("final_fit.candidates"), "{err}");
    }
}
