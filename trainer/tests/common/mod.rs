//! Tiny configurations shared by the trainer's integration tests.
#![allow(dead_code)]

use dsrnet_trainer::config::{LearnerKind, MixerNetConfig, Scenario, TrainConfig};
use dsrnet_trainer::nn::DsrNetConfig;

/// A run small enough for a debug-build test: 2 UAVs in the open corridor, d 8 networks,
/// 60-step episodes, batches of 4 episodes.
pub fn tiny(learner: LearnerKind, total_env_steps: u64) -> TrainConfig {
    TrainConfig {
        exp_name: "tiny".into(),
        scenario: Scenario::PathwayV1Open,
        n_uavs: 2,
        total_env_steps,
        learner,
        agent: DsrNetConfig {
            d_model: 8,
            n_heads: 2,
            mlp_hidden: vec![8],
            attention: dsrnet_runtime::Attention::Shared,
            action_set: dsrnet_runtime::ActionSet::V1,
        },
        mixer: MixerNetConfig {
            d_embed: 4,
            d_mix: 4,
            pooling: Default::default(),
        },
        epsilon_anneal_steps: 400,
        replay_capacity_episodes: 6,
        batch_episodes: 3,
        learning_starts_episodes: 3,
        eval_every_steps: 250,
        eval_episodes: 2,
        checkpoint_every_steps: 0,
        max_episode_steps: 60,
        seed: 9,
        ..TrainConfig::default()
    }
}
