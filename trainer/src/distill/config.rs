//! Every hyperparameter of a distillation run, in one typed struct read from TOML
//! (`configs/distill*.toml`); the command line overrides single fields.

use std::path::Path;

use dsrnet_runtime::ActionSet;
use serde::{Deserialize, Serialize};

use super::loss::{DistillLoss, SampleWeighting};
use crate::config::Scenario;
use crate::nn::DsrNetConfig;

/// A distillation run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DistillConfig {
    /// Experiment name, part of the default run directory (default "distill").
    pub exp_name: String,
    /// World collected in and evaluated on (default pathway-v1; `pathway-v1-open` is for
    /// tests only).
    pub scenario: Scenario,
    /// Loss that trains the student (default KL).
    pub loss: DistillLoss,
    /// Temperature τ that sharpens the teacher's softmax in the KL loss (default 0.01).
    pub tau: f32,
    /// Swarm sizes data is collected and evaluated at (default 2, 4, 8, 16, 32).
    pub uavs: Vec<usize>,
    /// DAgger rounds: round 0 flies the teacher, later rounds the β-mixture (default 4).
    pub rounds: u32,
    /// Env steps collected per swarm size per round (default 2000). A step yields one
    /// sample per flying UAV, so larger swarms give more samples per step.
    pub steps_per_round: u64,
    /// Episode step limit while collecting (default 400, the benchmark's).
    pub max_episode_steps: u32,
    /// Probability that the teacher acts in round r is `beta_decay^r` (default 0.5).
    pub beta_decay: f64,
    /// Training samples kept (reservoir sampling over everything collected; default 200000).
    pub dataset_capacity: usize,
    /// Split `dataset_capacity` evenly over the swarm sizes, one reservoir each (default
    /// false: one reservoir over everything, where large swarms dominate by their sample
    /// count).
    pub per_size_capacity: bool,
    /// Share of collected episodes held out for the agreement metric (default 0.1).
    pub holdout_fraction: f64,
    /// Passes over the training set after each round's collection (default 4).
    pub epochs_per_round: u32,
    /// Minibatch size in samples (default 256).
    pub batch_size: usize,
    /// Adam learning rate (default 1e-3).
    pub lr: f32,
    /// Global gradient-norm clip (default 10).
    pub grad_clip_norm: f32,
    /// Evaluation episodes per swarm size, seeds 0..E (default 100).
    pub eval_episodes: u64,
    /// Run seed: student init, shuffling, collection seeds, β draws (default 0).
    pub seed: u64,
    /// Student size (default the reference student: d 16, 2 heads, MLP 32, 32).
    pub student: DsrNetConfig,
    /// A fresh fit on the final dataset after the DAgger rounds, shipped instead of the
    /// DAgger student when it does better on validation worlds (default none).
    pub final_fit: Option<FinalFit>,
}

/// The `[final_fit]` table: after the DAgger rounds, `candidates` fresh students train on
/// the whole aggregated dataset (candidate 0 from the run's initial weights and shuffling
/// seed, candidate k from those of [`candidate_seed`]`(seed, k)`); all of them and the DAgger
/// student then fly `selection_episodes` validation worlds (seeds from 900,000, never the
/// benchmark's `0..E`) at every N, and the one with the highest worst-case success ratio to
/// the teacher becomes `student.dsr` (the earliest on a tie, the DAgger student first).
///
/// Why: the DAgger student is trained on a dataset that changes under it (early rounds'
/// epochs see only teacher-flown states); a fit from scratch sees the final mixture for
/// every epoch (reports/tuning/README.md, session 4). Why several: fits on the same data
/// that differ only in their seeds fly differently — on 1,000 validation worlds per N, five
/// τ = 0.01 fits of one recipe had worst ratios from 0.938 to 0.959 (session 5) — so the
/// validation worlds pick among them, and the benchmark's worlds stay unseen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FinalFit {
    /// Loss of the fresh fit (default KL).
    pub loss: DistillLoss,
    /// Passes over the final training set (default 48).
    pub epochs: u32,
    /// Validation episodes per swarm size for the choice (default 100).
    pub selection_episodes: u64,
    /// Where the fit starts (default `fresh`: the run's initial weights).
    pub start: FitStart,
    /// Learning rate of the last epoch, reached linearly from `lr` over the epochs (default:
    /// none, a constant `lr`).
    pub lr_end: Option<f32>,
    /// Fits trained, each with its own initial weights and shuffling seed (default 1).
    pub candidates: u32,
    /// How the fit weights its samples (default `uniform`; `q-range`: by the spread of the
    /// teacher's Q-values, see [`SampleWeighting`]).
    pub weighting: SampleWeighting,
}

