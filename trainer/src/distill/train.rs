//! Training the student: minibatch Adam on a distillation loss over the dataset, with
//! seeded shuffling and global-norm gradient clipping, and the held-out figures (loss,
//! action agreement with the teacher).

use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::dataset::Sample;
use super::loss::{
    batch_loss_and_grad, weighted_batch_loss_and_grad, DistillLoss, SampleWeighting,
};
use crate::controller::argmax;
use crate::nn::{AgentBatch, DsrCache, DsrNet, DsrScratch, ParametersExt};
use crate::optim::{clip_grad_norm, Adam, AdamConfig};

/// Optimisation settings of [`StudentTrainer`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrainSettings {
    /// The loss.
    pub loss: DistillLoss,
    /// KL temperature of the teacher.
    pub tau: f32,
    /// Minibatch size in samples.
    pub batch_size: usize,
    /// Adam learning rate.
    pub lr: f32,
    /// Global gradient-norm clip.
    pub grad_clip_norm: f32,
    /// How a batch's samples are weighted in its loss.
    pub weighting: SampleWeighting,
}

/// One minibatch update's figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Mean loss of the batch before the update.
    pub loss: f64,
    /// Global gradient norm before clipping.
    pub grad_norm: f32,
    /// False when the gradient was not finite and the update was skipped.
    pub applied: bool,
}

/// One pass over the training set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpochStats {
    /// Sample-weighted mean of the batch losses.
    pub loss: f64,
    /// Updates taken.
    pub updates: u64,
    /// Largest gradient norm seen.
    pub max_grad_norm: f32,
}

/// Loss and agreement of a network on a set of samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeldOutStats {
    /// Mean loss.
    pub loss: f64,
    /// Share of samples where the student's greedy action is the teacher's.
    pub agreement: f64,
    /// Samples evaluated.
    pub samples: usize,
    /// (swarm size, agreement, samples) per swarm size, ascending.
    pub per_n: Vec<(usize, f64, usize)>,
}

/// The student, its gradient buffer and its optimizer.
#[derive(Debug)]
pub struct StudentTrainer {
    /// The student being trained.
    pub net: DsrNet,
    grads: DsrNet,
    opt: Adam,
    settings: TrainSettings,
    rng: ChaCha8Rng,
    // The student's forward cache and backward buffers, kept across steps.
    cache: DsrCache,
    scratch: DsrScratch,
    batch: AgentBatch,
    q_t: Vec<f32>,
    dq: Vec<f32>,
    weights: Vec<f32>,
    updates: u64,
}

impl StudentTrainer {
    /// Trains `net` with `settings`; `rng` shuffles the minibatches.
    pub fn new(net: DsrNet, settings: TrainSettings, rng: ChaCha8Rng) -> Self {
        let opt = Adam::new(
            AdamConfig {
                lr: settings.lr,
                ..AdamConfig::default()
            },
            net.n_params(),
        );
        StudentTrainer {
            grads: net.zeros_like(),
            net,
            opt,
            settings,
            rng,
            cache: DsrCache::new(),
            scratch: DsrScratch::default(),
            batch: AgentBatch::default(),
            q_t: Vec::new(),
            dq: Vec::new(),
            weights: Vec::new(),
            updates: 0,
        }
    }

    /// Sets Adam's learning rate for the following updates (a schedule's current value).
    pub fn set_lr(&mut self, lr: f32) {
        self.opt.config.lr = lr;
    }

    /// Updates taken so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The loss and its gradient ∂(mean loss)/∂θ of `samples` into the gradient buffer
    /// (overwritten); returns the loss. [`StudentTrainer::step`] uses it; public so the
    /// gradient can be checked against finite differences.
    pub fn loss_and_grad(&mut self, samples: &[&Sample]) -> f64 {
        // 1. One batched forward of the student.
        let k_pad = samples
            .iter()
            .map(|s| s.features.n_entities)
            .max()
            .unwrap_or(0);
        self.batch.clear(k_pad);
        self.q_t.clear();
        for s in samples {
            // k_pad is the batch's maximum, so push cannot fail.
            let _ = self.batch.push(&s.features);
            self.q_t.extend_from_slice(s.teacher_q());
        }
        let q_s = self.net.forward_uncopied_into(&self.batch, &mut self.cache);
        // 2. The loss and ∂L/∂q_S, then back through the network.
        self.dq.resize(q_s.len(), 0.0);
        let loss = weighted_batch_loss_and_grad(
            self.settings.loss,
            self.settings.tau,
            self.settings.weighting,
            (self.net.n_actions(), q_s, &self.q_t),
            &mut self.dq,
            &mut self.weights,
        );
        self.grads.fill(0.0);
        self.net.backward_given_input_into(
            &self.batch,
            &self.cache,
            &self.dq,
            &mut self.grads,
            &mut self.scratch,
        );
        loss
    }

