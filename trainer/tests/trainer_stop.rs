//! `stop_at_success`: a run ends at its first validation evaluation that reaches the value,
//! exactly where the same run without it passed that evaluation, and finishes as at its
//! budget (the from-scratch arm of a study stops at the threshold instead of spending 1M
//! env steps after it).

mod common;

use dsrnet_trainer::config::{LearnerKind, Scenario, TrainConfig};
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions, MODEL_FILE};

/// 2 UAVs in the open corridor with full-length episodes: seed 9 reaches 0.25 validation
/// success within 6,000 env steps (checked below, so the test cannot pass vacuously).
fn cfg(stop_at_success: f32) -> TrainConfig {
    TrainConfig {
        scenario: Scenario::PathwayV1Open,
        max_episode_steps: 400,
        eval_every_steps: 500,
        eval_episodes: 4,
        stop_at_success,
        ..common::tiny(LearnerKind::Qmix, 6_000)
    }
}

fn run(cfg: TrainConfig) -> (tempfile::TempDir, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let opts = TrainOptions {
        out_dir: dir.path().to_path_buf(),
        resume: false,
    };
    train(cfg, &opts, None, &Silent).unwrap();
    let rows = std::fs::read_to_string(dir.path().join("eval.csv"))
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect();
    (dir, rows)
}

fn success(row: &str) -> f64 {
    row.split(',').nth(3).unwrap().parse().unwrap()
}

#[test]
fn a_run_stops_at_the_first_evaluation_that_reaches_the_value() {
    let threshold = 0.25;
    let (_full_dir, full) = run(cfg(0.0));
    let first = full
        .iter()
        .skip(1)
        .position(|r| success(r) >= f64::from(threshold))
        .map(|k| k + 1)
        .expect("the reference run must reach the threshold for this test to mean anything");
    assert!(
        first + 1 < full.len(),
        "the reference run must go on past it"
    );
    let (dir, stopped) = run(cfg(threshold));
    assert_eq!(
        stopped,
        full[..=first].to_vec(),
        "same curve, cut at the threshold"
    );
    assert!(
        dir.path().join(MODEL_FILE).exists(),
        "a stopped run is a finished run"
    );
}

#[test]
fn stop_at_success_outside_a_rate_or_without_evaluations_is_refused() {
    for bad in [
        "stop_at_success = 1.5",
        "stop_at_success = -0.1",
        "stop_at_success = 0.8\neval_every_steps = 0",
    ] {
        let err = TrainConfig::from_toml_str(bad).unwrap_err().to_string();
        assert!(err.contains("stop_at_success"), "{bad}: {err}");
    }
}
