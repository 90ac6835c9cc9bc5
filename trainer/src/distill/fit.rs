//! Fits on the final dataset — the final-fit candidates and the loss comparison's students —
//! and running several of them at once. Each fit owns its network, optimizer and shuffling
//! stream and only reads the dataset, so running them on parallel threads changes nothing
//! but the wall time: the same seeds give the same weights, byte for byte.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use super::config::{candidate_seed, DistillConfig, FinalFit, FitStart};
use super::dataset::{Dataset, Sample};
use super::loss::DistillLoss;
use super::train::{held_out_stats, HeldOutStats, StudentTrainer, TrainSettings};
use crate::logger::JsonlLog;
use crate::nn::DsrNet;
use crate::progress::Progress;
use crate::rng::{stream_rng, Stream};

/// A student trained from `start` with a fresh Adam state and the shuffling stream of
/// `seed` on the final dataset.
#[derive(Clone, Debug)]
pub struct Fit {
    /// Initial weights.
    pub start: DsrNet,
    /// Loss, batch, learning rate (the schedule's first value when there is one), clip.
    pub settings: TrainSettings,
    /// Seed of the shuffling stream.
    pub seed: u64,
    /// Passes over the training set.
    pub epochs: u32,
    /// The final fit's learning-rate schedule (`None`: constant `settings.lr`).
    pub schedule: Option<FinalFit>,
    /// Log record kind (`final_fit`, `compare`).
    pub kind: &'static str,
    /// Final-fit candidate index, logged with every record (`None` for the comparison).
    pub candidate: Option<u32>,
}

/// What a fit produced.
#[derive(Clone, Debug)]
pub struct FitOutput {
    /// The trained student.
    pub net: DsrNet,
    /// Its figures on the held-out split (the training set when nothing is held out).
    pub held_out: HeldOutStats,
}

impl Fit {
    /// Trains for `epochs` passes, logging each epoch; the net and its held-out figures.
    pub fn run(
        &self,
        dataset: &Dataset,
        log: &Mutex<&mut JsonlLog>,
        progress: &dyn Progress,
    ) -> anyhow::Result<FitOutput> {
        let loss = self.settings.loss;
        let tau = self.settings.tau;
        let mut t = StudentTrainer::new(
            self.start.clone(),
            self.settings,
            stream_rng(self.seed, Stream::Replay),
        );
        let label = match self.candidate {
            Some(k) => format!("{} #{k}", self.kind),
            None => self.kind.to_owned(),
        };
        for epoch in 0..self.epochs {
            if let Some(schedule) = &self.schedule {
                t.set_lr(schedule.lr_at_epoch(self.settings.lr, epoch));
            }
            let e = t.epoch(dataset.train.items());
            let h = held_out_stats(&t.net, loss, tau, eval_split(dataset));
            let mut values = vec![
                ("epoch", f64::from(epoch)),
                ("updates", t.updates() as f64),
                ("distill/loss", e.loss),
                ("distill/agreement", h.agreement),
            ];
            if let Some(k) = self.candidate {
                values.push(("candidate", f64::from(k)));
            }
            {
                let mut log = log.lock().unwrap_or_else(|p| p.into_inner());
                log.record(&[("kind", self.kind), ("loss", loss.name())], &values)?;
                if epoch + 1 == self.epochs {
                    log.flush()?;
                }
            }
            progress.status(&format!(
                "{label} {loss} epoch {epoch}: agreement {:.3}",
                h.agreement
            ));
            progress.advance(1);
        }
        let held_out = held_out_stats(&t.net, loss, tau, eval_split(dataset));
        Ok(FitOutput {
            net: t.net,
            held_out,
        })
    }
}

/// The fits a run makes on its final dataset: the final-fit candidates (from scratch, or more
/// epochs of the DAgger student), then the loss comparison's fresh students. A compared loss
/// whose run would be exactly the final fit's candidate 0 reuses it instead of training it
/// twice.
#[derive(Clone, Debug)]
pub struct FitPlan {
    /// Every fit to run, the candidates first.
    pub fits: Vec<Fit>,
    /// How many of `fits` are final-fit candidates.
    pub n_candidates: usize,
    /// Per compared loss, the index of its fit in `fits`.
    pub compare: Vec<(DistillLoss, usize)>,
}

/// What the fits produced, [`FitPlan`] order undone.
#[derive(Clone, Debug)]
pub struct FitResults {
    /// The final-fit candidates, candidate `k` at index `k`.
    pub candidates: Vec<FitOutput>,
    /// The loss comparison's students, in [`DistillLoss::ALL`] order.
    pub compare: Vec<(DistillLoss, FitOutput)>,
}

