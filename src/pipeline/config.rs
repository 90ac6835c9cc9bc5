//! The pipeline's one config: the teacher run, the transfer study, the distillation and the
//! final evaluation, with every budget and seed (`configs/pipeline.toml`; `--quick` uses the
//! built-in [`QUICK_TOML`]).

use std::path::Path;

use anyhow::{bail, Context};
use dsrnet_trainer::config::TrainConfig;
use dsrnet_trainer::distill::DistillConfig;
use serde::{Deserialize, Serialize};

/// A tiny pipeline (seconds to a few minutes): checks that every stage runs and writes what
/// it should, not that the policy is good.
pub const QUICK_TOML: &str = include_str!("../../configs/pipeline-quick.toml");

/// Everything the pipeline runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineConfig {
    /// The teacher's training run (a full `dsrnet train` config; its `n_uavs` is the
    /// curriculum's first size).
    pub teacher: TrainConfig,
    /// The transfer study.
    pub transfer: TransferStudy,
    /// The distillation of the teacher into the student (`dsrnet distill`'s config).
    pub distill: DistillConfig,
    /// The final evaluation.
    pub eval: FinalEval,
    /// Training runs executed at once (each is single-threaded; default 2 for 2 cores).
    #[serde(default = "default_jobs")]
    pub jobs: usize,
}

fn default_jobs() -> usize {
    2
}

/// The curriculum (teacher size → `sizes[0]` → `sizes[1]` …) against from-scratch runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferStudy {
    /// Swarm sizes after the teacher's, in curriculum order (default 8, 16, 32).
    pub sizes: Vec<usize>,
    /// Env steps of each run at `sizes[k]` (transfer and scratch alike).
    pub steps: Vec<u64>,
    /// Run seeds at `sizes[k]`: the first `seeds_per_size[k]` of 0, 1, 2, …
    pub seeds_per_size: Vec<usize>,
    /// Env steps between greedy validation evaluations at `sizes[k]` (the curves' x spacing).
    pub eval_every_steps: Vec<u64>,
    /// Validation episodes per evaluation (default: the teacher's `eval_episodes`).
    pub eval_episodes: Option<u32>,
    /// Success threshold for "env steps to threshold" (the paper's 0.8).
    pub threshold: f64,
    /// ε at the start of every transfer run (default: the teacher's `epsilon_start`, the same
    /// as the scratch runs). A transferred policy already flies at the new size; exploring
    /// from ε = 1 replaces its behaviour by random actions while the replay fills.
    #[serde(default)]
    pub transfer_epsilon_start: Option<f32>,
    /// Learning-rate warm-up in updates of every run at the new sizes, transfer and scratch
    /// alike (default: the teacher's `lr_warmup_updates`, which `teacher-4.toml` leaves at 0). See
    /// `TrainConfig::lr_warmup_updates`.
    #[serde(default)]
    pub lr_warmup_updates: Option<u64>,
    /// Updates at the start of every transfer run in which only the mixer learns (default 0;
    /// scratch runs never freeze). See `TrainConfig::freeze_agent_updates`.
    #[serde(default)]
    pub transfer_freeze_agent_updates: Option<u64>,
}

/// The final benchmark evaluation of teacher, student and baselines through the runtime.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinalEval {
    /// Swarm sizes (default 2, 4, 8, 16, 32).
    pub uavs: Vec<usize>,
    /// Evaluation seeds 0..episodes per size (the benchmark's 500).
    pub episodes: u64,
}

impl PipelineConfig {
    /// Parses and checks TOML text.
    pub fn from_toml_str(text: &str) -> anyhow::Result<Self> {
        let cfg: PipelineConfig = toml::from_str(text).context("invalid pipeline config")?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and checks a TOML file.
    pub fn from_toml_file(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading pipeline config {}", path.display()))?;
        Self::from_toml_str(&text).with_context(|| format!("in {}", path.display()))
    }

    /// The config as TOML (written into the report folder).
    pub fn to_toml_string(&self) -> anyhow::Result<String> {
        toml::to_string(self).context("serialising the pipeline config")
    }

    /// Checks the parts agree with each other.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.teacher.validate()?;
        self.distill
            .validate()
            .map_err(|e| anyhow::anyhow!("distill: {e}"))?;
        let t = &self.transfer;
        let k = t.sizes.len();
        if t.steps.len() != k || t.seeds_per_size.len() != k || t.eval_every_steps.len() != k {
            bail!(
                "transfer: sizes, steps, seeds_per_size and eval_every_steps need one entry per \
                 size ({k} sizes; got {}, {}, {})",
                t.steps.len(),
                t.seeds_per_size.len(),
                t.eval_every_steps.len()
            );
        }
        let mut prev = self.teacher.n_uavs;
        for &n in &t.sizes {
            if n <= prev {
                bail!("transfer.sizes must grow from the teacher's {prev} UAVs; found {n}");
            }
            prev = n;
        }
        if t.seeds_per_size.windows(2).any(|w| w[1] > w[0]) {
            bail!("transfer.seeds_per_size must not grow: seed s at a size continues seed s's run at the size before");
        }
        if t.seeds_per_size.contains(&0) || t.steps.contains(&0) || t.eval_every_steps.contains(&0)
        {
            bail!("transfer: every size needs at least one seed, one step and an eval interval");
        }
        if !(0.0..=1.0).contains(&t.threshold) {
            bail!("transfer.threshold {} is outside [0, 1]", t.threshold);
        }
        if let Some(eps) = t
            .transfer_epsilon_start
            .filter(|e| !(0.0..=1.0).contains(e))
        {
            bail!("transfer.transfer_epsilon_start {eps} is outside [0, 1]");
        }
        if self.eval.uavs.is_empty() || self.eval.episodes == 0 {
            bail!("eval needs at least one swarm size and one episode");
        }
        if self.jobs == 0 {
            bail!("jobs must be at least 1");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_configs_parse_and_the_full_one_matches_the_teacher_config() {
        PipelineConfig::from_toml_str(QUICK_TOML).unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let full = PipelineConfig::from_toml_file(&root.join("configs/pipeline.toml")).unwrap();
        // The pipeline's teacher is the documented teacher run, not a drifted copy of it.
        let teacher = TrainConfig::from_toml_file(&root.join("configs/teacher-4.toml")).unwrap();
        assert_eq!(full.teacher, teacher);
    }

    #[test]
    fn mismatched_transfer_lists_are_errors() {
        let mut cfg = PipelineConfig::from_toml_str(QUICK_TOML).unwrap();
        cfg.transfer.steps.push(5);
        assert!(cfg.validate().is_err());
        let mut cfg = PipelineConfig::from_toml_str(QUICK_TOML).unwrap();
        cfg.transfer.sizes[0] = cfg.teacher.n_uavs;
        assert!(cfg.validate().is_err());
    }
}
