//! The training loop: collect an episode, store it, update, evaluate, checkpoint, repeat.
//!
//! A run lives in one directory: `config.toml`, `metrics.jsonl`, `train.csv`, `eval.csv`,
//! `checkpoint.bin` (latest; rewritten atomically), `model.dsr` (exported at the end) and
//! `best.dsr` + `best.json` + `best.bin` (the snapshot with the best validation success so
//! far, as a model, a record and a replay-free checkpoint).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use rand_chacha::ChaCha8Rng;

use crate::best::{BestSnapshot, BEST_CHECKPOINT_FILE};
use crate::checkpoint::{Checkpoint, Counters, NetWeights, ReplayRef, StoredReplay};
use crate::config::TrainConfig;
use crate::env::training_episode_seed;
use crate::eval::Validation;
use crate::learner::{Learner, UpdateStats};
use crate::logger::{MetricsLog, RecordKind};
use crate::nn::ParametersExt;
use crate::optim::Optimizer;
use crate::phases::{timed, PhaseTimes};
use crate::progress::Progress;
use crate::replay::ReplayBuffer;
use crate::rng::{stream_rng, RngState, Stream};
use crate::runner::Runners;
use crate::schedule::EpsilonSchedule;
use crate::swarm::SwarmSizes;

/// File name of the latest checkpoint in a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// File name of the exported model in a run directory.
pub const MODEL_FILE: &str = "model.dsr";

/// How to run (not hyperparameters: those are in [`TrainConfig`]).
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Run directory.
    pub out_dir: PathBuf,
    /// Continue from `out_dir/checkpoint.bin` instead of starting fresh.
    pub resume: bool,
}

/// Everything that changes while training; exactly what a checkpoint stores.
#[derive(Debug)]
pub struct TrainState {
    /// The configuration.
    pub cfg: TrainConfig,
    /// Networks and optimizer.
    pub learner: Learner,
    /// Episode replay.
    pub replay: ReplayBuffer,
    /// ε-greedy exploration stream.
    pub explore_rng: ChaCha8Rng,
    /// Replay-sampling stream.
    pub replay_rng: ChaCha8Rng,
    /// Progress.
    pub counters: Counters,
}

impl TrainState {
    /// A fresh run.
    pub fn new(cfg: TrainConfig) -> anyhow::Result<Self> {
        cfg.validate()?;
        let learner = Learner::init(&cfg, &mut stream_rng(cfg.seed, Stream::Init))?;
        Ok(TrainState {
            replay: ReplayBuffer::new(cfg.replay_capacity_episodes),
            explore_rng: stream_rng(cfg.seed, Stream::Explore),
            replay_rng: stream_rng(cfg.seed, Stream::Replay),
            counters: Counters {
                next_eval_at: 0,
                next_checkpoint_at: cfg.checkpoint_every_steps,
                ..Counters::default()
            },
            learner,
            cfg,
        })
    }

    /// The checkpoint of this state.
    pub fn to_checkpoint(&self) -> Checkpoint {
        self.checkpoint_with(self.cfg.checkpoint_replay)
    }

    /// The checkpoint of this state, with or without the replay buffer.
    pub fn checkpoint_with(&self, replay: bool) -> Checkpoint {
        let l = &self.learner;
        let mixer = match &l.mixer {
            Some((m, t)) => NetWeights {
                online: m.flatten(),
                target: t.flatten(),
            },
            None => NetWeights::default(),
        };
        Checkpoint {
            config_toml: self.cfg.to_toml_string(),
            counters: self.counters,
            agent: NetWeights {
                online: l.agent.flatten(),
                target: l.target_agent.flatten(),
            },
            mixer,
            optimizer: l.optimizer.state(),
            rngs: vec![
                ("explore".into(), RngState::capture(&self.explore_rng)),
                ("replay".into(), RngState::capture(&self.replay_rng)),
            ],
            replay: replay.then(|| StoredReplay {
                capacity: self.replay.capacity(),
                episodes: self.replay.iter().cloned().collect(),
            }),
            anchor: l.anchor_weights().map(<[f32]>::to_vec),
        }
    }

