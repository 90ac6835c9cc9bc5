//! A run interrupted by a checkpoint and resumed ends bit-identical to the same run done in
//! one go (weights, targets, optimizer state, replay, random streams, counters).

mod common;

use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::config::LearnerKind;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions, CHECKPOINT_FILE};

fn run(dir: &std::path::Path, cfg: &dsrnet_trainer::config::TrainConfig, resume: bool, steps: u64) {
    let opts = TrainOptions {
        out_dir: dir.to_path_buf(),
        resume,
    };
    train(cfg.clone(), &opts, Some(steps), &Silent).unwrap();
}

fn resume_is_bit_identical(learner: LearnerKind) {
    let cfg = common::tiny(learner, 600);
    let whole = tempfile::tempdir().unwrap();
    let split = tempfile::tempdir().unwrap();
    run(whole.path(), &cfg, false, 600);
    // Stop after ~300 steps (the episode that crosses it finishes), then continue.
    run(split.path(), &cfg, false, 300);
    let mid = Checkpoint::load(&split.path().join(CHECKPOINT_FILE)).unwrap();
    assert!(mid.counters.env_steps >= 300 && mid.counters.env_steps < 600);
    assert!(
        mid.counters.updates > 0,
        "interrupted before learning started"
    );
    run(split.path(), &cfg, true, 600);

    let a = Checkpoint::load(&whole.path().join(CHECKPOINT_FILE)).unwrap();
    let b = Checkpoint::load(&split.path().join(CHECKPOINT_FILE)).unwrap();
    assert!(a.counters.updates > mid.counters.updates);
    // Bitwise: compare the f32 bit patterns, not values.
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.agent.online), bits(&b.agent.online));
    assert_eq!(bits(&a.agent.target), bits(&b.agent.target));
    assert_eq!(bits(&a.mixer.online), bits(&b.mixer.online));
    assert_eq!(a, b, "full state differs after resume");
    // The logs of the resumed run match too.
    for f in ["train.csv", "eval.csv"] {
        let x = std::fs::read_to_string(whole.path().join(f)).unwrap();
        let y = std::fs::read_to_string(split.path().join(f)).unwrap();
        assert_eq!(x, y, "{f} differs");
    }
}

#[test]
fn qmix_resume_is_bit_identical() {
    resume_is_bit_identical(LearnerKind::Qmix);
}

#[test]
fn iddqn_resume_is_bit_identical() {
    resume_is_bit_identical(LearnerKind::Iddqn);
}
