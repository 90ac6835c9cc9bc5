//! Schedules over env steps: ε falls linearly, then stays; the learning rate falls linearly
//! from `lr` to `lr_end` over the whole run when `lr_end` is set.
//!
//! A config's schedules are written in three units: env steps (budget, ε, learning-rate decay,
//! evaluations, checkpoints, `learning_starts_steps`), updates (warm-up, freeze, hard target
//! copies) and episodes (`learning_starts_episodes`). [`SchedulePlan`] puts them on one axis
//! for a given run, and [`SchedulePlan::warnings`] names the combinations that cannot do what
//! they say — ε done before the first update, a target network that is never copied, a
//! warm-up longer than the run — with the numbers, so that a config written for one swarm
//! size is not silently meaningless at another.

use crate::config::{TargetUpdate, TrainConfig};

/// Linear ε schedule over env steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpsilonSchedule {
    /// ε at step 0.
    pub start: f32,
    /// ε from `anneal_steps` on.
    pub end: f32,
    /// Steps over which ε moves from `start` to `end`.
    pub anneal_steps: u64,
}

impl EpsilonSchedule {
    /// The schedule of `cfg`.
    pub fn from_config(cfg: &TrainConfig) -> Self {
        EpsilonSchedule {
            start: cfg.epsilon_start,
            end: cfg.epsilon_end,
            anneal_steps: cfg.epsilon_anneal_steps,
        }
    }

    /// ε after `env_steps` steps.
    pub fn at(&self, env_steps: u64) -> f32 {
        if self.anneal_steps == 0 || env_steps >= self.anneal_steps {
            return self.end;
        }
        let frac = env_steps as f64 / self.anneal_steps as f64;
        (f64::from(self.start) + frac * (f64::from(self.end) - f64::from(self.start))) as f32
    }
}

/// The learning rate of update number `updates` (0-based) taken after `env_steps` steps:
/// [`lr_decayed`], scaled by `(k + 1) / lr_warmup_updates` during the warm-up, where `k`
/// counts updates from the start and again from the end of `freeze_agent_updates`: the agent
/// network's optimizer statistics are still empty when it starts learning there, so its
/// first steps would be the same up-to-10× steps the first warm-up prevents.
pub fn lr_at(cfg: &TrainConfig, env_steps: u64, updates: u64) -> f32 {
    let lr = lr_decayed(cfg, env_steps);
    let k = match updates.checked_sub(cfg.freeze_agent_updates) {
        Some(after_freeze) if cfg.freeze_agent_updates > 0 => after_freeze,
        _ => updates,
    };
    if k >= cfg.lr_warmup_updates {
        return lr;
    }
    (f64::from(lr) * (k + 1) as f64 / cfg.lr_warmup_updates as f64) as f32
}

/// The learning rate after `env_steps` steps: `lr`, or the linear blend towards `lr_end`
/// reached at `total_env_steps` (and kept after it, for a run extended past its budget).
pub fn lr_decayed(cfg: &TrainConfig, env_steps: u64) -> f32 {
    let Some(end) = cfg.lr_end else {
        return cfg.lr;
    };
    if cfg.total_env_steps == 0 || env_steps >= cfg.total_env_steps {
        return end;
    }
    let frac = env_steps as f64 / cfg.total_env_steps as f64;
    (f64::from(cfg.lr) + frac * (f64::from(end) - f64::from(cfg.lr))) as f32
}

