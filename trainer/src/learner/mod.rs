//! The learners: QMIX (agent network + N-invariant mixer, double-Q targets) and independent
//! Double DQN (the same agent network, no mixer).
//!
//! Both own online and target copies of their networks and one optimizer over every online
//! parameter (agent first, then mixer). An update is
//! [`Learner::update`]`(&episodes) -> UpdateStats`; the maths of each lives in its own file.

mod batch;
mod iddqn;
mod nstep;
mod qmix;

pub use batch::EpisodeBatch;
pub use qmix::{qmix_td_loss, TdLoss};

use rand::Rng;

use crate::config::{LearnerKind, TargetUpdate, TrainConfig};
use crate::nn::{DsrCache, DsrNet, DsrScratch, Mixer, MixerConfig, ParamError, ParametersExt};
use crate::optim::{clip_grad_norm, Optimizer};
use crate::replay::Episode;

/// Figures of one update (logged as `loss/td`, `train/grad_norm`, `train/q_taken`,
/// `train/target`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct UpdateStats {
    /// The loss minimised: mean squared TD error, plus `agent_td_weight` times
    /// [`UpdateStats::loss_agent_td`] when that term is on.
    pub loss_td: f32,
    /// Mean squared per-agent TD error (0 unless `agent_td_weight > 0`).
    pub loss_agent_td: f32,
    /// Global gradient norm before clipping.
    pub grad_norm: f32,
    /// Mean Q of the taken actions (Q_tot for QMIX).
    pub q_taken_mean: f32,
    /// Mean TD target.
    pub target_mean: f32,
}

/// The mixer's config in the nn module's terms.
pub fn mixer_net_config(cfg: &TrainConfig) -> MixerConfig {
    MixerConfig {
        d_state: dsrnet_sim::GLOBAL_STATE_DIM,
        d_embed: cfg.mixer.d_embed,
        d_mix: cfg.mixer.d_mix,
        pooling: cfg.mixer.pooling,
    }
}

/// The agent network's forward caches and backward buffers, owned by the learner and reused
/// by every update: they grow to the largest batch once (a few hundred MB for the teacher's
/// batches) instead of being allocated, page-faulted and zeroed again each update.
#[derive(Clone, Debug, Default)]
pub struct AgentBuffers {
    /// The online forward of the trained rows, kept for backward.
    pub online: DsrCache,
    /// The online forward of the bootstrap rows (each chunk's last frame; Q-values only).
    pub boot: DsrCache,
    /// The target forward (Q-values only).
    pub target: DsrCache,
    /// Backward's buffers.
    pub scratch: DsrScratch,
}

/// Online and target networks with their optimizer.
#[derive(Clone, Debug)]
pub struct Learner {
    /// QMIX or IDDQN.
    pub kind: LearnerKind,
    /// Online agent network (what acts).
    pub agent: DsrNet,
    /// Target agent network.
    pub target_agent: DsrNet,
    /// Online and target mixer (QMIX only).
    pub mixer: Option<(Mixer, Mixer)>,
    /// Optimizer over `[agent ; mixer]`.
    pub optimizer: Optimizer,
    /// Updates done.
    pub n_updates: u64,
    gamma: f32,
    n_step: usize,
    grad_clip_norm: f32,
    target_update: TargetUpdate,
    freeze_agent_updates: u64,
    buffers: AgentBuffers,
    agent_td_weight: f32,
    anchor: Option<Anchor>,
}

/// The L2 pull toward the agent's weights at the run's start (`TrainConfig::anchor_l2`).
#[derive(Clone, Debug, PartialEq)]
struct Anchor {
    /// Flat agent weights θ_start, in [`crate::nn::Parameters`] visiting order.
    weights: Vec<f32>,
    /// λ at update 0.
    l2: f32,
    /// Updates over which λ falls to 0 (0: constant).
    decay_updates: u64,
}

impl Anchor {
    /// λ for update number `updates` (0-based).
    fn weight_at(&self, updates: u64) -> f32 {
        match self.decay_updates {
            0 => self.l2,
            n if updates >= n => 0.0,
            n => (f64::from(self.l2) * (1.0 - updates as f64 / n as f64)) as f32,
        }
    }
}

