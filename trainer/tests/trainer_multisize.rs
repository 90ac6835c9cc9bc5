//! Training across swarm sizes (`n_uavs_choices`): a run whose episodes draw their size
//! trains, is the same for the same seed, resumes bit-identically, validates at every size;
//! and a set of one size is exactly a run at that size.

mod common;

use std::path::Path;

use dsrnet_trainer::best::BestSnapshot;
use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::config::{LearnerKind, TrainConfig};
use dsrnet_trainer::inspect::describe;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions, CHECKPOINT_FILE};

/// Sizes 6 and 16 in the open corridor, whole 40-step episodes in batches of 8: a batch holds
/// about 3,000 alive agent rows, past the 2,048 at which the learner's gradient runs on its
/// two shards, so the sharded path is what these runs exercise.
fn mixed(total_env_steps: u64) -> TrainConfig {
    TrainConfig {
        n_uavs: 6,
        n_uavs_choices: Some(vec![6, 16]),
        max_episode_steps: 40,
        replay_capacity_episodes: 10,
        batch_episodes: 8,
        learning_starts_episodes: 8,
        eval_every_steps: 300,
        ..common::tiny(LearnerKind::Qmix, total_env_steps)
    }
}

fn run(dir: &Path, cfg: &TrainConfig, resume: bool, steps: u64) -> Checkpoint {
    let opts = TrainOptions {
        out_dir: dir.to_path_buf(),
        resume,
    };
    train(cfg.clone(), &opts, Some(steps), &Silent).unwrap();
    Checkpoint::load(&dir.join(CHECKPOINT_FILE)).unwrap()
}

/// Asserts the two run directories hold the same logs, best record and final model, and the
/// same `extra` files, byte for byte.
fn assert_same_files(x: &Path, y: &Path, extra: &[&str]) {
    let logs = [
        "train.csv",
        "eval.csv",
        "metrics.jsonl",
        "best.json",
        "model.dsr",
    ];
    for f in logs.iter().chain(extra) {
        let same = std::fs::read(x.join(f)).unwrap() == std::fs::read(y.join(f)).unwrap();
        assert!(same, "{f} differs");
    }
}

#[test]
fn a_mixed_size_run_is_deterministic_and_resumes_bit_identically() {
    let cfg = mixed(700);
    let (a, b, split) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let ck_a = run(a.path(), &cfg, false, 700);
    // Both sizes were drawn and are in replay, and the learner trained on them.
    let stored = ck_a.replay.as_ref().unwrap();
    let (replay, sizes) = (&stored.episodes, stored.episode_sizes());
    assert!(sizes.contains(&6) && sizes.contains(&16), "{sizes:?}");
    assert!(ck_a.counters.updates > 0);
    assert!(ck_a.agent.online.iter().all(|w| w.is_finite()));
    let rows: usize = replay
        .iter()
        .map(|e| e.alive.iter().filter(|&&x| x).count())
        .sum();
    assert!(
        rows * cfg.batch_episodes / replay.len() >= 2048,
        "a mean batch of {} rows would not reach the two-shard path",
        rows * cfg.batch_episodes / replay.len()
    );
    // The same seed gives the same run, byte for byte.
    let ck_b = run(b.path(), &cfg, false, 700);
    assert_eq!(
        ck_a.to_bytes(),
        ck_b.to_bytes(),
        "two runs of one seed differ"
    );
    // Interrupted after ~350 steps and resumed: the same end state and logs.
    let mid = run(split.path(), &cfg, false, 350);
    assert!(mid.counters.updates > 0 && mid.counters.env_steps < 700);
    let ck_split = run(split.path(), &cfg, true, 700);
    assert_eq!(ck_a.to_bytes(), ck_split.to_bytes(), "resumed run differs");
    // (Not best.bin: a snapshot taken before the interruption stores that part's shorter
    // budget in its config; best.dsr holds the same network.)
    assert_same_files(a.path(), split.path(), &["best.dsr"]);
    // Validation ran at both sizes; eval.csv's figures and the best snapshot are the means.
    let jsonl = std::fs::read_to_string(a.path().join("metrics.jsonl")).unwrap();
    let first_eval: serde_json::Value =
        serde_json::from_str(jsonl.lines().find(|l| l.contains("eval/success")).unwrap()).unwrap();
    let (s6, s16) = (
        first_eval["eval/n6/success"].as_f64().unwrap(),
        first_eval["eval/n16/success"].as_f64().unwrap(),
    );
    let mean = first_eval["eval/success"].as_f64().unwrap();
    assert!((mean - (s6 + s16) / 2.0).abs() < 1e-12);
    assert!(jsonl.contains("\"train/n_uavs\":16"));
    let best = BestSnapshot::load(a.path()).unwrap().unwrap();
    assert_eq!(best.mean_over_n_uavs, vec![6, 16]);
    // `dsrnet inspect` names the set.
    let text = describe(&ck_a.to_bytes()).unwrap();
    assert!(
        text.contains("6, 16 (weights 1, 1) UAVs, drawn per episode"),
        "{text}"
    );
}

#[test]
fn a_set_of_one_size_is_a_run_at_that_size() {
    // No draw, one validation size: the same weights, replay and logs as `n_uavs = 3`.
    let plain = TrainConfig {
        n_uavs: 3,
        ..common::tiny(LearnerKind::Qmix, 300)
    };
    let one = TrainConfig {
        n_uavs_choices: Some(vec![3]),
        ..plain.clone()
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let x = run(a.path(), &plain, false, 300);
    let y = run(b.path(), &one, false, 300);
    assert_ne!(x.config_toml, y.config_toml);
    let y = Checkpoint {
        config_toml: x.config_toml.clone(),
        ..y
    };
    assert_eq!(x, y);
    assert_same_files(a.path(), b.path(), &[]);
    // A config without the keys writes none of them (and its checkpoint keeps its bytes).
    assert!(!plain.to_toml_string().contains("n_uavs_choices"));
}

#[test]
fn independent_learners_train_across_sizes_too() {
    // IDDQN reads the same padded batches (its per-agent errors stop at each episode's own
    // agents): a short mixed run trains to finite weights with both sizes in replay.
    let cfg = TrainConfig {
        n_uavs: 2,
        n_uavs_choices: Some(vec![2, 3]),
        ..common::tiny(LearnerKind::Iddqn, 400)
    };
    let dir = tempfile::tempdir().unwrap();
    let ck = run(dir.path(), &cfg, false, 400);
    let sizes = ck.replay.as_ref().unwrap().episode_sizes();
    assert!(sizes.contains(&2) && sizes.contains(&3), "{sizes:?}");
    assert!(ck.counters.updates > 0);
    assert!(ck.agent.online.iter().all(|w| w.is_finite()));
}