/// A run's schedules in env steps and updates.
///
/// Episode lengths are not known before the run, so a start given in episodes is a range:
/// at least one step and at most `max_episode_steps` per episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SchedulePlan {
    /// The run's budget in env steps.
    pub total_env_steps: u64,
    /// Fewest env steps collected before the first update can happen.
    pub first_update_min_steps: u64,
    /// Most env steps collected before the first update happens.
    pub first_update_max_steps: u64,
    /// Env steps after which ε stays at `epsilon_end` (0 when ε is constant).
    pub epsilon_anneal_end_steps: u64,
    /// Most updates the run can do; `None` with `env_steps_per_update = 0`, where the count
    /// depends on episode lengths.
    pub max_updates: Option<u64>,
    /// Updates of learning-rate warm-up.
    pub warmup_updates: u64,
    /// Updates during which only the mixer learns.
    pub freeze_agent_updates: u64,
    /// Updates between hard target copies; `None` for Polyak averaging.
    pub target_copy_every_updates: Option<u64>,
    /// Env steps between greedy evaluations (0: never).
    pub eval_every_steps: u64,
    /// Greedy evaluations in the run, the one at step 0 included (0 when evaluation is off).
    pub evaluations: u64,
    /// Validation episodes over the run: `evaluations × eval_episodes` at each swarm size
    /// (a run over `n_uavs_choices` is validated at every size). Env steps, updates and ε do
    /// not depend on the sizes: they count team steps, whatever the episode's N.
    pub validation_episodes: u64,
}

/// A schedule that cannot do what its config says, with the numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ScheduleWarning {
    /// Replay cannot fill before the budget ends: no update at all.
    NoLearning {
        /// Fewest env steps before the first update.
        first_update_min_steps: u64,
        /// The budget.
        total_env_steps: u64,
    },
    /// ε reaches its end before the first update could happen: the network that learns
    /// never explores with the ε the config asks for.
    EpsilonDoneBeforeLearning {
        /// Env steps at which ε stops annealing.
        anneal_end_steps: u64,
        /// Fewest env steps before the first update.
        first_update_min_steps: u64,
    },
    /// ε may reach its end before the first update: learning starts after a number of
    /// episodes, whose length in env steps is only known as a range, and ε ends inside it.
    /// Give the start in env steps (`learning_starts_steps`) to make it definite.
    EpsilonMayBeDoneBeforeLearning {
        /// Env steps at which ε stops annealing.
        anneal_end_steps: u64,
        /// Most env steps before the first update.
        first_update_max_steps: u64,
    },
    /// The hard target copy comes fewer than twice in the run, so the bootstrapped targets
    /// are the initial network's (or a single snapshot's) for most or all of it.
    TargetRarelyCopied {
        /// Updates between copies.
        every_updates: u64,
        /// Most updates in the run.
        max_updates: u64,
    },
    /// The learning-rate warm-up does not finish within the run.
    WarmupLongerThanRun {
        /// Warm-up length in updates.
        warmup_updates: u64,
        /// Most updates in the run.
        max_updates: u64,
    },
    /// The agent network is frozen for the whole run.
    FrozenForWholeRun {
        /// Freeze length in updates.
        freeze_agent_updates: u64,
        /// Most updates in the run.
        max_updates: u64,
    },
    /// Evaluation is on, but only the untrained network at step 0 is evaluated.
    OnlyInitialEvaluation {
        /// Env steps between evaluations.
        eval_every_steps: u64,
        /// The budget.
        total_env_steps: u64,
    },
}

impl std::fmt::Display for ScheduleWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            ScheduleWarning::NoLearning {
                first_update_min_steps,
                total_env_steps,
            } => write!(
                f,
                "no update in the run: learning starts after at least {first_update_min_steps} \
                 env steps, the budget is {total_env_steps}"
            ),
            ScheduleWarning::EpsilonDoneBeforeLearning {
                anneal_end_steps,
                first_update_min_steps,
            } => write!(
                f,
                "epsilon finishes annealing at {anneal_end_steps} env steps, before the first \
                 update can happen (at least {first_update_min_steps})"
            ),
            ScheduleWarning::EpsilonMayBeDoneBeforeLearning {
                anneal_end_steps,
                first_update_max_steps,
            } => write!(
                f,
                "epsilon finishes annealing at {anneal_end_steps} env steps, and the first update \
                 may come as late as {first_update_max_steps} (learning starts after a number of \
                 episodes); set learning_starts_steps"
            ),
            ScheduleWarning::TargetRarelyCopied {
                every_updates,
                max_updates,
            } => write!(
                f,
                "the target network is copied every {every_updates} updates but the run does at \
                 most {max_updates}: {} copies",
                max_updates / every_updates
            ),
            ScheduleWarning::WarmupLongerThanRun {
                warmup_updates,
                max_updates,
            } => write!(
                f,
                "the learning-rate warm-up lasts {warmup_updates} updates but the run does at \
                 most {max_updates}"
            ),
            ScheduleWarning::FrozenForWholeRun {
                freeze_agent_updates,
                max_updates,
            } => write!(
                f,
                "the agent network is frozen for {freeze_agent_updates} updates but the run does \
                 at most {max_updates}: it never learns"
            ),
            ScheduleWarning::OnlyInitialEvaluation {
                eval_every_steps,
                total_env_steps,
            } => write!(
                f,
                "evaluations every {eval_every_steps} env steps in a run of {total_env_steps}: \
                 only the untrained network is evaluated"
            ),
        }
    }
}

