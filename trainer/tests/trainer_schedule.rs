//! A learning start given in env steps holds the first update back until that many steps are
//! collected, however many episodes replay already holds.

mod common;

use dsrnet_trainer::config::{LearnerKind, TrainConfig};
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions};

/// Env steps at the first record that carries a TD loss (the first update's episode).
fn first_update_at(cfg: &TrainConfig) -> u64 {
    let dir = tempfile::tempdir().unwrap();
    let opts = TrainOptions {
        out_dir: dir.path().to_path_buf(),
        resume: false,
    };
    train(cfg.clone(), &opts, None, &Silent).unwrap();
    let jsonl = std::fs::read_to_string(dir.path().join("metrics.jsonl")).unwrap();
    let first = jsonl.lines().find(|l| l.contains("\"loss/td\"")).unwrap();
    let v: serde_json::Value = serde_json::from_str(first).unwrap();
    v["env_steps"].as_u64().unwrap()
}

#[test]
fn learning_starts_steps_delays_the_first_update() {
    let by_episodes = common::tiny(LearnerKind::Qmix, 700);
    let early = first_update_at(&by_episodes);
    // The episode condition alone lets learning start well before 400 steps (3 episodes of
    // at most 60 steps), so the step condition is the binding one below.
    assert!(early <= 180, "first update at {early}");
    let by_steps = TrainConfig {
        learning_starts_steps: 400,
        ..by_episodes
    };
    let late = first_update_at(&by_steps);
    // The first update comes at the end of the episode that crosses 400 steps.
    assert!((400..460).contains(&late), "first update at {late}");
}

#[test]
fn best_from_updates_keeps_early_evaluations_out_of_the_best_snapshot() {
    let cfg = TrainConfig {
        best_from_updates: 4,
        ..common::tiny(LearnerKind::Qmix, 700)
    };
    let dir = tempfile::tempdir().unwrap();
    let opts = TrainOptions {
        out_dir: dir.path().to_path_buf(),
        resume: false,
    };
    train(cfg, &opts, None, &Silent).unwrap();
    let best = dsrnet_trainer::best::BestSnapshot::load(dir.path())
        .unwrap()
        .expect("a snapshot after 4 updates");
    assert!(best.updates >= 4, "best taken at {} updates", best.updates);
    // The step-0 evaluation is still logged.
    let jsonl = std::fs::read_to_string(dir.path().join("metrics.jsonl")).unwrap();
    let first_eval = jsonl.lines().find(|l| l.contains("eval/success")).unwrap();
    assert!(first_eval.contains("\"env_steps\":0"), "{first_eval}");
}
