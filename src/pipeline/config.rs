//! The pipeline's one config: the teacher run, the transfer study, the distillation and the
//! final evaluation, with every budget and seed (`configs/pipeline.toml`; `--quick` uses the
//! built-in [`QUICK_TOML`]).
//!
//! `[teacher]` is either a whole `dsrnet train` config inline or a reference to one,
//! `teacher = { config = "teacher-4.toml" }`, resolved relative to the pipeline config's
//! folder; any other keys beside `config` override the file's values (tables key by key), so
//! the teacher's settings have one definition.

use std::path::Path;

use anyhow::{anyhow, bail, Context};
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
    /// The teacher's training run (a full `dsrnet train` config, after resolving a
    /// `config = "…"` reference; its `n_uavs` is the curriculum's first size).
    pub teacher: TrainConfig,
    /// The transfer study.
    pub transfer: TransferStudy,
    /// The distillation of the teacher into the student (`dsrnet distill`'s config).
    pub distill: DistillConfig,
    /// The final evaluation.
    pub eval: FinalEval,
    /// Ship a fine-tuned transfer run instead of the teacher run (default: the teacher run's
    /// best snapshot is `models/teacher.dsr`, the policy the student is distilled from).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pick_teacher: Option<PickTeacher>,
    /// Training runs executed at once (each is single-threaded; default 2 for 2 cores).
    #[serde(default = "default_jobs")]
    pub jobs: usize,
    /// Cores a cluster reserves for each training run of a planned pipeline (`--plan`;
    /// default 2: a trainer computes gradients on 2 fixed shards, on one thread each once a
    /// batch holds 2,048 agents or more). The distillation reserves `jobs`, the report 1.
    #[serde(default = "default_cpus_per_run")]
    pub cpus_per_run: u32,
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

fn default_jobs() -> usize {
    2
}

fn default_cpus_per_run() -> u32 {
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
    /// Success threshold for "env steps to threshold" (0.8, the threshold of the published transfer claim).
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
    /// Which state of a size's transfer run the next size starts from (default `best`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<ChainRule>,
    /// Env steps between checkpoints of every run at the new sizes (default: one at the end).
    /// Long runs need it to survive an interruption; with `checkpoint_replay` the resumed
    /// run is bit-identical to an uninterrupted one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every_steps: Option<u64>,
    /// Keep the replay buffer in the checkpoints of the runs at the new sizes (default
    /// false: small files, and a resumed run refills its replay).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_replay: Option<bool>,
    /// `dsrnet train` config keys set on every run at the new sizes, both arms alike (e.g.
    /// `{ target_update = { kind = "soft", tau = 0.005 }, learning_starts_steps = 2000 }`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub both_arms: Option<toml::Table>,
    /// `dsrnet train` config keys set on the transfer runs only (e.g. `{ anchor_l2 = 1.0 }`):
    /// the report lists them as a difference between the arms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transfer_arm: Option<toml::Table>,
    /// Plan the from-scratch twins (default true). `false` plans the transfer chain alone, for a
    /// pipeline that ships a fine-tuned teacher ([`PickTeacher`]) and leaves the comparison
    /// with scratch to a study of its own.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub scratch: bool,
    /// `dsrnet train` config keys set on the from-scratch runs only, e.g. `{ total_env_steps =
    /// 1_000_000, stop_at_success = 0.8 }`: a longer budget that ends at the threshold, so
    /// steps-to-threshold is measured rather than cut off by the transfer arm's budget. The
    /// report lists them as a difference between the arms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scratch_arm: Option<toml::Table>,
}

/// Which state of a size's transfer run the next size of the curriculum starts from. Fixed
/// in the config, before any run, so the choice cannot follow the results.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChainRule {
    /// `best.bin`: the best validation snapshot of the whole run, its start included (at 8
    /// UAVs every transfer run's best so far was its step 0, so the next size started from
    /// the teacher itself).
    #[default]
    Best,
    /// `best.bin`, with evaluations during the learning-rate warm-up and the agent freeze
    /// kept out of the race (`best_from_updates` = warm-up + freeze): a fine-tuned state.
    BestAfterWarmup,
    /// `checkpoint.bin`: the run's last state.
    Final,
}

