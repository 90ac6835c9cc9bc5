//! A per-kind agent network saves to a checkpoint and comes back identical; a shared run's
//! checkpoint does not mention the option, so checkpoints written before it still load.

mod common;

use dsrnet_runtime::Attention;
use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::config::LearnerKind;
use dsrnet_trainer::nn::ParametersExt;
use dsrnet_trainer::train::TrainState;

#[test]
fn a_per_kind_network_round_trips_through_a_checkpoint() {
    let mut cfg = common::tiny(LearnerKind::Qmix, 250);
    cfg.agent.attention = Attention::PerKind;
    let state = TrainState::new(cfg).unwrap();
    let d = state.learner.agent.config().d_model;
    let per_kind_params = state.learner.agent.n_params();
    let shared_params = TrainState::new(common::tiny(LearnerKind::Qmix, 250))
        .unwrap()
        .learner
        .agent
        .n_params();
    assert_eq!(per_kind_params, shared_params + d * d);

    let bytes = state.to_checkpoint().to_bytes();
    let back = TrainState::from_checkpoint(&Checkpoint::from_bytes(&bytes).unwrap(), None).unwrap();
    assert_eq!(back.learner.agent.config().attention, Attention::PerKind);
    assert_eq!(back.learner.agent, state.learner.agent);
    assert_eq!(back.learner.target_agent, state.learner.target_agent);
    let dsr = back.learner.agent.export_dsr().unwrap();
    assert_eq!(u16::from_le_bytes([dsr[4], dsr[5]]), 2);
}

#[test]
fn shared_checkpoints_do_not_mention_attention_and_load_as_shared() {
    let state = TrainState::new(common::tiny(LearnerKind::Qmix, 250)).unwrap();
    let ck = state.to_checkpoint();
    // The TOML a checkpoint written before the option existed holds.
    assert!(!ck.config_toml.contains("attention"), "{}", ck.config_toml);
    let back = TrainState::from_checkpoint(&Checkpoint::from_bytes(&ck.to_bytes()).unwrap(), None)
        .unwrap();
    assert_eq!(back.learner.agent.config().attention, Attention::Shared);
    assert_eq!(back.learner.agent, state.learner.agent);
}