    /// Rebuilds a state from a checkpoint. `total_env_steps` may differ from the stored
    /// config (extending a run); every other field is taken from the checkpoint.
    pub fn from_checkpoint(ck: &Checkpoint, total_env_steps: Option<u64>) -> anyhow::Result<Self> {
        let mut cfg =
            TrainConfig::from_toml_str(&ck.config_toml).context("config stored in checkpoint")?;
        if let Some(n) = total_env_steps {
            cfg.total_env_steps = n;
        }
        // Network shapes come from the config; the weights must fit them.
        let mut learner = Learner::init(&cfg, &mut stream_rng(cfg.seed, Stream::Init))?;
        learner
            .load_weights(
                (&ck.agent.online, &ck.agent.target),
                (&ck.mixer.online, &ck.mixer.target),
            )
            .context("checkpoint weights do not fit the stored config")?;
        learner.optimizer = Optimizer::from_state(&ck.optimizer, learner.n_params())
            .context("checkpoint optimizer state does not fit the networks")?;
        learner.n_updates = ck.counters.updates;
        learner
            .restore_anchor(ck.anchor.as_deref())
            .context("checkpoint anchor weights do not fit the stored config")?;
        let mut replay = ReplayBuffer::new(cfg.replay_capacity_episodes);
        if let Some(r) = &ck.replay {
            // The learner indexes Q rows with the stored actions: one past the config's set
            // would read the next agent's row.
            let n_actions = cfg.agent.action_set.len();
            for ep in &r.episodes {
                if let Some(&a) = ep.actions.iter().find(|&&a| usize::from(a) >= n_actions) {
                    anyhow::bail!(
                        "checkpoint replay holds action {a}, outside action set {} (0..{n_actions})",
                        cfg.agent.action_set
                    );
                }
                replay.push(ep.clone());
            }
        }
        let rng = |name: &str| {
            ck.rng(name)
                .map(|s| s.restore())
                .with_context(|| format!("checkpoint lacks the `{name}` random stream"))
        };
        Ok(TrainState {
            explore_rng: rng("explore")?,
            replay_rng: rng("replay")?,
            replay,
            counters: ck.counters,
            learner,
            cfg,
        })
    }

    /// Saves a checkpoint into `dir`, the replay (when the config keeps it) streamed from
    /// the live buffer rather than copied into the checkpoint first.
    pub fn save(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(CHECKPOINT_FILE);
        let replay = self.cfg.checkpoint_replay.then(|| ReplayRef {
            capacity: self.replay.capacity(),
            episodes: self.replay.iter().collect(),
        });
        self.checkpoint_with(false)
            .save_with_replay(&path, replay)
            .with_context(|| format!("writing {}", path.display()))
    }
}

/// Result of a finished [`train`] call.
#[derive(Clone, Debug)]
pub struct TrainSummary {
    /// Final counters.
    pub counters: Counters,
    /// Last greedy evaluation success (None when never evaluated).
    pub last_eval_success: Option<f64>,
    /// Run directory.
    pub out_dir: PathBuf,
    /// Wall time of this call's phases (a resumed run: of the resumed part only).
    pub phases: PhaseTimes,
}

/// Trains until `cfg.total_env_steps` (or the stored config's, when resuming, unless
/// `total_env_steps_override` is given) and leaves a checkpoint and `model.dsr` in the run
/// directory. `progress` hears one stage, `training`, in env steps.
pub fn train(
    cfg: TrainConfig,
    opts: &TrainOptions,
    total_env_steps_override: Option<u64>,
    progress: &dyn Progress,
) -> anyhow::Result<TrainSummary> {
    std::fs::create_dir_all(&opts.out_dir)
        .with_context(|| format!("creating run directory {}", opts.out_dir.display()))?;
    let ck_path = opts.out_dir.join(CHECKPOINT_FILE);
    let state = if opts.resume {
        let ck = Checkpoint::load(&ck_path)
            .with_context(|| format!("loading checkpoint {}", ck_path.display()))?;
        TrainState::from_checkpoint(&ck, total_env_steps_override.or(Some(cfg.total_env_steps)))?
    } else {
        if ck_path.exists() {
            bail!(
                "{} already holds a run; pass --resume to continue it or choose another --out",
                opts.out_dir.display()
            );
        }
        let mut cfg = cfg;
        if let Some(n) = total_env_steps_override {
            cfg.total_env_steps = n;
        }
        TrainState::new(cfg)?
    };
    run_to_end(state, opts, progress)
}

