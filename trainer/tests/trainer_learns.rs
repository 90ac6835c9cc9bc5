//! Learning works: on the easy setting (2 UAVs, open corridor) a short QMIX run's greedy
//! policy beats the uniformly random policy on the evaluation seeds by a clear margin.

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

const EVAL_EPISODES: u64 = 20;

fn easy() -> TrainConfig {
    TrainConfig {
        exp_name: "learns".into(),
        scenario: Scenario::PathwayV1Open,
        n_uavs: 2,
        total_env_steps: 24_000,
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

#[test]
fn qmix_beats_random_on_the_open_corridor() {
    let cfg = easy();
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

    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut random = DiscreteController::new(|_: &Observation<'_>| {
        let set = dsrnet_runtime::ActionSet::V1;
        set.action(rng.random_range(0..set.len())).unwrap()
    });
    let scenario = scenario_config(cfg.scenario, cfg.max_episode_steps);
    let baseline = dsrnet_sim::evaluate(&mut random, &scenario, cfg.n_uavs, EVAL_EPISODES).unwrap();
    eprintln!(
        "greedy success {:.3} (random {:.3})",
        learned.success.value, baseline.success.value
    );
    assert!(
        learned.success.value >= baseline.success.value + 0.5,
        "greedy success {:.3} vs random {:.3}",
        learned.success.value,
        baseline.success.value
    );
}
