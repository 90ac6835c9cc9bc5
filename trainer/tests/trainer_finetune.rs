//! Fine-tuning options for transfer. The L2 anchor (`anchor_l2`) pulls the agent toward the
//! run's starting weights — the transferred ones in a transfer — and is stored in checkpoints
//! so a resumed run is bit-identical. The per-agent TD term (`agent_td_weight`) trains on
//! each agent's own reward and is logged as `loss/agent_td`.

mod common;

use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::config::{LearnerKind, TrainConfig};
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{resume, train, transfer, TrainOptions, CHECKPOINT_FILE};

fn opts(dir: &std::path::Path, resume: bool) -> TrainOptions {
    TrainOptions {
        out_dir: dir.to_path_buf(),
        resume,
    }
}

fn distance(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| f64::from(x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// A finished source run to transfer from, and its checkpoint.
fn source() -> (tempfile::TempDir, Checkpoint) {
    let dir = tempfile::tempdir().unwrap();
    train(
        common::tiny(LearnerKind::Qmix, 300),
        &opts(dir.path(), false),
        None,
        &Silent,
    )
    .unwrap();
    let ck = Checkpoint::load(&dir.path().join(CHECKPOINT_FILE)).unwrap();
    (dir, ck)
}

/// Transfers the source to 3 UAVs for 400 steps with `anchor_l2`; the result's checkpoint.
fn transferred(src_dir: &std::path::Path, anchor_l2: f32) -> Checkpoint {
    let cfg = TrainConfig {
        n_uavs: 3,
        anchor_l2,
        ..common::tiny(LearnerKind::Qmix, 400)
    };
    let dir = tempfile::tempdir().unwrap();
    let from = src_dir.join(CHECKPOINT_FILE);
    transfer(cfg, &from, &opts(dir.path(), false), None, &Silent).unwrap();
    Checkpoint::load(&dir.path().join(CHECKPOINT_FILE)).unwrap()
}

#[test]
fn a_transfer_run_is_pulled_toward_the_transferred_weights() {
    let (src_dir, src) = source();
    let free = transferred(src_dir.path(), 0.0);
    let pulled = transferred(src_dir.path(), 50.0);
    assert!(
        free.counters.updates >= 5 && pulled.counters.updates == free.counters.updates,
        "{} and {} updates",
        free.counters.updates,
        pulled.counters.updates
    );
    // θ_start is the transferred agent, not the discarded initialisation.
    assert_eq!(
        bits(pulled.anchor.as_deref().unwrap()),
        bits(&src.agent.online)
    );
    assert!(free.anchor.is_none());
    let d_free = distance(&free.agent.online, &src.agent.online);
    let d_pulled = distance(&pulled.agent.online, &src.agent.online);
    assert!(d_free > 0.0 && d_pulled > 0.0);
    assert!(
        d_pulled < 0.5 * d_free,
        "anchored run moved {d_pulled:.4}, free run {d_free:.4}"
    );
}

#[test]
fn an_anchored_run_resumes_bit_identically() {
    let cfg = TrainConfig {
        anchor_l2: 5.0,
        anchor_decay_updates: 40,
        ..common::tiny(LearnerKind::Qmix, 600)
    };
    let whole = tempfile::tempdir().unwrap();
    let split = tempfile::tempdir().unwrap();
    train(cfg.clone(), &opts(whole.path(), false), None, &Silent).unwrap();
    train(cfg.clone(), &opts(split.path(), false), Some(300), &Silent).unwrap();
    let mid = Checkpoint::load(&split.path().join(CHECKPOINT_FILE)).unwrap();
    assert!(mid.counters.updates > 0 && mid.anchor.is_some());
    train(cfg, &opts(split.path(), true), Some(600), &Silent).unwrap();
    let a = std::fs::read(whole.path().join(CHECKPOINT_FILE)).unwrap();
    let b = std::fs::read(split.path().join(CHECKPOINT_FILE)).unwrap();
    assert!(
        a == b,
        "resumed checkpoint differs from the uninterrupted one"
    );
}

/// An interrupted run's checkpoint stores its whole budget; `resume` without an override
/// runs to exactly that budget (not to a default's), bit-identical to the uninterrupted run.
#[test]
fn a_resumed_run_keeps_its_stored_budget() {
    let cfg = common::tiny(LearnerKind::Qmix, 600);
    let whole = tempfile::tempdir().unwrap();
    let split = tempfile::tempdir().unwrap();
    train(cfg.clone(), &opts(whole.path(), false), None, &Silent).unwrap();
    // The state at 300 env steps of the 600-step run, as an interruption would leave it.
    train(cfg.clone(), &opts(split.path(), false), Some(300), &Silent).unwrap();
    let path = split.path().join(CHECKPOINT_FILE);
    let mut mid = Checkpoint::load(&path).unwrap();
    mid.config_toml = cfg.to_toml_string();
    mid.save(&path).unwrap();
    let summary = resume(split.path(), None, &Silent).unwrap();
    assert!(summary.counters.env_steps >= 600 && summary.counters.env_steps < 1000);
    let a = std::fs::read(whole.path().join(CHECKPOINT_FILE)).unwrap();
    let b = std::fs::read(&path).unwrap();
    assert!(
        a == b,
        "resumed checkpoint differs from the uninterrupted one"
    );
    // A finished run resumed without a new budget does nothing more.
    let again = resume(split.path(), None, &Silent).unwrap();
    assert_eq!(again.counters, summary.counters);
}

#[test]
fn the_per_agent_td_term_is_trained_and_logged() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = TrainConfig {
        agent_td_weight: 0.5,
        ..common::tiny(LearnerKind::Qmix, 400)
    };
    train(cfg, &opts(dir.path(), false), None, &Silent).unwrap();
    let jsonl = std::fs::read_to_string(dir.path().join("metrics.jsonl")).unwrap();
    let values: Vec<f64> = jsonl
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| v["loss/agent_td"].as_f64())
        .collect();
    assert!(!values.is_empty(), "no loss/agent_td logged");
    assert!(
        values.iter().all(|v| v.is_finite() && *v > 0.0),
        "{values:?}"
    );
    // A default run does not log it.
    let plain = tempfile::tempdir().unwrap();
    train(
        common::tiny(LearnerKind::Qmix, 400),
        &opts(plain.path(), false),
        None,
        &Silent,
    )
    .unwrap();
    let jsonl = std::fs::read_to_string(plain.path().join("metrics.jsonl")).unwrap();
    assert!(jsonl.contains("loss/td") && !jsonl.contains("loss/agent_td"));
}