/// Continues the run in `out_dir` from its checkpoint exactly as it was configured: the
/// stored config, and its step budget unless `total_env_steps_override` gives another.
/// Bit-identical to the uninterrupted run when the checkpoint holds the replay. (A caller
/// that holds the run's config, as the pipeline does, can also pass it to [`train`] with
/// `resume`: its budget then wins.) `progress` as in [`train`].
pub fn resume(
    out_dir: &Path,
    total_env_steps_override: Option<u64>,
    progress: &dyn Progress,
) -> anyhow::Result<TrainSummary> {
    let ck_path = out_dir.join(CHECKPOINT_FILE);
    let ck = Checkpoint::load(&ck_path)
        .with_context(|| format!("loading checkpoint {}", ck_path.display()))?;
    let state = TrainState::from_checkpoint(&ck, total_env_steps_override)?;
    drop(ck);
    let opts = TrainOptions {
        out_dir: out_dir.to_path_buf(),
        resume: true,
    };
    run_to_end(state, &opts, progress)
}

/// Transfer: a fresh run of `cfg` (typically at a larger swarm size) whose agent and mixer
/// start from the online weights stored in the checkpoint at `from`.
///
/// What carries over is exactly what the method needs (the N-invariant agent and mixer);
/// what starts fresh is everything tied to the old run: optimizer state, replay, ε schedule,
/// counters and random streams (seeded from `cfg.seed`, as in the matching from-scratch run,
/// so transfer and scratch differ only in the initial weights). The target networks start
/// as copies of the loaded online networks. `progress` as in [`train`].
pub fn transfer(
    cfg: TrainConfig,
    from: &Path,
    opts: &TrainOptions,
    total_env_steps_override: Option<u64>,
    progress: &dyn Progress,
) -> anyhow::Result<TrainSummary> {
    let ck = Checkpoint::load(from)
        .with_context(|| format!("loading the transfer source {}", from.display()))?;
    let source =
        TrainConfig::from_toml_str(&ck.config_toml).context("config stored in the source")?;
    // Equal flat lengths do not imply equal shapes (d 64 × 4 heads vs × 8 heads): compare
    // the architectures themselves.
    if source.agent != cfg.agent {
        bail!(
            "agent network mismatch: the run expects {:?}, the source {} holds {:?}",
            cfg.agent,
            from.display(),
            source.agent
        );
    }
    // The pooling carries no weights: a transfer may change it (e.g. to `team-scaled`, so the
    // mixer keeps the team reward's scale at the new size); the sizes must match.
    let same_mixer_shape =
        source.mixer.d_embed == cfg.mixer.d_embed && source.mixer.d_mix == cfg.mixer.d_mix;
    if source.learner != cfg.learner || !same_mixer_shape {
        bail!(
            "learner/mixer mismatch: the run expects {:?} with {:?}, the source holds {:?} with {:?}",
            cfg.learner,
            cfg.mixer,
            source.learner,
            source.mixer
        );
    }
    std::fs::create_dir_all(&opts.out_dir)
        .with_context(|| format!("creating run directory {}", opts.out_dir.display()))?;
    if opts.out_dir.join(CHECKPOINT_FILE).exists() {
        bail!(
            "{} already holds a run; resume it with `train --resume` or choose another --out",
            opts.out_dir.display()
        );
    }
    let mut cfg = cfg;
    if let Some(n) = total_env_steps_override {
        cfg.total_env_steps = n;
    }
    let mut state = TrainState::new(cfg)?;
    state
        .learner
        .load_weights(
            (&ck.agent.online, &ck.agent.online),
            (&ck.mixer.online, &ck.mixer.online),
        )
        .context("source weights do not fit the run's networks")?;
    // The anchor (if any) pulls toward the transferred policy, not the discarded init.
    state.learner.anchor_to_current();
    let opts = TrainOptions {
        resume: false,
        ..opts.clone()
    };
    run_to_end(state, &opts, progress)
}