/// The seed of final-fit candidate `k` in a run with seed `run_seed`: the run's own for
/// candidate 0 (so a one-candidate fit is the loss comparison's run and is reused), a
/// scrambled one for the others (so candidate 1 of seed 1 is not candidate 0 of seed 2).
pub fn candidate_seed(run_seed: u64, k: u32) -> u64 {
    if k == 0 {
        run_seed
    } else {
        run_seed ^ u64::from(k).wrapping_mul(0x9E37_79B9_7F4A_7C15)
    }
}

impl Default for FinalFit {
    fn default() -> Self {
        FinalFit {
            loss: DistillLoss::Kl,
            epochs: 48,
            selection_episodes: 100,
            start: FitStart::Fresh,
            lr_end: None,
            candidates: 1,
            weighting: SampleWeighting::Uniform,
        }
    }
}

impl FinalFit {
    /// True when this fit's candidate 0 is exactly the loss comparison's fresh run of `loss`
    /// for `epochs` (same initial weights, seed and constant learning rate), so that run can
    /// be reused.
    pub fn is_plain_fit(&self, loss: DistillLoss, epochs: u32) -> bool {
        self.loss == loss
            && self.epochs == epochs
            && self.start == FitStart::Fresh
            && self.lr_end.is_none()
            && self.weighting == SampleWeighting::Uniform
    }

    /// One phrase for reports, e.g. "a fresh kl fit for 48 epochs" or "12 more epochs of the
    /// DAgger student with the nll loss, lr falling to 1e-5".
    pub fn describe(&self) -> String {
        let mut lr = self.lr_end.map_or(String::new(), |end| {
            format!(", lr falling linearly to {end}")
        });
        if self.weighting == SampleWeighting::QRange {
            lr.push_str(", samples weighted by the spread of the teacher's Q-values");
        }
        match (self.start, self.candidates) {
            (FitStart::Fresh, 1) => {
                format!("a fresh {} fit for {} epochs{lr}", self.loss, self.epochs)
            }
            (FitStart::Fresh, k) => format!(
                "{k} fresh {} fits (each its own initial weights and shuffling seed) for {} \
                 epochs{lr}",
                self.loss, self.epochs
            ),
            (FitStart::Dagger, 1) => format!(
                "{} more epochs of the DAgger student with the {} loss{lr}",
                self.epochs, self.loss
            ),
            (FitStart::Dagger, k) => format!(
                "{} more epochs of the DAgger student with the {} loss{lr} ({k} candidates, \
                 each its own shuffling seed)",
                self.epochs, self.loss
            ),
        }
    }

    /// The learning rate of epoch `epoch` (0-based) for a run whose `lr` is `lr`.
    pub fn lr_at_epoch(&self, lr: f32, epoch: u32) -> f32 {
        match self.lr_end {
            Some(end) if self.epochs > 1 => {
                let frac = f64::from(epoch.min(self.epochs - 1)) / f64::from(self.epochs - 1);
                (f64::from(lr) + frac * (f64::from(end) - f64::from(lr))) as f32
            }
            Some(end) => end,
            None => lr,
        }
    }
}

/// Most final-fit candidates a run may train (each is a full fit; more is a config typo).
pub const MAX_FINAL_FIT_CANDIDATES: u32 = 64;

/// The weights a final fit starts from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FitStart {
    /// The run's initial weights: a fit from scratch on the final dataset.
    #[default]
    Fresh,
    /// The DAgger student's final weights (with a fresh Adam state): more epochs on the final
    /// dataset, usually with a decaying learning rate.
    Dagger,
}