impl TransferStudy {
    /// `base` with `table`'s keys written over it (tables merged key by key), validated.
    pub fn overridden(
        base: &TrainConfig,
        table: Option<&toml::Table>,
        what: &str,
    ) -> anyhow::Result<TrainConfig> {
        let Some(over) = table else {
            return Ok(base.clone());
        };
        let mut doc = toml::Table::try_from(base).context("serialising a run config")?;
        merge(&mut doc, over.clone());
        let cfg: TrainConfig = toml::Value::Table(doc)
            .try_into()
            .with_context(|| format!("transfer.{what}"))?;
        cfg.validate().with_context(|| format!("transfer.{what}"))?;
        Ok(cfg)
    }
}

/// `[pick_teacher]`: the shipped teacher is picked, on validation seeds only, among the last
/// curriculum size's transfer runs: each run's best snapshot (`best.dsr`) and final state
/// (`model.dsr`) fly `episodes` validation episodes (seeds from 900,000) at every size of
/// `uavs`, and the one with the highest mean success over those sizes becomes
/// `models/teacher.dsr` (ties: the lower seed, then the best snapshot before the final state).
/// The rule is the config's, fixed before any run, so the benchmark seeds never choose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PickTeacher {
    /// Swarm sizes of the validation evaluation, e.g. `[16, 32]`.
    pub uavs: Vec<usize>,
    /// Validation episodes per candidate and size.
    pub episodes: u64,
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
    /// Parses and checks TOML text whose `[teacher]` is inline (a `config = "…"` reference
    /// needs a folder to resolve it in: [`PipelineConfig::from_toml_file`]).
    pub fn from_toml_str(text: &str) -> anyhow::Result<Self> {
        Self::parse(text, None)
    }

    /// Reads and checks a TOML file; a teacher `config = "…"` is relative to its folder.
    pub fn from_toml_file(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading pipeline config {}", path.display()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::parse(&text, Some(dir)).with_context(|| format!("in {}", path.display()))
    }

    fn parse(text: &str, dir: Option<&Path>) -> anyhow::Result<Self> {
        let mut doc: toml::Table = toml::from_str(text).context("invalid pipeline config")?;
        resolve_teacher(&mut doc, dir)?;
        let cfg: PipelineConfig = toml::Value::Table(doc)
            .try_into()
            .context("invalid pipeline config")?;
        cfg.validate()?;
        Ok(cfg)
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
        if let Some(p) = &self.pick_teacher {
            if t.sizes.is_empty() {
                bail!("pick_teacher picks among the last transfer size's runs; transfer.sizes is empty");
            }
            if p.uavs.is_empty() || p.uavs.contains(&0) || p.episodes == 0 {
                bail!(
                    "pick_teacher needs at least one swarm size (each ≥ 1) and one episode; found \
                     uavs = {:?}, episodes = {}",
                    p.uavs,
                    p.episodes
                );
            }
        }
        if self.cpus_per_run == 0 {
            bail!("cpus_per_run must be at least 1");
        }
        if t.checkpoint_every_steps == Some(0) {
            bail!("transfer.checkpoint_every_steps must be at least 1 (leave it out for one checkpoint at the end)");
        }
        let both = TransferStudy::overridden(&self.teacher, t.both_arms.as_ref(), "both_arms")?;
        TransferStudy::overridden(&both, t.transfer_arm.as_ref(), "transfer_arm")?;
        TransferStudy::overridden(&both, t.scratch_arm.as_ref(), "scratch_arm")?;
        Ok(())
    }
}

