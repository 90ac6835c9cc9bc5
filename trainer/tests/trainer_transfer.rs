//! Transfer: a run at a new swarm size starts from the source run's agent and
//! mixer weights, with everything else (optimizer, replay, counters) fresh; mismatched
//! architectures are refused.

mod common;

use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::config::LearnerKind;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, transfer, TrainOptions, CHECKPOINT_FILE};

fn opts(dir: &std::path::Path) -> TrainOptions {
    TrainOptions {
        out_dir: dir.to_path_buf(),
        resume: false,
    }
}

#[test]
fn transfer_starts_from_the_source_weights_at_the_new_size() {
    let src_dir = tempfile::tempdir().unwrap();
    let src_cfg = common::tiny(LearnerKind::Qmix, 300);
    train(src_cfg.clone(), &opts(src_dir.path()), None, &Silent).unwrap();
    let src = Checkpoint::load(&src_dir.path().join(CHECKPOINT_FILE)).unwrap();
    assert!(
        src.counters.updates > 0,
        "the source must have learned something"
    );

    // 4 UAVs, and no update before the budget ends: the weights must be the source's.
    let mut cfg = src_cfg.clone();
    cfg.n_uavs = 4;
    cfg.learning_starts_episodes = 1_000;
    let dst_dir = tempfile::tempdir().unwrap();
    let from = src_dir.path().join(CHECKPOINT_FILE);
    transfer(
        cfg.clone(),
        &from,
        &opts(dst_dir.path()),
        Some(120),
        &Silent,
    )
    .unwrap();
    let dst = Checkpoint::load(&dst_dir.path().join(CHECKPOINT_FILE)).unwrap();
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&dst.agent.online), bits(&src.agent.online));
    assert_eq!(bits(&dst.agent.target), bits(&src.agent.online));
    assert_eq!(bits(&dst.mixer.online), bits(&src.mixer.online));
    assert_eq!(dst.counters.updates, 0);
    assert!(dst.counters.env_steps >= 120 && dst.counters.env_steps < src.counters.env_steps);
    assert!(
        dst.config_toml.contains("n_uavs = 4"),
        "{}",
        dst.config_toml
    );

    // The matching from-scratch run (same config and seed) starts elsewhere.
    let scratch_dir = tempfile::tempdir().unwrap();
    train(cfg, &opts(scratch_dir.path()), Some(120), &Silent).unwrap();
    let scratch = Checkpoint::load(&scratch_dir.path().join(CHECKPOINT_FILE)).unwrap();
    assert_ne!(bits(&scratch.agent.online), bits(&src.agent.online));

    // Transferring into an existing run directory is refused rather than overwriting it.
    let again = transfer(
        src_cfg.clone(),
        &from,
        &opts(dst_dir.path()),
        Some(120),
        &Silent,
    );
    assert!(again.is_err());
}

#[test]
fn transfer_refuses_a_different_architecture() {
    let src_dir = tempfile::tempdir().unwrap();
    let src_cfg = common::tiny(LearnerKind::Qmix, 120);
    train(src_cfg.clone(), &opts(src_dir.path()), None, &Silent).unwrap();
    let mut cfg = src_cfg;
    cfg.agent.d_model = 16;
    let dst_dir = tempfile::tempdir().unwrap();
    let err = transfer(
        cfg,
        &src_dir.path().join(CHECKPOINT_FILE),
        &opts(dst_dir.path()),
        None,
        &Silent,
    )
    .unwrap_err();
    assert!(format!("{err:#}").contains("mismatch"), "{err:#}");
}

#[test]
fn transfer_may_change_the_mixer_pooling_but_not_its_sizes() {
    let src_dir = tempfile::tempdir().unwrap();
    let src_cfg = common::tiny(LearnerKind::Qmix, 120);
    train(src_cfg.clone(), &opts(src_dir.path()), None, &Silent).unwrap();
    let from = src_dir.path().join(CHECKPOINT_FILE);
    let src = Checkpoint::load(&from).unwrap();
    // Pooling has no weights: the transferred mixer starts from the source's.
    let mut scaled = src_cfg.clone();
    scaled.mixer.pooling = dsrnet_trainer::nn::MixerPooling::TeamScaled(2);
    scaled.n_uavs = 3;
    let dst_dir = tempfile::tempdir().unwrap();
    transfer(scaled, &from, &opts(dst_dir.path()), Some(0), &Silent).unwrap();
    let dst = Checkpoint::load(&dst_dir.path().join(CHECKPOINT_FILE)).unwrap();
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&dst.mixer.online), bits(&src.mixer.online));
    assert!(dst.config_toml.contains("team-scaled"));
    // Other mixer sizes are another network.
    let mut wider = src_cfg;
    wider.mixer.d_embed += 1;
    let err = transfer(
        wider,
        &from,
        &opts(tempfile::tempdir().unwrap().path()),
        None,
        &Silent,
    )
    .unwrap_err();
    assert!(format!("{err:#}").contains("mismatch"), "{err:#}");
}

#[test]
fn frozen_agent_updates_train_only_the_mixer() {
    let src_dir = tempfile::tempdir().unwrap();
    let src_cfg = common::tiny(LearnerKind::Qmix, 300);
    train(src_cfg.clone(), &opts(src_dir.path()), None, &Silent).unwrap();
    let src = Checkpoint::load(&src_dir.path().join(CHECKPOINT_FILE)).unwrap();
    let from = src_dir.path().join(CHECKPOINT_FILE);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();

    // Every update of the budget frozen: the agent keeps the source's weights bit for bit,
    // the mixer moves.
    let mut cfg = src_cfg.clone();
    cfg.n_uavs = 4;
    cfg.freeze_agent_updates = 1_000_000;
    let frozen_dir = tempfile::tempdir().unwrap();
    transfer(
        cfg.clone(),
        &from,
        &opts(frozen_dir.path()),
        Some(300),
        &Silent,
    )
    .unwrap();
    let frozen = Checkpoint::load(&frozen_dir.path().join(CHECKPOINT_FILE)).unwrap();
    assert!(frozen.counters.updates > 0, "no update ran");
    assert_eq!(bits(&frozen.agent.online), bits(&src.agent.online));
    assert_ne!(bits(&frozen.mixer.online), bits(&src.mixer.online));

    // Frozen for the first update only: the agent learns afterwards.
    cfg.freeze_agent_updates = 1;
    let thawed_dir = tempfile::tempdir().unwrap();
    transfer(cfg, &from, &opts(thawed_dir.path()), Some(300), &Silent).unwrap();
    let thawed = Checkpoint::load(&thawed_dir.path().join(CHECKPOINT_FILE)).unwrap();
    assert!(thawed.counters.updates > 1);
    assert_ne!(bits(&thawed.agent.online), bits(&src.agent.online));
}