/// Runs `state` to its step budget, then leaves the checkpoint and `model.dsr` in the run
/// directory.
fn run_to_end(
    mut state: TrainState,
    opts: &TrainOptions,
    progress: &dyn Progress,
) -> anyhow::Result<TrainSummary> {
    std::fs::write(opts.out_dir.join("config.toml"), state.cfg.to_toml_string())?;
    let mut log = MetricsLog::open(
        &opts.out_dir,
        opts.resume.then_some(state.counters.env_steps),
    )?;
    let (last, mut phases) = run_loop(&mut state, &opts.out_dir, &mut log, progress)?;
    log.flush()?;
    let t0 = Instant::now();
    state.save(&opts.out_dir)?;
    crate::export::export_dsr(&state.learner.agent, &opts.out_dir.join(MODEL_FILE))?;
    phases.checkpoint_s += t0.elapsed().as_secs_f64();
    Ok(TrainSummary {
        counters: state.counters,
        last_eval_success: last,
        out_dir: opts.out_dir.clone(),
        phases,
    })
}

/// Learner updates owed after an episode that took the run from `steps_before` to
/// `steps_after` env steps. Per-step mode counts multiples of `env_steps_per_update`
/// crossed, so it depends only on the counters (resume-safe) and never bursts.
fn updates_after_episode(cfg: &TrainConfig, steps_before: u64, steps_after: u64) -> u64 {
    match cfg.env_steps_per_update {
        0 => cfg.updates_per_episode as u64,
        k => steps_after / k - steps_before / k,
    }
}

/// One update on a batch of whole episodes or of chunks, as the config says.
fn update_once(state: &mut TrainState, cfg: &TrainConfig) -> anyhow::Result<UpdateStats> {
    state.learner.set_lr(crate::schedule::lr_at(
        cfg,
        state.counters.env_steps,
        state.learner.n_updates,
    ));
    if cfg.chunk_steps == 0 {
        let batch = state
            .replay
            .sample(cfg.batch_episodes, &mut state.replay_rng)
            .context("replay smaller than a batch")?;
        return Ok(state.learner.update(batch));
    }
    let chunks = state
        .replay
        .sample_chunks(cfg.batch_episodes, cfg.chunk_steps, &mut state.replay_rng)
        .context("replay smaller than a batch")?;
    Ok(state.learner.update(chunks.iter().collect()))
}