impl Default for DistillConfig {
    fn default() -> Self {
        DistillConfig {
            exp_name: "distill".into(),
            scenario: Scenario::PathwayV1,
            loss: DistillLoss::Kl,
            tau: 0.01,
            uavs: vec![2, 4, 8, 16, 32],
            rounds: 4,
            steps_per_round: 2000,
            max_episode_steps: 400,
            beta_decay: 0.5,
            dataset_capacity: 200_000,
            per_size_capacity: false,
            holdout_fraction: 0.1,
            epochs_per_round: 4,
            batch_size: 256,
            lr: 1e-3,
            grad_clip_norm: 10.0,
            eval_episodes: 100,
            seed: 0,
            student: DsrNetConfig::student(),
            final_fit: None,
        }
    }
}

/// A [`DistillConfig`] that cannot run.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum DistillConfigError {
    /// The TOML did not parse or named an unknown field.
    Toml(String),
    /// A field is out of range; the message names it.
    Invalid(String),
    /// The student's action set is not the teacher's: it learns the teacher's Q-values,
    /// one per action, so both must score the same actions.
    ActionSetMismatch {
        /// The teacher model's set.
        teacher: ActionSet,
        /// The `[student]` table's `action_set`.
        student: ActionSet,
    },
}

impl core::fmt::Display for DistillConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DistillConfigError::Toml(e) => write!(f, "invalid distillation config: {e}"),
            DistillConfigError::Invalid(e) => write!(f, "invalid distillation config: {e}"),
            DistillConfigError::ActionSetMismatch { teacher, student } => write!(
                f,
                "invalid distillation config: student action_set: expected the teacher's, \
                 {teacher} ({} actions), found {student} ({} actions); set \
                 `action_set = {teacher}` in [student]",
                teacher.len(),
                student.len()
            ),
        }
    }
}

impl std::error::Error for DistillConfigError {}

impl DistillConfig {
    /// Parses a TOML document; omitted fields take their defaults.
    pub fn from_toml_str(s: &str) -> Result<Self, DistillConfigError> {
        toml::from_str(s).map_err(|e| DistillConfigError::Toml(e.to_string()))
    }

    /// Reads and parses a TOML file.
    pub fn from_toml_file(path: &Path) -> anyhow::Result<Self> {
        let s = std::fs::read_to_string(path)?;
        Ok(Self::from_toml_str(&s)?)
    }

    /// The config as TOML (stored beside the run's results).
    pub fn to_toml(&self) -> String {
        // A struct of plain fields always serialises.
        toml::to_string(self).unwrap_or_default()
    }

    /// `{scenario}__{exp_name}-{loss}__{seed}`, the default run directory name.
    pub fn run_name(&self) -> String {
        format!(
            "{}__{}-{}__{}",
            self.scenario.name(),
            self.exp_name,
            self.loss,
            self.seed
        )
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), DistillConfigError> {
        let bad = |m: String| Err(DistillConfigError::Invalid(m));
        if !(self.tau.is_finite() && self.tau > 0.0) {
            return bad(format!("tau must be positive and finite, got {}", self.tau));
        }
        if self.uavs.is_empty() {
            return bad("uavs needs at least one swarm size".into());
        }
        if let Some(&n) = self
            .uavs
            .iter()
            .find(|&&n| n == 0 || n > dsrnet_sim::MAX_UAVS)
        {
            return bad(format!(
                "swarm size {n} is outside 1..={}",
                dsrnet_sim::MAX_UAVS
            ));
        }
        if self.rounds == 0 || self.steps_per_round == 0 || self.epochs_per_round == 0 {
            return bad("rounds, steps_per_round and epochs_per_round must be positive".into());
        }
        if self.max_episode_steps == 0 {
            return bad("max_episode_steps must be positive".into());
        }
        if !(0.0..=1.0).contains(&self.beta_decay) {
            return bad(format!(
                "beta_decay must be in [0, 1], got {}",
                self.beta_decay
            ));
        }
        if !(0.0..1.0).contains(&self.holdout_fraction) {
            return bad(format!(
                "holdout_fraction must be in [0, 1), got {}",
                self.holdout_fraction
            ));
        }
        if self.dataset_capacity == 0 || self.batch_size == 0 {
            return bad("dataset_capacity and batch_size must be positive".into());
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad(format!("lr must be positive, got {}", self.lr));
        }
        if !(self.grad_clip_norm.is_finite() && self.grad_clip_norm > 0.0) {
            return bad(format!(
                "grad_clip_norm must be positive, got {}",
                self.grad_clip_norm
            ));
        }
        if let Some(f) = &self.final_fit {
            if let Some(end) = f.lr_end {
                if !(end.is_finite() && end > 0.0) {
                    return bad(format!("final_fit.lr_end must be positive, got {end}"));
                }
            }
            if f.epochs == 0 || f.selection_episodes == 0 {
                return bad(format!(
                    "final_fit needs positive epochs and selection_episodes, got {} and {}",
                    f.epochs, f.selection_episodes
                ));
            }
            if !(1..=MAX_FINAL_FIT_CANDIDATES).contains(&f.candidates) {
                return bad(format!(
                    "final_fit.candidates must be 1 to {MAX_FINAL_FIT_CANDIDATES}, got {}",
                    f.candidates
                ));
            }
        }
        self.student
            .validate()
            .map_err(|e| DistillConfigError::Invalid(format!("student: {e}")))
    }