impl FitPlan {
    /// The fits of `cfg` (with the loss comparison when `compare_losses`): candidates start
    /// from `init` (the run's initial weights; candidate k > 0 from those of
    /// `candidate_seed(seed, k)`) or from `dagger` (the DAgger student), the comparison from
    /// `init`, each with `settings` but its own loss.
    pub fn new(
        cfg: &DistillConfig,
        compare_losses: bool,
        init: &DsrNet,
        dagger: &DsrNet,
        settings: TrainSettings,
    ) -> anyhow::Result<Self> {
        let mut fits = Vec::new();
        if let Some(ff) = &cfg.final_fit {
            for k in 0..ff.candidates {
                let seed = candidate_seed(cfg.seed, k);
                let start = match (ff.start, k) {
                    (FitStart::Fresh, 0) => init.clone(),
                    (FitStart::Fresh, _) => {
                        DsrNet::init(&cfg.student, &mut stream_rng(seed, Stream::Init))?
                    }
                    (FitStart::Dagger, _) => dagger.clone(),
                };
                fits.push(Fit {
                    start,
                    settings: TrainSettings {
                        loss: ff.loss,
                        weighting: ff.weighting,
                        ..settings
                    },
                    seed,
                    epochs: ff.epochs,
                    schedule: Some(*ff),
                    kind: "final_fit",
                    candidate: Some(k),
                });
            }
        }
        let n_candidates = fits.len();
        // As long as the DAgger student trained in all.
        let compare_epochs = cfg.rounds * cfg.epochs_per_round;
        let mut compare = Vec::new();
        if compare_losses {
            for loss in DistillLoss::ALL {
                let reused = cfg
                    .final_fit
                    .as_ref()
                    .is_some_and(|ff| ff.is_plain_fit(loss, compare_epochs));
                if reused {
                    compare.push((loss, 0));
                } else {
                    compare.push((loss, fits.len()));
                    fits.push(Fit {
                        start: init.clone(),
                        settings: TrainSettings { loss, ..settings },
                        seed: cfg.seed,
                        epochs: compare_epochs,
                        schedule: None,
                        kind: "compare",
                        candidate: None,
                    });
                }
            }
        }
        Ok(FitPlan {
            fits,
            n_candidates,
            compare,
        })
    }

    /// Runs every fit ([`run_fits`]) and sorts the outputs into candidates and comparison.
    pub fn run(
        &self,
        dataset: &Dataset,
        jobs: usize,
        log: &mut JsonlLog,
        progress: &dyn Progress,
    ) -> anyhow::Result<FitResults> {
        let outputs = run_fits(&self.fits, dataset, jobs, log, progress)?;
        let compare = self
            .compare
            .iter()
            .map(|&(loss, i)| (loss, outputs[i].clone()))
            .collect();
        let mut candidates = outputs;
        candidates.truncate(self.n_candidates);
        Ok(FitResults {
            candidates,
            compare,
        })
    }
}

/// Runs every fit on up to `jobs` threads (at least one); the outputs in `fits` order.
/// `progress` hears one stage, `fits`, in epochs.
pub fn run_fits(
    fits: &[Fit],
    dataset: &Dataset,
    jobs: usize,
    log: &mut JsonlLog,
    progress: &dyn Progress,
) -> anyhow::Result<Vec<FitOutput>> {
    progress.stage("fits", fits.iter().map(|f| u64::from(f.epochs)).sum());
    let log = Mutex::new(log);
    let next = AtomicUsize::new(0);
    let outputs: Mutex<Vec<Option<anyhow::Result<FitOutput>>>> =
        Mutex::new((0..fits.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, fits.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(fit) = fits.get(i) else { return };
                let out = fit.run(dataset, &log, progress);
                let failed = out.is_err();
                outputs.lock().unwrap_or_else(|p| p.into_inner())[i] = Some(out);
                if failed {
                    // Stop handing out work; the fits already running finish.
                    next.store(fits.len(), Ordering::Relaxed);
                    return;
                }
            });
        }
    });
    let outputs = outputs.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut done = Vec::with_capacity(fits.len());
    for (i, out) in outputs.into_iter().enumerate() {
        match out {
            Some(out) => done.push(out?),
            None => anyhow::bail!("fit {i} did not run (an earlier fit failed)"),
        }
    }
    Ok(done)
}

/// The held-out samples, or the training samples when nothing was held out (tiny runs).
pub fn eval_split(d: &Dataset) -> &[Sample] {
    if d.holdout.is_empty() {
        d.train.items()
    } else {
        d.holdout.items()
    }
}
