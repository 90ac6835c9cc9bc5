//! The pipeline's runs reduced once to the figures the report shows, before anything is
//! rendered: the teacher's curve and best snapshot, and per transfer size and arm (transfer,
//! scratch) the figures over its seeds.
//!
//! For one run with greedy validation success s(t_k) at env steps t_0 = 0 < t_1 < … < t_K
//! and a threshold θ:
//!
//! ```text
//! jumpstart          = s(t_0)                       the starting weights' success
//! steps to θ         = min { t_k : s(t_k) ≥ θ }     None when no evaluation reaches θ
//! final success      = s(t_K)
//! ```
//!
//! Over the seeds of an arm: each figure as mean and [min, max] ([`Spread`]); the mean steps
//! to θ only when every seed reached θ (otherwise a mean would hide the runs that did not).

use dsrnet_sim::Metrics;
use dsrnet_trainer::best::BestSnapshot;
use dsrnet_trainer::config::LearnerKind;

use super::curves::{Curve, Spread};
use super::pick::PickRecord;
use super::runs::RunSpec;
use super::{PipelineConfig, Plan};

/// Everything the report shows, computed from the finished runs and the final evaluation.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Success threshold θ of "env steps to θ".
    pub threshold: f64,
    /// The teacher run.
    pub teacher: TeacherSummary,
    /// How the transfer arm's settings differ from its scratch twin's (`None` without a
    /// transfer stage).
    pub arms: Option<ArmSettings>,
    /// Which state of a transfer run the next size starts from.
    pub chain: super::ChainRule,
    /// The study's own run-config keys for both arms, as inline TOML (`None`: none).
    pub both_arms: Option<String>,
    /// The run-config keys of the transfer arm alone, as inline TOML (`None`: none).
    pub transfer_arm: Option<String>,
    /// The run-config keys of the scratch arm alone, as inline TOML (`None`: none).
    pub scratch_arm: Option<String>,
    /// One entry per transfer size, in curriculum order.
    pub sizes: Vec<SizeSummary>,
    /// Teacher and student success per evaluated N where both were evaluated.
    pub distill: Vec<DistillRow>,
    /// With `[pick_teacher]`: which fine-tuned run ships as the teacher, and why.
    pub pick: Option<PickRecord>,
}

/// The teacher run's figures.
#[derive(Clone, Debug)]
pub struct TeacherSummary {
    /// UAVs it trained with.
    pub n_uavs: usize,
    /// Its learner.
    pub learner: LearnerKind,
    /// Its env-step budget.
    pub total_env_steps: u64,
    /// Its seed.
    pub seed: u64,
    /// Validation episodes per evaluation.
    pub eval_episodes: u32,
    /// Env steps between evaluations.
    pub eval_every_steps: u64,
    /// Its validation curve.
    pub curve: Curve,
    /// Its best validation snapshot (`None` if it never wrote one).
    pub best: Option<BestSnapshot>,
    /// Env steps to θ.
    pub steps_to_threshold: Option<u64>,
    /// Success at the last evaluation.
    pub final_success: f64,
}

/// The settings in which a transfer run differs from its scratch twin (the first pair's:
/// every size shares them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmSettings {
    /// ε at the start of a transfer run.
    pub transfer_epsilon_start: f32,
    /// ε at the start of a scratch run.
    pub scratch_epsilon_start: f32,
    /// ε both anneal to.
    pub epsilon_end: f32,
    /// Updates at the start of a transfer run in which only the mixer learns.
    pub transfer_freeze_agent_updates: u64,
    /// Learning-rate warm-up of both arms, in updates.
    pub lr_warmup_updates: u64,
}

/// One transfer size: both arms over their seeds.
#[derive(Clone, Debug)]
pub struct SizeSummary {
    /// UAVs at this size.
    pub n_uavs: usize,
    /// UAVs of the size the transfer arm starts from.
    pub from_n_uavs: usize,
    /// Env steps of every run at this size.
    pub budget_env_steps: u64,
    /// Env steps between evaluations (the curves' x spacing).
    pub eval_every_steps: u64,
    /// The transfer arm.
    pub transfer: ArmSummary,
    /// The scratch arm.
    pub scratch: ArmSummary,
}

/// One arm at one size, over its seeds.
#[derive(Clone, Debug)]
pub struct ArmSummary {
    /// Each seed's validation curve, seed 0 first.
    pub curves: Vec<Curve>,
    /// Jumpstart over the seeds.
    pub jumpstart: Option<Spread>,
    /// Env steps to θ per seed.
    pub steps_to_threshold: Vec<Option<u64>>,
    /// Mean env steps to θ, when every seed reached θ.
    pub mean_steps_to_threshold: Option<f64>,
    /// Final success over the seeds.
    pub final_success: Option<Spread>,
}

/// The student's success against the teacher's at one N of the final evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistillRow {
    /// Swarm size.
    pub n_uavs: usize,
    /// The teacher's success.
    pub teacher_success: f64,
    /// The student's success.
    pub student_success: f64,
}

impl DistillRow {
    /// Student success over teacher success (`None` when the teacher never succeeds).
    pub fn ratio(&self) -> Option<f64> {
        (self.teacher_success > 0.0).then(|| self.student_success / self.teacher_success)
    }
}

impl ArmSummary {
    /// Reads the runs' curves and reduces them.
    fn read(runs: &[RunSpec], threshold: f64) -> anyhow::Result<ArmSummary> {
        let curves: Vec<Curve> = runs
            .iter()
            .map(|s| Curve::read(&s.dir))
            .collect::<anyhow::Result<_>>()?;
        Ok(ArmSummary::of(curves, threshold))
    }

