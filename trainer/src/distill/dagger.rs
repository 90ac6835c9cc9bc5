//! The DAgger rounds: at every round, fly the swarm at every N (round 0 the teacher alone,
//! then a β-mixture of teacher and student), label every decision with the teacher's
//! Q-values, add it to the dataset, and train the student for some epochs on everything kept
//! so far.

use anyhow::Context;

use super::collect::{collect, Behaviour, CollectPlan, CollectStats, Teacher};
use super::config::DistillConfig;
use super::dataset::Dataset;
use super::fit::eval_split;
use super::report::RoundRow;
use super::train::{held_out_stats, HeldOutStats, StudentTrainer};
use crate::env::{scenario_config, training_episode_seed};
use crate::logger::JsonlLog;
use crate::progress::Progress;
use crate::rng::{stream_rng, Stream};

/// What the rounds produced (the student itself stays in the trainer).
#[derive(Clone, Debug)]
pub struct DaggerOutcome {
    /// One row per round that trained at least one epoch.
    pub rounds: Vec<RoundRow>,
    /// Everything collected over all rounds.
    pub collected: CollectStats,
}

/// Runs `cfg.rounds` rounds with `trainer`'s student into `dataset`, logging every collection
/// and epoch; `progress` hears one stage, `dagger`, of a unit per collection and per epoch.
pub fn dagger_rounds(
    cfg: &DistillConfig,
    teacher: &mut Teacher,
    trainer: &mut StudentTrainer,
    dataset: &mut Dataset,
    log: &mut JsonlLog,
    progress: &dyn Progress,
) -> anyhow::Result<DaggerOutcome> {
    let scenario = scenario_config(cfg.scenario, cfg.max_episode_steps);
    let mut beta_rng = stream_rng(cfg.seed, Stream::Explore);
    progress.stage(
        "dagger",
        u64::from(cfg.rounds) * (cfg.uavs.len() as u64 + u64::from(cfg.epochs_per_round)),
    );
    // Training episodes are numbered across rounds and sizes, so no two see the same world.
    let mut episode_counter = 0u64;
    let mut collected = CollectStats::default();
    let mut rounds = Vec::new();
    for round in 0..cfg.rounds {
        // 1. Collect at every N. Round 0 is the teacher alone; β = beta_decay^round after.
        let beta = if round == 0 {
            1.0
        } else {
            cfg.beta_decay.powi(round as i32)
        };
        let behaviour = Behaviour {
            student: (round > 0).then_some(&trainer.net),
            beta,
        };
        let mut this_round = CollectStats::default();
        for &n in &cfg.uavs {
            progress.status(&format!("round {round}: collecting at N = {n}"));
            let plan = CollectPlan {
                scenario: &scenario,
                n_uavs: n,
                env_steps: cfg.steps_per_round,
            };
            let start = episode_counter;
            let s = collect(
                teacher,
                behaviour,
                plan,
                |k| training_episode_seed(cfg.seed, start + k),
                &mut beta_rng,
                dataset,
            )
            .with_context(|| format!("collecting at {n} UAVs"))?;
            episode_counter += s.episodes;
            this_round += s;
            progress.advance(1);
        }
        collected += this_round;
        let decisions = (this_round.teacher_actions + this_round.student_actions).max(1);
        let student_share = this_round.student_actions as f64 / decisions as f64;
        log.record(
            &[("kind", "collect"), ("loss", cfg.loss.name())],
            &[
                ("round", f64::from(round)),
                ("distill/beta", beta),
                ("distill/samples", this_round.samples as f64),
                ("distill/episodes", this_round.episodes as f64),
                ("distill/student_action_share", student_share),
                ("distill/dataset_size", dataset.train.len() as f64),
                ("distill/holdout_size", dataset.holdout.len() as f64),
                (
                    "distill/samples_seen",
                    (dataset.train.seen() + dataset.holdout.seen()) as f64,
                ),
            ],
        )?;

        // 2. Train on everything kept so far.
        let mut last = None;
        for epoch in 0..cfg.epochs_per_round {
            let e = trainer.epoch(dataset.train.items());
            let h = held_out_stats(&trainer.net, cfg.loss, cfg.tau, eval_split(dataset));
            log.record(
                &[("kind", "train"), ("loss", cfg.loss.name())],
                &[
                    ("round", f64::from(round)),
                    ("epoch", f64::from(epoch)),
                    ("updates", trainer.updates() as f64),
                    ("distill/loss", e.loss),
                    ("distill/grad_norm_max", f64::from(e.max_grad_norm)),
                    ("distill/holdout_loss", h.loss),
                    ("distill/agreement", h.agreement),
                ],
            )?;
            progress.status(&format!(
                "round {round} epoch {epoch}: loss {:.4}, agreement {:.3}",
                e.loss, h.agreement
            ));
            progress.advance(1);
            last = Some((e, h));
        }
        if let Some((e, h)) = last {
            rounds.push(RoundRow {
                round,
                beta,
                samples: this_round.samples,
                student_share,
                dataset_size: dataset.train.len(),
                loss: e.loss,
                agreement: h.agreement,
            });
        }
        log.flush()?;
    }
    let held_out: HeldOutStats =
        held_out_stats(&trainer.net, cfg.loss, cfg.tau, eval_split(dataset));
    log.record(
        &[("kind", "final"), ("loss", cfg.loss.name())],
        &[
            ("updates", trainer.updates() as f64),
            ("distill/agreement", held_out.agreement),
        ],
    )?;
    Ok(DaggerOutcome { rounds, collected })
}