impl SchedulePlan {
    /// The schedules of `cfg` on one axis.
    pub fn of(cfg: &TrainConfig) -> Self {
        // The first update needs `learning_starts_episodes` episodes in replay and
        // `learning_starts_steps` steps; it comes at the end of an episode.
        let episodes = cfg.learning_starts_episodes as u64;
        let first_update_min_steps = cfg.learning_starts_steps.max(episodes);
        let by_episodes_max = episodes * u64::from(cfg.max_episode_steps);
        let first_update_max_steps = by_episodes_max
            .max(cfg.learning_starts_steps + u64::from(cfg.max_episode_steps.saturating_sub(1)));
        let max_updates = match cfg.env_steps_per_update {
            0 => None,
            // Updates are due at every multiple of k after the first update's episode; the
            // last episode may run past the budget by up to one episode.
            k => Some(
                (cfg.total_env_steps + u64::from(cfg.max_episode_steps))
                    .saturating_sub(first_update_min_steps)
                    / k,
            ),
        };
        let epsilon_anneal_end_steps = if cfg.epsilon_start == cfg.epsilon_end {
            0
        } else {
            cfg.epsilon_anneal_steps
        };
        let evaluations = match cfg.eval_every_steps {
            0 => 0,
            k => cfg.total_env_steps / k + 1,
        };
        SchedulePlan {
            total_env_steps: cfg.total_env_steps,
            first_update_min_steps,
            first_update_max_steps,
            epsilon_anneal_end_steps,
            max_updates,
            warmup_updates: cfg.lr_warmup_updates,
            freeze_agent_updates: cfg.freeze_agent_updates,
            target_copy_every_updates: match cfg.target_update {
                TargetUpdate::Hard { every_updates } => Some(every_updates),
                TargetUpdate::Polyak { .. } => None,
            },
            eval_every_steps: cfg.eval_every_steps,
            evaluations,
            validation_episodes: evaluations
                * u64::from(cfg.eval_episodes)
                * cfg.n_uavs_choices.as_ref().map_or(1, |c| c.len() as u64),
        }
    }