    /// Checks the student against the teacher model's action set (a student scores the
    /// teacher's actions, so the two must be one set).
    pub fn check_teacher(&self, teacher: ActionSet) -> Result<(), DistillConfigError> {
        if self.student.action_set == teacher {
            Ok(())
        } else {
            Err(DistillConfigError::ActionSetMismatch {
                teacher,
                student: self.student.action_set,
            })
        }
    }
}

/// A student size from a preset name (`student`, `teacher`) or a TOML file holding
/// `d_model`, `n_heads` and `mlp_hidden`.
pub fn parse_student_spec(spec: &str) -> anyhow::Result<DsrNetConfig> {
    match spec {
        "student" => Ok(DsrNetConfig::student()),
        "teacher" => Ok(DsrNetConfig::teacher()),
        path => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                anyhow::anyhow!(
                    "student config `{path}` is neither a preset (student, teacher) nor a \
                     readable TOML file: {e}"
                )
            })?;
            toml::from_str(&text).map_err(|e| anyhow::anyhow!("student config {path}: {e}"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidate_zero_keeps_the_run_seed_and_the_others_do_not_collide() {
        assert_eq!(candidate_seed(7, 0), 7);
        let mut seeds: Vec<u64> = (0..4u64)
            .flat_map(|run| (0..8).map(move |k| candidate_seed(run, k)))
            .collect();
        seeds.sort_unstable();
        seeds.dedup();
        assert_eq!(
            seeds.len(),
            32,
            "two (run seed, candidate) pairs share a seed"
        );
    }

    #[test]
    fn defaults_round_trip_and_validate() {
        let c = DistillConfig::default();
        c.validate().unwrap();
        assert_eq!(DistillConfig::from_toml_str(&c.to_toml()).unwrap(), c);
        let c = DistillConfig::from_toml_str("loss = \"nll\"\nuavs = [4]\n").unwrap();
        assert_eq!((c.loss, c.uavs.as_slice()), (DistillLoss::Nll, &[4][..]));
        assert!(DistillConfig::from_toml_str("bogus = 1").is_err());
        let bad = DistillConfig {
            holdout_fraction: 1.0,
            ..DistillConfig::default()
        };
        assert!(bad.validate().is_err());
        let with_fit = DistillConfig::from_toml_str(
            "loss = \"nll\"\n[final_fit]\nloss = \"kl\"\nepochs = 3\n",
        )
        .unwrap();
        let fit = with_fit.final_fit.unwrap();
        assert_eq!(
            (fit.loss, fit.epochs, fit.selection_episodes),
            (DistillLoss::Kl, 3, 100)
        );
        assert_eq!(
            DistillConfig::from_toml_str(&with_fit.to_toml()).unwrap(),
            with_fit
        );
        let no_episodes = DistillConfig {
            final_fit: Some(FinalFit {
                selection_episodes: 0,
                ..FinalFit::default()
            }),
            ..DistillConfig::default()
        };
        assert!(no_episodes.validate().is_err());
        for candidates in [0, MAX_FINAL_FIT_CANDIDATES + 1] {
            let c = DistillConfig {
                final_fit: Some(FinalFit {
                    candidates,
                    ..FinalFit::default()
                }),
                ..DistillConfig::default()
            };
            let err = c.validate().unwrap_err().to_string();
            assert!(err.contains("final_fit.candidates"), "{err}");
        }
        let several = DistillConfig::from_toml_str("[final_fit]\ncandidates = 4\n").unwrap();
        assert_eq!(several.final_fit.map(|f| f.candidates), Some(4));
        assert!(FinalFit::default().describe().starts_with("a fresh kl fit"));
        let four = FinalFit {
            candidates: 4,
            ..FinalFit::default()
        };
        assert!(
            four.describe().starts_with("4 fresh kl fits"),
            "{}",
            four.describe()
        );
        let annealed = FinalFit {
            epochs: 5,
            lr_end: Some(1e-5),
            start: FitStart::Dagger,
            ..FinalFit::default()
        };
        let lrs: Vec<f32> = (0..6).map(|e| annealed.lr_at_epoch(1e-3, e)).collect();
        assert_eq!(lrs[0], 1e-3);
        assert!((lrs[2] - 5.05e-4).abs() < 1e-9, "{lrs:?}");
        assert_eq!((lrs[4], lrs[5]), (1e-5, 1e-5));
        assert_eq!(FinalFit::default().lr_at_epoch(1e-3, 7), 1e-3);
        let text = DistillConfig {
            final_fit: Some(annealed),
            ..DistillConfig::default()
        }
        .to_toml();
        assert!(text.contains("start = \"dagger\""), "{text}");
        assert_eq!(
            DistillConfig::from_toml_str(&text).unwrap().final_fit,
            Some(annealed)
        );
        assert_eq!(
            parse_student_spec("student").unwrap(),
            DsrNetConfig::student()
        );
        assert!(parse_student_spec("/no/such/file.toml").is_err());
    }

    #[test]
    fn the_student_takes_its_teachers_action_set() {
        let cfg = DistillConfig::from_toml_str(
            "[student]\nd_model = 16\nn_heads = 2\nmlp_hidden = [32, 32]\naction_set = 2\n",
        )
        .unwrap();
        assert_eq!(cfg.student.action_set, ActionSet::V2);
        assert!(cfg.to_toml().contains("action_set = 2"));
        assert_eq!(cfg.check_teacher(ActionSet::V2), Ok(()));
        let err = cfg.check_teacher(ActionSet::V1).unwrap_err();
        assert_eq!(
            err,
            DistillConfigError::ActionSetMismatch {
                teacher: ActionSet::V1,
                student: ActionSet::V2
            }
        );
        let msg = err.to_string();
        assert!(
            msg.contains("expected the teacher's, 1 (9 actions), found 2 (17 actions)"),
            "{msg}"
        );
        let default = DistillConfig::default();
        assert_eq!(default.student.action_set, ActionSet::V1);
        // Set 1 is left out of the TOML, so older configs keep their bytes.
        assert!(!default.to_toml().contains("action_set"));
        assert_eq!(default.check_teacher(ActionSet::V1), Ok(()));
        assert!(default.check_teacher(ActionSet::V2).is_err());
        match DistillConfig::from_toml_str("[student]\naction_set = 3\n") {
            Err(DistillConfigError::Toml(m)) => {
                assert!(
                    m.contains("expected 1 (9 actions) or 2 (17 actions), found 3"),
                    "{m}"
                )
            }
            other => panic!("action_set = 3 accepted: {other:?}"),
        }
    }

    #[test]
    fn the_student_can_use_per_kind_attention() {
        let cfg = DistillConfig::from_toml_str(
            "[student]\nd_model = 16\nn_heads = 2\nmlp_hidden = [32, 32]\nattention = \"per-kind\"\n",
        )
        .unwrap();
        assert_eq!(cfg.student.attention, dsrnet_runtime::Attention::PerKind);
        assert_eq!(DistillConfig::from_toml_str(&cfg.to_toml()).unwrap(), cfg);
        assert_eq!(
            DistillConfig::default().student.attention,
            dsrnet_runtime::Attention::Shared
        );
        assert!(DistillConfig::from_toml_str("[student]\nattention = \"both\"\n").is_err());
    }
}
