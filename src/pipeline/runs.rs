//! The pipeline's work as a small dependency graph of tasks, executed by `jobs` worker
//! threads. Every run is deterministic in its seed, so running two at once changes nothing
//! but the wall time. A run directory that already holds `model.dsr` is finished and is
//! skipped; one that holds only a checkpoint is resumed: an interrupted pipeline continues
//! where it stopped when started again with the same `--out`.

use std::path::PathBuf;
use std::sync::{Condvar, Mutex};
use std::time::Instant;

use anyhow::{anyhow, Context};
use dsrnet_trainer::config::TrainConfig;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, transfer, TrainOptions, CHECKPOINT_FILE, MODEL_FILE};

/// One training run of the pipeline.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// Display name, e.g. `transfer n16 seed1`.
    pub name: String,
    /// Its configuration.
    pub cfg: TrainConfig,
    /// Run directory.
    pub dir: PathBuf,
    /// Checkpoint this run starts from (`None`: from scratch).
    pub from: Option<PathBuf>,
}

/// A unit of pipeline work: runs after every task in `deps`; returns its wall time in
/// seconds, or `None` when it found its output already there.
pub struct Task<'a> {
    /// Display name.
    pub name: String,
    /// Indices of the tasks it needs first.
    pub deps: Vec<usize>,
    /// The work.
    pub run: Box<dyn Fn() -> anyhow::Result<Option<f64>> + Send + Sync + 'a>,
}

/// Wall time of each task, in seconds (`None` when it was already done).
pub type RunTimes = Vec<Option<f64>>;

/// Runs `tasks` (each after its dependencies; list order is the priority) on `jobs` threads.
pub fn run_all(tasks: &[Task<'_>], jobs: usize) -> anyhow::Result<RunTimes> {
    struct State {
        waiting: Vec<bool>, // not yet started
        done: Vec<bool>,
        times: RunTimes,
        error: Option<anyhow::Error>,
    }
    let state = Mutex::new(State {
        waiting: vec![true; tasks.len()],
        done: vec![false; tasks.len()],
        times: vec![None; tasks.len()],
        error: None,
    });
    let wake = Condvar::new();
    let start = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(|| loop {
                let picked = {
                    let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
                    loop {
                        if s.error.is_some() || s.waiting.iter().all(|w| !w) {
                            break None;
                        }
                        let ready = (0..tasks.len())
                            .find(|&i| s.waiting[i] && tasks[i].deps.iter().all(|&d| s.done[d]));
                        if let Some(i) = ready {
                            s.waiting[i] = false;
                            break Some(i);
                        }
                        s = wake.wait(s).unwrap_or_else(|p| p.into_inner());
                    }
                };
                let Some(i) = picked else {
                    wake.notify_all();
                    return;
                };
                let result = (tasks[i].run)();
                let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
                match result {
                    Ok(t) => {
                        s.done[i] = true;
                        s.times[i] = t;
                        eprintln!(
                            "[{:>6.0} s] {}: {}",
                            start.elapsed().as_secs_f64(),
                            tasks[i].name,
                            t.map_or("already done".into(), |t| format!("done in {t:.0} s"))
                        );
                    }
                    Err(e) => {
                        s.error = Some(e.context(format!("pipeline task `{}`", tasks[i].name)));
                    }
                }
                drop(s);
                wake.notify_all();
            });
        }
    });
    let s = state.into_inner().unwrap_or_else(|p| p.into_inner());
    match s.error {
        Some(e) => Err(e),
        None if s.done.iter().all(|&d| d) => Ok(s.times),
        None => Err(anyhow!("pipeline stopped with tasks left")),
    }
}

/// Runs (or resumes, or skips) one training run; its wall time when it ran.
pub fn run_training(spec: &RunSpec) -> anyhow::Result<Option<f64>> {
    if spec.dir.join(MODEL_FILE).exists() {
        return Ok(None);
    }
    let t0 = Instant::now();
    let resume = spec.dir.join(CHECKPOINT_FILE).exists();
    eprintln!(
        "{} {} ({} UAVs, {} env steps) in {}",
        if resume { "resuming" } else { "starting" },
        spec.name,
        spec.cfg.n_uavs,
        spec.cfg.total_env_steps,
        spec.dir.display()
    );
    let opts = TrainOptions {
        out_dir: spec.dir.clone(),
        resume,
    };
    // Several runs train at once: one bar each would garble the terminal.
    match (resume, &spec.from) {
        (false, Some(from)) => transfer(spec.cfg.clone(), from, &opts, None, &Silent),
        _ => train(spec.cfg.clone(), &opts, None, &Silent),
    }
    .with_context(|| format!("training in {}", spec.dir.display()))?;
    Ok(Some(t0.elapsed().as_secs_f64()))
}