/// Replaces a `[teacher]` that names a config file by that file's table with the other keys
/// of `[teacher]` merged over it; an inline teacher is left as it is.
fn resolve_teacher(doc: &mut toml::Table, dir: Option<&Path>) -> anyhow::Result<()> {
    let Some(toml::Value::Table(teacher)) = doc.get_mut("teacher") else {
        // Missing or not a table: deserialising reports it.
        return Ok(());
    };
    let Some(reference) = teacher.remove("config") else {
        return Ok(());
    };
    let toml::Value::String(file) = reference else {
        bail!("teacher.config must be a file name in quotes, found `{reference}`");
    };
    let dir = dir.ok_or_else(|| {
        anyhow!(
            "teacher.config = \"{file}\" names a file, which is resolved relative to the \
             pipeline config: read the config from a file"
        )
    })?;
    let path = dir.join(&file);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("reading the teacher config {}", path.display()))?;
    let mut base: toml::Table =
        toml::from_str(&text).with_context(|| format!("invalid TOML in {}", path.display()))?;
    merge(&mut base, std::mem::take(teacher));
    *teacher = base;
    Ok(())
}

/// Writes `over` into `base`: values replace values, tables merge key by key.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_configs_parse_and_the_full_one_reads_the_teacher_config() {
        PipelineConfig::from_toml_str(QUICK_TOML).unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let full = PipelineConfig::from_toml_file(&root.join("configs/pipeline.toml")).unwrap();
        let teacher = TrainConfig::from_toml_file(&root.join("configs/teacher-4.toml")).unwrap();
        assert_eq!(full.teacher, teacher);
        // What the report folder keeps is self-contained: the teacher inline.
        let written = full.to_toml_string().unwrap();
        assert_eq!(PipelineConfig::from_toml_str(&written).unwrap(), full);
        // The run behind the shipped models is the N = 32 release's distillation variant B
        // (reports/ship-n32/): this config must be that one, DAgger data at 64 UAVs included.
        let variant = root.join("reports/ship-n32/pipeline-distill64.toml");
        let variant = PipelineConfig::from_toml_file(&variant).unwrap();
        assert_eq!(variant.distill.uavs, [2, 4, 8, 16, 32, 64]);
        assert_eq!(variant, full);
    }

    #[test]
    fn teacher_overrides_replace_values_and_merge_tables() {
        let dir = tempfile::tempdir().unwrap();
        let quick = PipelineConfig::from_toml_str(QUICK_TOML).unwrap();
        let teacher = toml::to_string(&quick.teacher).unwrap();
        std::fs::write(dir.path().join("t.toml"), teacher).unwrap();
        let mut doc: toml::Table = toml::from_str(QUICK_TOML).unwrap();
        let mut reference = toml::Table::new();
        reference.insert("config".into(), "t.toml".into());
        reference.insert("seed".into(), 7.into());
        let mut agent = toml::Table::new();
        agent.insert("d_model".into(), 12.into());
        reference.insert("agent".into(), agent.into());
        doc.insert("teacher".into(), reference.into());
        let path = dir.path().join("pipeline.toml");
        std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
        let cfg = PipelineConfig::from_toml_file(&path).unwrap();
        assert_eq!(cfg.teacher.seed, 7);
        assert_eq!(cfg.teacher.agent.d_model, 12);
        // The file's other agent keys survive the override of one of them.
        assert_eq!(cfg.teacher.agent.n_heads, quick.teacher.agent.n_heads);
        assert_eq!(cfg.teacher.n_uavs, quick.teacher.n_uavs);
        // Without a folder to resolve it in, a reference is an error, not a default teacher.
        let text = std::fs::read_to_string(&path).unwrap();
        let err = PipelineConfig::from_toml_str(&text).unwrap_err();
        assert!(format!("{err:#}").contains("names a file"), "{err:#}");
        std::fs::remove_file(dir.path().join("t.toml")).unwrap();
        let err = PipelineConfig::from_toml_file(&path).unwrap_err();
        assert!(format!("{err:#}").contains("t.toml"), "{err:#}");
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
