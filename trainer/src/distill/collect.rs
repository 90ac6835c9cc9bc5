//! Data collection: fly the swarm in the sim and label every flying UAV's features with the
//! teacher's Q-values, DAgger-style.
//!
//! The teacher is a `.dsr` file run by the real runtime ([`Teacher`]), so anything exported
//! (from this trainer or elsewhere) can be distilled, and its labels are exactly what it
//! would fly. In round 0 the teacher flies every UAV. In round r ≥ 1 each flying UAV's action
//! at each step is the teacher's with probability β = `beta_decay^r` and the current
//! student's otherwise (the β-mixture of DAgger), while the label is always the teacher's:
//! the student learns what the teacher would do in the states the student itself reaches.
//!
//! Episodes use training seeds only ([`crate::env::training_episode_seed`], ≥ 1,000,000),
//! never the evaluation seeds 0..E.

use dsrnet_runtime::{featurize, Action, Features, LoadError, Model, Scratch, MAX_ACTIONS};
use dsrnet_sim::{Env, ScenarioConfig, SimError};
use rand::Rng;

use super::dataset::{Dataset, Sample};
use crate::controller::argmax;
use crate::nn::{AgentBatch, DsrNet};

/// A teacher policy: a validated `.dsr` model and its runtime scratch.
pub struct Teacher {
    model: Model<'static>,
    // Boxed: the scratch holds the runtime's fixed-capacity buffers (~23 KiB).
    scratch: Box<Scratch>,
}

impl core::fmt::Debug for Teacher {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Teacher")
            .field("params", &self.model.param_count())
            .finish()
    }
}

impl Teacher {
    /// Validates and loads `.dsr` bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, LoadError> {
        Ok(Teacher {
            model: Model::from_bytes_owned(bytes)?,
            scratch: Box::new(Scratch::new()),
        })
    }

    /// The loaded model.
    pub fn model(&self) -> &Model<'static> {
        &self.model
    }

    /// The teacher's Q-values on featurized input (the runtime's forward pass): the first
    /// `model().action_set().len()` entries, the rest zero.
    pub fn q_values(&mut self, features: &Features) -> [f32; MAX_ACTIONS] {
        self.model.q_values(features, &mut self.scratch)
    }
}

/// What one call of [`collect`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CollectStats {
    /// Episodes started (the last one may be cut at the step budget).
    pub episodes: u64,
    /// Env steps taken.
    pub env_steps: u64,
    /// Samples offered to the dataset.
    pub samples: u64,
    /// Decisions taken by the teacher.
    pub teacher_actions: u64,
    /// Decisions taken by the student.
    pub student_actions: u64,
    /// UAV steps skipped because the featurizer rejected the observation or the teacher's
    /// output was not finite (the UAV hovers, as the runtime would).
    pub skipped: u64,
}

impl core::ops::AddAssign for CollectStats {
    fn add_assign(&mut self, o: Self) {
        self.episodes += o.episodes;
        self.env_steps += o.env_steps;
        self.samples += o.samples;
        self.teacher_actions += o.teacher_actions;
        self.student_actions += o.student_actions;
        self.skipped += o.skipped;
    }
}

/// Who flies while collecting.
#[derive(Clone, Copy, Debug)]
pub struct Behaviour<'a> {
    /// The student, or `None` for pure teacher rollouts.
    pub student: Option<&'a DsrNet>,
    /// Probability that the teacher (rather than the student) picks a UAV's action.
    pub beta: f64,
}

/// Where and how much to collect.
#[derive(Clone, Copy, Debug)]
pub struct CollectPlan<'a> {
    /// The world.
    pub scenario: &'a ScenarioConfig,
    /// Swarm size.
    pub n_uavs: usize,
    /// Env steps to take (episodes are cut at this budget).
    pub env_steps: u64,
}

/// Collects `plan.env_steps` env steps at `plan.n_uavs` UAVs into `dataset`. Episode `k` of
/// this call uses seed `seed_of(k)`, which must be a training seed (≥ 1,000,000).
pub fn collect<R: Rng>(
    teacher: &mut Teacher,
    behaviour: Behaviour<'_>,
    plan: CollectPlan<'_>,
    mut seed_of: impl FnMut(u64) -> u64,
    rng: &mut R,
    dataset: &mut Dataset,
) -> Result<CollectStats, SimError> {
    let CollectPlan {
        scenario,
        n_uavs,
        env_steps,
    } = plan;
    let mut env = Env::new(scenario.clone(), n_uavs)?;
    let mut stats = CollectStats::default();
    let mut features = Features::default();
    let mut actions = vec![Action::Hover; n_uavs];
    // Per step: the flying UAVs with usable features, their features and teacher labels.
    let mut rows: Vec<usize> = Vec::new();
    let mut step_feats: Vec<Features> = Vec::new();
    let mut step_q: Vec<[f32; MAX_ACTIONS]> = Vec::new();
    // The teacher's actions; the student's are the same set (`DistillConfig::check_teacher`).
    let set = teacher.model().action_set();
    let n_actions = set.len();
    let mut batch = AgentBatch::default();
    let n_u16 = u16::try_from(n_uavs).unwrap_or(u16::MAX);
    while stats.env_steps < env_steps {
        let seed = seed_of(stats.episodes);
        debug_assert!(seed >= 1_000_000, "collection must use training seeds");
        env.reset(seed);
        stats.episodes += 1;
        let mut episode = Vec::new();
        while !env.is_done() && stats.env_steps < env_steps {
            rows.clear();
            step_feats.clear();
            step_q.clear();
            actions.fill(Action::Hover);
            // 1. Featurize every flying UAV and label it with the teacher.
            for i in 0..n_uavs {
                if !env.alive()[i] {
                    continue;
                }
                if featurize(&env.observation(i), &mut features).is_err() {
                    stats.skipped += 1;
                    continue;
                }
                let q = teacher.q_values(&features);
                if !q[..n_actions].iter().all(|v| v.is_finite()) {
                    stats.skipped += 1;
                    continue;
                }
                rows.push(i);
                step_feats.push(features.clone());
                step_q.push(q);
            }
            // 2. The student's greedy actions, only when it may fly this round.
            let q_student = match behaviour.student {
                Some(net) if behaviour.beta < 1.0 && !rows.is_empty() => {
                    batch.refill(&step_feats);
                    Some(net.q_values(&batch))
                }
                _ => None,
            };
            // 3. β-mixture per UAV decision; the label stays the teacher's either way.
            for (r, &i) in rows.iter().enumerate() {
                let teacher_acts = match &q_student {
                    None => true,
                    Some(_) => rng.random::<f64>() < behaviour.beta,
                };
                let a = if teacher_acts {
                    stats.teacher_actions += 1;
                    argmax(&step_q[r][..n_actions])
                } else {
                    stats.student_actions += 1;
                    let qs = q_student.as_deref().unwrap_or(&[]);
                    argmax(&qs[r * n_actions..(r + 1) * n_actions])
                };
                actions[i] = set.action(a).unwrap_or(Action::Hover);
            }
            stats.samples += rows.len() as u64;
            for (f, q) in step_feats.drain(..).zip(step_q.drain(..)) {
                episode.push(Sample {
                    features: f,
                    q_teacher: q,
                    action_set: set,
                    n_uavs: n_u16,
                });
            }
            // 4. Advance the world (UAVs not flying ignore their action).
            env.step(&actions);
            stats.env_steps += 1;
        }
        dataset.add_episode(episode);
    }
    Ok(stats)
}