    /// The gradient buffer of the last [`StudentTrainer::loss_and_grad`].
    pub fn grads(&self) -> &DsrNet {
        &self.grads
    }

    /// One Adam update on `samples`.
    pub fn step(&mut self, samples: &[&Sample]) -> StepStats {
        let loss = self.loss_and_grad(samples);
        // 3. Clip the global norm; a non-finite gradient would poison Adam's moments, so skip.
        let mut g = self.grads.flatten();
        let grad_norm = clip_grad_norm(&mut g, self.settings.grad_clip_norm);
        if !grad_norm.is_finite() {
            return StepStats {
                loss,
                grad_norm,
                applied: false,
            };
        }
        let mut p = self.net.flatten();
        self.opt.step(&mut p, &g);
        // Same network, same length: cannot fail.
        let _ = self.net.unflatten(&p);
        self.updates += 1;
        StepStats {
            loss,
            grad_norm,
            applied: true,
        }
    }

    /// One pass over `data` in a freshly shuffled order, in minibatches.
    pub fn epoch(&mut self, data: &[Sample]) -> EpochStats {
        let mut order: Vec<usize> = (0..data.len()).collect();
        order.shuffle(&mut self.rng);
        let (mut weighted, mut n, mut updates, mut max_norm) = (0.0, 0usize, 0u64, 0.0f32);
        let mut mb: Vec<&Sample> = Vec::with_capacity(self.settings.batch_size);
        for chunk in order.chunks(self.settings.batch_size) {
            mb.clear();
            mb.extend(chunk.iter().map(|&i| &data[i]));
            let s = self.step(&mb);
            weighted += s.loss * chunk.len() as f64;
            n += chunk.len();
            updates += u64::from(s.applied);
            max_norm = max_norm.max(s.grad_norm);
        }
        EpochStats {
            loss: if n > 0 { weighted / n as f64 } else { 0.0 },
            updates,
            max_grad_norm: max_norm,
        }
    }
}

/// Mean `loss` and teacher agreement of `net` on `data` (no gradient).
pub fn held_out_stats(net: &DsrNet, loss: DistillLoss, tau: f32, data: &[Sample]) -> HeldOutStats {
    const CHUNK: usize = 1024;
    let mut cache = DsrCache::new();
    let mut batch = AgentBatch::default();
    let (mut total, mut agree) = (0.0, 0usize);
    let mut per_n: std::collections::BTreeMap<usize, (usize, usize)> = Default::default();
    let (mut q_t, mut dq) = (Vec::new(), Vec::new());
    for chunk in data.chunks(CHUNK) {
        let feats: Vec<_> = chunk.iter().map(|s| s.features.clone()).collect();
        batch.refill(&feats);
        let q_s = net.q_values_into(&batch, &mut cache);
        q_t.clear();
        chunk
            .iter()
            .for_each(|s| q_t.extend_from_slice(s.teacher_q()));
        dq.resize(q_s.len(), 0.0);
        let n_actions = net.n_actions();
        total += batch_loss_and_grad(loss, tau, n_actions, q_s, &q_t, &mut dq) * chunk.len() as f64;
        for (s, row) in chunk.iter().zip(q_s.chunks_exact(n_actions)) {
            let hit = argmax(row) == argmax(s.teacher_q());
            agree += usize::from(hit);
            let e = per_n.entry(usize::from(s.n_uavs)).or_default();
            e.0 += usize::from(hit);
            e.1 += 1;
        }
    }
    let n = data.len();
    HeldOutStats {
        loss: if n > 0 { total / n as f64 } else { 0.0 },
        agreement: if n > 0 { agree as f64 / n as f64 } else { 0.0 },
        samples: n,
        per_n: per_n
            .into_iter()
            .map(|(k, (a, c))| (k, a as f64 / c as f64, c))
            .collect(),
    }
}
