//! Fits on the final dataset — the final-fit candidates and the loss comparison's students —
//! and running several of them at once. Each fit owns its network, optimizer and shuffling
//! stream and only reads the dataset, so running them on parallel threads changes nothing
//! but the wall time: the same seeds give the same weights, byte for byte.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use super::config::FinalFit;
use super::dataset::{Dataset, Sample};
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