fn run_loop(
    state: &mut TrainState,
    out_dir: &Path,
    log: &mut MetricsLog,
    progress: &dyn Progress,
) -> anyhow::Result<(Option<f64>, PhaseTimes)> {
    let cfg = state.cfg.clone();
    let mut phases = PhaseTimes::default();
    let schedule = EpsilonSchedule::from_config(&cfg);
    let sizes = SwarmSizes::of(&cfg)?;
    let mut runners = Runners::new(&cfg, sizes.sizes()).map_err(|(n, e)| {
        anyhow::anyhow!(
            "cannot build the {} world at {n} UAVs: {e}",
            cfg.scenario.name()
        )
    })?;
    progress.stage("training", cfg.total_env_steps);
    // A resumed run starts where its checkpoint left off.
    let mut reported_steps = state.counters.env_steps.min(cfg.total_env_steps);
    progress.advance(reported_steps);
    let mut last_eval = None;
    let mut last_loss = f32::NAN;
    // A fresh run (or transfer) starts its own record; a resumed one continues the stored one.
    let mut best = match state.counters.env_steps {
        0 => None,
        _ => BestSnapshot::load(out_dir)?,
    };
    loop {
        let c = state.counters;
        // Evaluate first, so a run's curve starts at the untrained network (step 0) and a
        // resumed run evaluates exactly where the uninterrupted one would.
        if cfg.eval_every_steps > 0 && c.env_steps >= c.next_eval_at {
            let t0 = Instant::now();
            // Every size of the run on the same validation seeds; the best snapshot is chosen
            // on the mean success over them (one size: its success, as before sizes were
            // drawn).
            let v = Validation::run(
                &state.learner.agent,
                &cfg,
                sizes.sizes(),
                u64::from(cfg.eval_episodes),
            )?;
            let success = v.success();
            last_eval = Some(success);
            if c.updates >= cfg.best_from_updates
                && BestSnapshot::is_beaten_by(best.as_ref(), success)
            {
                let (success_lo, success_hi) = v.success_band();
                let snap = BestSnapshot {
                    env_steps: c.env_steps,
                    updates: c.updates,
                    success,
                    success_lo,
                    success_hi,
                    episodes: cfg.eval_episodes,
                    mean_over_n_uavs: match sizes.is_mixed() {
                        true => sizes.sizes().to_vec(),
                        false => Vec::new(),
                    },
                };
                snap.save(out_dir, &state.learner.agent)?;
                // The whole learner at its best (agent, mixer, optimizer; no replay): what a
                // transfer to a larger swarm should start from.
                let path = out_dir.join(BEST_CHECKPOINT_FILE);
                state
                    .checkpoint_with(false)
                    .save(&path)
                    .with_context(|| format!("writing {}", path.display()))?;
                best = Some(snap);
            }
            let values = v.values();
            let values: Vec<(&str, f64)> = values.iter().map(|(k, x)| (k.as_str(), *x)).collect();
            log.record(
                RecordKind::Eval,
                (c.env_steps, c.episodes, c.updates),
                &values,
            )?;
            log.flush()?;
            state.counters.next_eval_at += cfg.eval_every_steps;
            phases.eval_s += t0.elapsed().as_secs_f64();
            if cfg.stop_at_success > 0.0 && success >= f64::from(cfg.stop_at_success) {
                break;
            }
        }
        if state.counters.env_steps >= cfg.total_env_steps {
            break;
        }
        // Collect one episode with the current ε, at the size drawn for this episode number
        // (a function of the counters alone, so a resumed run draws the same sizes).
        let epsilon = schedule.at(state.counters.env_steps);
        let seed = training_episode_seed(cfg.seed, state.counters.episodes);
        let n_uavs = sizes.of_episode(state.counters.episodes);
        let runner = runners
            .at(n_uavs)
            .context("the size draw picked a size the run has no runner for")?;
        let (episode, summary) =
            runner.run(&state.learner.agent, seed, epsilon, &mut state.explore_rng);
        state.counters.env_steps += u64::from(summary.steps);
        state.counters.episodes += 1;
        timed(&mut phases.replay_s, || state.replay.push(episode));
        // Learn once replay holds enough episodes.
        let mut stats: Option<UpdateStats> = None;
        if state.replay.len() >= cfg.learning_starts_episodes
            && state.counters.env_steps >= cfg.learning_starts_steps
        {
            let steps_before = state.counters.env_steps - u64::from(summary.steps);
            let t0 = Instant::now();
            for _ in 0..updates_after_episode(&cfg, steps_before, state.counters.env_steps) {
                stats = Some(update_once(state, &cfg)?);
                state.counters.updates += 1;
            }
            phases.update_s += t0.elapsed().as_secs_f64();
        }
        let c = state.counters;
        let mut values = vec![
            ("train/epsilon", f64::from(epsilon)),
            ("train/return", f64::from(summary.team_return)),
            ("train/episode_steps", f64::from(summary.steps)),
            ("train/success", f64::from(summary.success)),
        ];
        // Only runs over several sizes log the episode's size, so single-size runs' metrics
        // files keep their bytes.
        if sizes.is_mixed() {
            values.push(("train/n_uavs", n_uavs as f64));
        }
        if let Some(s) = stats {
            last_loss = s.loss_td;
            values.extend([
                ("loss/td", f64::from(s.loss_td)),
                ("train/grad_norm", f64::from(s.grad_norm)),
                ("train/q_taken", f64::from(s.q_taken_mean)),
                ("train/target", f64::from(s.target_mean)),
            ]);
            // Only runs that use the per-agent term log it, so default runs' metrics files
            // keep their bytes.
            if cfg.agent_td_weight > 0.0 {
                values.push(("loss/agent_td", f64::from(s.loss_agent_td)));
            }
        }
        log.record(
            RecordKind::Train,
            (c.env_steps, c.episodes, c.updates),
            &values,
        )?;
        if cfg.checkpoint_every_steps > 0 && c.env_steps >= c.next_checkpoint_at {
            state.counters.next_checkpoint_at += cfg.checkpoint_every_steps;
            log.flush()?;
            let t0 = Instant::now();
            state.save(out_dir)?;
            phases.checkpoint_s += t0.elapsed().as_secs_f64();
        }
        let steps = c.env_steps.min(cfg.total_env_steps);
        progress.advance(steps - reported_steps);
        reported_steps = steps;
        progress.status(&format!(
            "ε {epsilon:.3} | eval success {} | loss {last_loss:.4}",
            last_eval.map_or("-".into(), |s: f64| format!("{s:.3}"))
        ));
    }
    progress.finish();
    phases.add(&runners.times());
    Ok((last_eval, phases))
}