    /// What in the plan cannot work as configured (empty when everything can).
    pub fn warnings(&self) -> Vec<ScheduleWarning> {
        let mut out = Vec::new();
        if self.first_update_min_steps >= self.total_env_steps {
            out.push(ScheduleWarning::NoLearning {
                first_update_min_steps: self.first_update_min_steps,
                total_env_steps: self.total_env_steps,
            });
        }
        if self.epsilon_anneal_end_steps > 0
            && self.epsilon_anneal_end_steps <= self.first_update_min_steps
        {
            out.push(ScheduleWarning::EpsilonDoneBeforeLearning {
                anneal_end_steps: self.epsilon_anneal_end_steps,
                first_update_min_steps: self.first_update_min_steps,
            });
        } else if self.epsilon_anneal_end_steps > 0
            && self.epsilon_anneal_end_steps <= self.first_update_max_steps
        {
            out.push(ScheduleWarning::EpsilonMayBeDoneBeforeLearning {
                anneal_end_steps: self.epsilon_anneal_end_steps,
                first_update_max_steps: self.first_update_max_steps,
            });
        }
        if let Some(max_updates) = self.max_updates.filter(|&u| u > 0) {
            if let Some(every_updates) = self.target_copy_every_updates {
                if max_updates < 2 * every_updates {
                    out.push(ScheduleWarning::TargetRarelyCopied {
                        every_updates,
                        max_updates,
                    });
                }
            }
            if self.warmup_updates > max_updates {
                out.push(ScheduleWarning::WarmupLongerThanRun {
                    warmup_updates: self.warmup_updates,
                    max_updates,
                });
            }
            if self.freeze_agent_updates >= max_updates {
                out.push(ScheduleWarning::FrozenForWholeRun {
                    freeze_agent_updates: self.freeze_agent_updates,
                    max_updates,
                });
            }
        }
        if self.evaluations == 1 {
            out.push(ScheduleWarning::OnlyInitialEvaluation {
                eval_every_steps: self.eval_every_steps,
                total_env_steps: self.total_env_steps,
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lr_constant_without_end_and_linear_with_it() {
        let mut cfg = TrainConfig {
            lr: 5e-4,
            total_env_steps: 100_000,
            ..TrainConfig::default()
        };
        assert_eq!(lr_decayed(&cfg, 0), 5e-4);
        assert_eq!(lr_decayed(&cfg, 99_999), 5e-4);
        cfg.lr_end = Some(5e-5);
        assert_eq!(lr_decayed(&cfg, 0), 5e-4);
        assert!((lr_decayed(&cfg, 50_000) - 2.75e-4).abs() < 1e-9);
        assert_eq!(lr_decayed(&cfg, 100_000), 5e-5);
        assert_eq!(lr_decayed(&cfg, 200_000), 5e-5);
    }

    #[test]
    fn warm_up_ramps_the_first_updates_only() {
        let mut cfg = TrainConfig {
            lr: 1e-3,
            ..TrainConfig::default()
        };
        // No warm-up: every update at lr.
        assert_eq!(lr_at(&cfg, 0, 0), 1e-3);
        cfg.lr_warmup_updates = 4;
        let ramp: Vec<f32> = (0..6).map(|u| lr_at(&cfg, 0, u)).collect();
        assert_eq!(ramp, vec![2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3]);
        // With the agent frozen for 5 updates the ramp starts again when it thaws.
        cfg.freeze_agent_updates = 5;
        let ramp: Vec<f32> = (0..11).map(|u| lr_at(&cfg, 0, u)).collect();
        assert_eq!(
            ramp,
            vec![2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3]
        );
    }

    #[test]
    fn linear_then_flat() {
        let s = EpsilonSchedule {
            start: 1.0,
            end: 0.05,
            anneal_steps: 50_000,
        };
        assert_eq!(s.at(0), 1.0);
        assert!((s.at(25_000) - 0.525).abs() < 1e-6);
        assert_eq!(s.at(50_000), 0.05);
        assert_eq!(s.at(1_000_000), 0.05);
    }

    /// The transfer study's N = 32 arm as the pipeline built it: 15k env steps, ε over a
    /// quarter of them, learning after 32 episodes, a hard copy every 2,000 updates.
    fn short_transfer_run() -> TrainConfig {
        TrainConfig {
            n_uavs: 32,
            total_env_steps: 15_000,
            epsilon_anneal_steps: 3_750,
            learning_starts_episodes: 32,
            env_steps_per_update: 8,
            chunk_steps: 8,
            lr_warmup_updates: 1_000,
            target_update: TargetUpdate::Hard {
                every_updates: 2_000,
            },
            eval_every_steps: 1_500,
            ..TrainConfig::default()
        }
    }

    #[test]
    fn the_short_transfer_run_is_flagged_with_its_numbers() {
        let plan = SchedulePlan::of(&short_transfer_run());
        // 32 episodes of 1..=400 steps.
        assert_eq!(
            (plan.first_update_min_steps, plan.first_update_max_steps),
            (32, 12_800)
        );
        // (15,000 + 400 − 32) / 8.
        assert_eq!(plan.max_updates, Some(1_921));
        assert_eq!(plan.evaluations, 11);
        assert_eq!(plan.validation_episodes, 11 * 32);
        assert_eq!(
            plan.warnings(),
            vec![
                ScheduleWarning::EpsilonMayBeDoneBeforeLearning {
                    anneal_end_steps: 3_750,
                    first_update_max_steps: 12_800,
                },
                ScheduleWarning::TargetRarelyCopied {
                    every_updates: 2_000,
                    max_updates: 1_921,
                },
            ]
        );
        let msg = plan.warnings()[1].to_string();
        assert!(msg.contains("2000 updates") && msg.contains("1921") && msg.contains("0 copies"));
    }

    #[test]
    fn schedules_in_steps_and_soft_targets_clear_the_warnings() {
        let cfg = TrainConfig {
            learning_starts_steps: 2_000,
            epsilon_anneal_steps: 6_000,
            target_update: TargetUpdate::Polyak { tau: 0.005 },
            ..short_transfer_run()
        };
        let plan = SchedulePlan::of(&cfg);
        assert_eq!(plan.first_update_min_steps, 2_000);
        assert_eq!(plan.first_update_max_steps, 12_800);
        // The 32-episode condition still holds beside the step one, so the first update may
        // still come as late as 32 full episodes, after ε has ended.
        assert_eq!(
            plan.warnings(),
            vec![ScheduleWarning::EpsilonMayBeDoneBeforeLearning {
                anneal_end_steps: 6_000,
                first_update_max_steps: 12_800,
            }]
        );
        let cfg = TrainConfig {
            learning_starts_episodes: cfg.batch_episodes,
            ..cfg
        };
        let plan = SchedulePlan::of(&cfg);
        // 32 episodes (the batch) still bound it: 2,000 steps or 32 episodes, whichever is later.
        assert_eq!(plan.first_update_max_steps, 12_800);
        let cfg = TrainConfig {
            batch_episodes: 4,
            learning_starts_episodes: 4,
            ..cfg
        };
        let plan = SchedulePlan::of(&cfg);
        assert_eq!(plan.first_update_max_steps, 2_399);
        assert_eq!(plan.warnings(), vec![]);
    }

    #[test]
    fn runs_that_cannot_learn_or_never_unfreeze_are_flagged() {
        let cfg = TrainConfig {
            learning_starts_steps: 20_000,
            ..short_transfer_run()
        };
        let w = SchedulePlan::of(&cfg).warnings();
        assert!(w.contains(&ScheduleWarning::NoLearning {
            first_update_min_steps: 20_000,
            total_env_steps: 15_000,
        }));
        assert!(w.contains(&ScheduleWarning::EpsilonDoneBeforeLearning {
            anneal_end_steps: 3_750,
            first_update_min_steps: 20_000,
        }));
        let cfg = TrainConfig {
            freeze_agent_updates: 5_000,
            lr_warmup_updates: 4_000,
            eval_every_steps: 20_000,
            ..short_transfer_run()
        };
        let w = SchedulePlan::of(&cfg).warnings();
        assert!(w.contains(&ScheduleWarning::FrozenForWholeRun {
            freeze_agent_updates: 5_000,
            max_updates: 1_921,
        }));
        assert!(w.contains(&ScheduleWarning::WarmupLongerThanRun {
            warmup_updates: 4_000,
            max_updates: 1_921,
        }));
        assert!(w.contains(&ScheduleWarning::OnlyInitialEvaluation {
            eval_every_steps: 20_000,
            total_env_steps: 15_000,
        }));
    }

    #[test]
    fn the_shipped_teacher_configs_have_no_warning() {
        let text = include_str!("../../configs/teacher-4.toml");
        let cfg = TrainConfig::from_toml_str(text).unwrap();
        assert_eq!(SchedulePlan::of(&cfg).warnings(), vec![]);
        let text = include_str!("../../configs/teacher-mixed.toml");
        let mixed = TrainConfig::from_toml_str(text).unwrap();
        let plan = SchedulePlan::of(&mixed);
        assert_eq!(plan.warnings(), vec![]);
        // The same schedules as the 4-UAV teacher; only validation grows, once per size.
        let single = SchedulePlan::of(&cfg);
        assert_eq!(plan.max_updates, single.max_updates);
        assert_eq!(plan.validation_episodes, 3 * single.validation_episodes);
    }
}