    /// Reduces `curves` (one per seed).
    pub fn of(curves: Vec<Curve>, threshold: f64) -> ArmSummary {
        let js: Vec<f64> = curves.iter().map(Curve::jumpstart).collect();
        let fin: Vec<f64> = curves.iter().map(Curve::final_success).collect();
        let steps_to_threshold: Vec<Option<u64>> =
            curves.iter().map(|c| c.steps_to(threshold)).collect();
        let reached: Option<Vec<f64>> = steps_to_threshold
            .iter()
            .map(|t| t.map(|t| t as f64))
            .collect();
        let mean_steps_to_threshold = reached
            .filter(|v| !v.is_empty())
            .map(|v| v.iter().sum::<f64>() / v.len() as f64);
        ArmSummary {
            jumpstart: Spread::of(&js),
            final_success: Spread::of(&fin),
            steps_to_threshold,
            mean_steps_to_threshold,
            curves,
        }
    }
}

impl Summary {
    /// Reads every run of `plan` (and the pick, in `out`) once and pairs teacher and student
    /// in `results`.
    pub fn build(
        cfg: &PipelineConfig,
        plan: &Plan,
        out: &std::path::Path,
        results: &[(String, Metrics)],
    ) -> anyhow::Result<Summary> {
        let threshold = cfg.transfer.threshold;
        let t = &plan.teacher;
        let curve = Curve::read(&t.dir)?;
        let teacher = TeacherSummary {
            n_uavs: t.cfg.n_uavs,
            learner: t.cfg.learner,
            total_env_steps: t.cfg.total_env_steps,
            seed: t.cfg.seed,
            eval_episodes: t.cfg.eval_episodes,
            eval_every_steps: t.cfg.eval_every_steps,
            best: BestSnapshot::load(&t.dir)?,
            steps_to_threshold: curve.steps_to(threshold),
            final_success: curve.final_success(),
            curve,
        };
        let arms = plan
            .study
            .first()
            .and_then(|(_, _, tr, sc)| tr.first().zip(sc.first()))
            .map(|(tr, sc)| ArmSettings {
                transfer_epsilon_start: tr.cfg.epsilon_start,
                scratch_epsilon_start: sc.cfg.epsilon_start,
                epsilon_end: sc.cfg.epsilon_end,
                transfer_freeze_agent_updates: tr.cfg.freeze_agent_updates,
                lr_warmup_updates: sc.cfg.lr_warmup_updates,
            });
        let mut sizes = Vec::new();
        for (k, (n, from_n, transfer, scratch)) in plan.study.iter().enumerate() {
            sizes.push(SizeSummary {
                n_uavs: *n,
                from_n_uavs: *from_n,
                budget_env_steps: cfg.transfer.steps[k],
                eval_every_steps: cfg.transfer.eval_every_steps[k],
                transfer: ArmSummary::read(transfer, threshold)?,
                scratch: ArmSummary::read(scratch, threshold)?,
            });
        }
        let find = |name: &str, n: usize| {
            results
                .iter()
                .find(|(p, m)| p == name && m.n_uavs == n)
                .map(|(_, m)| m.success.value)
        };
        let distill = cfg
            .eval
            .uavs
            .iter()
            .filter_map(|&n| {
                Some(DistillRow {
                    n_uavs: n,
                    teacher_success: find("teacher", n)?,
                    student_success: find("student", n)?,
                })
            })
            .collect();
        let inline = |t: &Option<toml::Table>| {
            t.as_ref().map(|t| {
                t.iter()
                    .map(|(k, v)| format!("`{k} = {v}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
        };
        Ok(Summary {
            threshold,
            teacher,
            arms,
            chain: cfg.transfer.chain.unwrap_or_default(),
            both_arms: inline(&cfg.transfer.both_arms),
            transfer_arm: inline(&cfg.transfer.transfer_arm),
            scratch_arm: inline(&cfg.transfer.scratch_arm),
            sizes,
            distill,
            pick: match cfg.pick_teacher {
                Some(_) => Some(PickRecord::load(out)?),
                None => None,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arm_has_a_mean_steps_to_threshold_only_when_every_seed_reached_it() {
        let reached = Curve {
            points: vec![(0, 0.2), (100, 0.85), (200, 0.7)],
        };
        let never = Curve {
            points: vec![(0, 0.4), (100, 0.5)],
        };
        let both = ArmSummary::of(vec![reached.clone(), reached.clone()], 0.8);
        assert_eq!(both.steps_to_threshold, vec![Some(100), Some(100)]);
        assert_eq!(both.mean_steps_to_threshold, Some(100.0));
        let one = ArmSummary::of(vec![reached, never], 0.8);
        assert_eq!(one.steps_to_threshold, vec![Some(100), None]);
        assert_eq!(one.mean_steps_to_threshold, None);
        let js = one.jumpstart.unwrap();
        assert_eq!((js.min, js.max), (0.2, 0.4));
        let fin = one.final_success.unwrap();
        assert!((fin.mean - 0.6).abs() < 1e-12);
        assert_eq!(ArmSummary::of(vec![], 0.8).mean_steps_to_threshold, None);
    }

    #[test]
    fn the_distillation_ratio_needs_a_succeeding_teacher() {
        let row = DistillRow {
            n_uavs: 4,
            teacher_success: 0.5,
            student_success: 0.45,
        };
        assert!((row.ratio().unwrap() - 0.9).abs() < 1e-12);
        let zero = DistillRow {
            teacher_success: 0.0,
            ..row
        };
        assert_eq!(zero.ratio(), None);
    }
}