impl Learner {
    /// Freshly initialised networks (targets equal to the online ones) for `cfg`.
    pub fn init<R: Rng>(cfg: &TrainConfig, rng: &mut R) -> anyhow::Result<Self> {
        let agent = DsrNet::init(&cfg.agent, rng)?;
        let mixer = match cfg.learner {
            LearnerKind::Qmix => {
                let m = Mixer::init(&mixer_net_config(cfg), rng)?;
                Some((m.clone(), m))
            }
            LearnerKind::Iddqn => None,
        };
        let n_params = agent.n_params() + mixer.as_ref().map_or(0, |(m, _)| m.n_params());
        Ok(Learner {
            kind: cfg.learner,
            target_agent: agent.clone(),
            agent,
            mixer,
            optimizer: Optimizer::new(cfg.optimizer, cfg.lr, n_params),
            n_updates: 0,
            gamma: cfg.gamma,
            n_step: cfg.n_step,
            grad_clip_norm: cfg.grad_clip_norm,
            target_update: cfg.target_update,
            freeze_agent_updates: cfg.freeze_agent_updates,
            buffers: AgentBuffers::default(),
            agent_td_weight: cfg.agent_td_weight,
            anchor: None,
        }
        .with_anchor_from(cfg))
    }

    /// Sets the anchor to the agent's current weights when `cfg` asks for one.
    fn with_anchor_from(mut self, cfg: &TrainConfig) -> Self {
        self.anchor = (cfg.anchor_l2 > 0.0).then(|| Anchor {
            weights: self.agent.flatten(),
            l2: cfg.anchor_l2,
            decay_updates: cfg.anchor_decay_updates,
        });
        self
    }

    /// Makes the agent's current weights the anchor (call after loading transferred
    /// weights: the run's start is the policy it transfers). No-op without an anchor.
    pub fn anchor_to_current(&mut self) {
        let weights = self.agent.flatten();
        if let Some(a) = &mut self.anchor {
            a.weights = weights;
        }
    }

    /// The anchor's weights θ_start, if the run has an anchor (stored in checkpoints).
    pub fn anchor_weights(&self) -> Option<&[f32]> {
        self.anchor.as_ref().map(|a| a.weights.as_slice())
    }

    /// Restores θ_start from a checkpoint. Fails when the run has an anchor and `weights`
    /// is missing or does not fit the agent network, or when it has none and weights are
    /// given.
    pub fn restore_anchor(&mut self, weights: Option<&[f32]>) -> Result<(), ParamError> {
        match (&mut self.anchor, weights) {
            (None, None) => Ok(()),
            (Some(a), Some(w)) if w.len() == a.weights.len() => {
                a.weights.copy_from_slice(w);
                Ok(())
            }
            (Some(a), w) => Err(ParamError::LengthMismatch {
                expected: a.weights.len(),
                found: w.map_or(0, <[f32]>::len),
            }),
            (None, Some(w)) => Err(ParamError::LengthMismatch {
                expected: 0,
                found: w.len(),
            }),
        }
    }

    /// Trainable parameters (agent + mixer).
    pub fn n_params(&self) -> usize {
        self.agent.n_params() + self.mixer.as_ref().map_or(0, |(m, _)| m.n_params())
    }

    /// Sets the learning rate of the following updates.
    pub fn set_lr(&mut self, lr: f32) {
        self.optimizer.set_lr(lr);
    }

