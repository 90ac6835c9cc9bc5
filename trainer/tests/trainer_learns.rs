//! Learning works: on the easy setting (2 UAVs, open corridor) short QMIX runs of several
//! seeds give greedy policies that beat the uniformly random policy on the evaluation seeds
//! by a clear margin on average.
//!
//! One seed is not a test of learning: with the last bits of an update's arithmetic changed
//! (a different gradient summation order, say), a run follows another trajectory, and one
//! seed's greedy success at 24k steps ranged over 0.16–0.87 (8 seeds, 50 episodes each).
//! At 48k steps, over 8 seeds of each of two builds that differ only in such last bits, the
//! greedy success was 0.23–0.88 with a mean of 0.70, and the random policy's 0.00. A mean
//! over [`SEEDS`] of at least [`MARGIN`] above random is then far (over 3 standard errors of
//! a 4-seed mean) from what a working learner gives, and far above what a broken one does.

use dsrnet_runtime::Observation;
use dsrnet_sim::DiscreteController;
use dsrnet_trainer::config::{LearnerKind, MixerNetConfig, Scenario, TrainConfig};
use dsrnet_trainer::env::scenario_config;
use dsrnet_trainer::eval::evaluate_greedy;
use dsrnet_trainer::nn::DsrNetConfig;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions, TrainState, CHECKPOINT_FILE};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Training seeds; their runs are independent and fly side by side.
const SEEDS: [u64; 4] = [1, 2, 3, 4];
/// Episodes each greedy policy (and the random baseline) is evaluated on.
const EVAL_EPISODES: u64 = 50;
/// How far the seeds' mean greedy success must be above the random policy's.
const MARGIN: f64 = 0.4;

fn easy() -> TrainConfig {
    TrainConfig {
        exp_name: "learns".into(),
        scenario: Scenario::PathwayV1Open,
        n_uavs: 2,
        total_env_steps: 48_000,
        learner: LearnerKind::Qmix,
        agent: DsrNetConfig {
            d_model: 16,
            n_heads: 2,
            mlp_hidden: vec![32],
            attention: dsrnet_runtime::Attention::Shared,
            action_set: dsrnet_runtime::ActionSet::V1,
        },
        mixer: MixerNetConfig {
            d_embed: 8,
            d_mix: 8,
            pooling: Default::default(),
        },
        optimizer: dsrnet_trainer::optim::OptimizerKind::Adam,
        lr: 1e-3,
        epsilon_anneal_steps: 10_000,
        replay_capacity_episodes: 200,
        batch_episodes: 8,
        learning_starts_episodes: 8,
        updates_per_episode: 4,
        target_update: dsrnet_trainer::config::TargetUpdate::Hard { every_updates: 50 },
        eval_every_steps: 0,
        checkpoint_every_steps: 0,
        checkpoint_replay: false,
        seed: 1,
        ..TrainConfig::default()
    }
}

/// The greedy success of a run of [`easy`] with `seed` on [`EVAL_EPISODES`] episodes.
fn greedy_success(seed: u64) -> f64 {
    let cfg = TrainConfig { seed, ..easy() };
    let dir = tempfile::tempdir().unwrap();
    let opts = TrainOptions {
        out_dir: dir.path().to_path_buf(),
        resume: false,
    };
    train(cfg.clone(), &opts, None, &Silent).unwrap();
    let ck =
        dsrnet_trainer::checkpoint::Checkpoint::load(&dir.path().join(CHECKPOINT_FILE)).unwrap();
    let state = TrainState::from_checkpoint(&ck, None).unwrap();
    let learned = evaluate_greedy(&state.learner.agent, &cfg, EVAL_EPISODES).unwrap();
    learned.success.value
}

#[test]
fn qmix_beats_random_on_the_open_corridor() {
    let learned: Vec<f64> = std::thread::scope(|s| {
        let runs: Vec<_> = SEEDS
            .iter()
            .map(|&seed| s.spawn(move || greedy_success(seed)))
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });

    let cfg = easy();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut random = DiscreteController::new(|_: &Observation<'_>| {
        let set = dsrnet_runtime::ActionSet::V1;
        set.action(rng.random_range(0..set.len())).unwrap()
    });
    let scenario = scenario_config(cfg.scenario, cfg.max_episode_steps);
    let baseline = dsrnet_sim::evaluate(&mut random, &scenario, cfg.n_uavs, EVAL_EPISODES).unwrap();
    let mean = learned.iter().sum::<f64>() / learned.len() as f64;
    eprintln!(
        "greedy success {learned:.3?} over seeds {SEEDS:?}, mean {mean:.3} (random {:.3})",
        baseline.success.value
    );
    assert!(
        mean >= baseline.success.value + MARGIN,
        "mean greedy success {mean:.3} {learned:.3?} vs random {:.3}",
        baseline.success.value
    );
}