    /// One learner update on a batch of episodes.
    pub fn update(&mut self, episodes: Vec<&Episode>) -> UpdateStats {
        // 1. Lay the batch out as rows of alive (episode, frame, agent).
        let batch = EpisodeBatch::new(episodes, self.n_step);
        // 2–7. Loss and gradients (see qmix.rs / iddqn.rs).
        let mut agent_grads = self.agent.zeros_like();
        let (loss, mixer_grads) = match &self.mixer {
            Some((mixer, target_mixer)) => {
                let mut mg = mixer.zeros_like();
                let l = qmix::loss_and_grads(
                    &batch,
                    (&self.agent, &self.target_agent),
                    (mixer, target_mixer),
                    self.gamma,
                    self.agent_td_weight,
                    (&mut agent_grads, &mut mg),
                    &mut self.buffers,
                );
                (l, Some(mg))
            }
            None => (
                iddqn::loss_and_grads(
                    &batch,
                    (&self.agent, &self.target_agent),
                    self.gamma,
                    &mut agent_grads,
                    &mut self.buffers,
                ),
                None,
            ),
        };
        // 8. While the agent is frozen its gradient is dropped (the mixer then gets the whole
        //    clip budget, and a zero gradient leaves the agent's weights unchanged). Then clip
        //    the global norm over agent and mixer together and take one optimizer step.
        if self.n_updates < self.freeze_agent_updates {
            agent_grads = self.agent.zeros_like();
        }
        let mut grads = agent_grads.flatten();
        if let Some(mg) = &mixer_grads {
            grads.extend(mg.flatten());
        }
        let grad_norm = clip_grad_norm(&mut grads, self.grad_clip_norm);
        // The anchor's pull is added after clipping: its size is set by λ alone, not by how
        // large this batch's TD gradient happened to be.
        if let Some(a) = &self.anchor {
            let lambda = a.weight_at(self.n_updates);
            if lambda > 0.0 {
                let theta = self.agent.flatten();
                for ((g, w), w0) in grads.iter_mut().zip(&theta).zip(&a.weights) {
                    *g += lambda * (w - w0);
                }
            }
        }
        // A non-finite gradient would poison every weight through the optimizer state: skip it.
        if grad_norm.is_finite() {
            self.apply_step(&grads);
        }
        self.n_updates += 1;
        // 9. Target sync: hard copy every `every_updates`, or Polyak after every update.
        self.sync_targets();
        UpdateStats {
            loss_td: loss.loss as f32,
            loss_agent_td: loss.loss_agent_td as f32,
            grad_norm,
            q_taken_mean: loss.q_taken_mean,
            target_mean: loss.target_mean,
        }
    }

    fn apply_step(&mut self, grads: &[f32]) {
        let mut params = self.agent.flatten();
        let n_agent = params.len();
        if let Some((m, _)) = &self.mixer {
            params.extend(m.flatten());
        }
        self.optimizer.step(&mut params, grads);
        // Lengths come from the same networks, so these cannot fail.
        let _ = self.agent.unflatten(&params[..n_agent]);
        if let Some((m, _)) = &mut self.mixer {
            let _ = m.unflatten(&params[n_agent..]);
        }
    }

    fn sync_targets(&mut self) {
        let (hard, tau) = match self.target_update {
            TargetUpdate::Hard { every_updates } => (self.n_updates % every_updates == 0, 1.0),
            TargetUpdate::Polyak { tau } => (false, tau),
        };
        let polyak = matches!(self.target_update, TargetUpdate::Polyak { .. });
        if hard {
            let _ = self.target_agent.copy_from(&self.agent);
            if let Some((m, t)) = &mut self.mixer {
                let _ = t.copy_from(m);
            }
        } else if polyak {
            let _ = self.target_agent.polyak(&self.agent, tau);
            if let Some((m, t)) = &mut self.mixer {
                let _ = t.polyak(m, tau);
            }
        }
    }

    /// Overwrites all weights from flat vectors (checkpoint restore).
    pub fn load_weights(
        &mut self,
        agent: (&[f32], &[f32]),
        mixer: (&[f32], &[f32]),
    ) -> Result<(), ParamError> {
        self.agent.unflatten(agent.0)?;
        self.target_agent.unflatten(agent.1)?;
        match &mut self.mixer {
            Some((m, t)) => {
                m.unflatten(mixer.0)?;
                t.unflatten(mixer.1)?;
            }
            None if !mixer.0.is_empty() || !mixer.1.is_empty() => {
                return Err(ParamError::LengthMismatch {
                    expected: 0,
                    found: mixer.0.len(),
                })
            }
            None => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Anchor;

    #[test]
    fn the_anchor_weight_decays_linearly_to_zero_or_stays() {
        let mut a = Anchor {
            weights: vec![],
            l2: 2.0,
            decay_updates: 4,
        };
        let w: Vec<f32> = (0..6).map(|u| a.weight_at(u)).collect();
        assert_eq!(w, vec![2.0, 1.5, 1.0, 0.5, 0.0, 0.0]);
        a.decay_updates = 0;
        assert_eq!(a.weight_at(1_000_000), 2.0);
    }
}
