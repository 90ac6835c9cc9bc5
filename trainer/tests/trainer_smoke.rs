//! Smoke runs of both learners through the library's entry functions, then export from the
//! checkpoint and the description `dsrnet inspect` prints.

mod common;

use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::config::LearnerKind;
use dsrnet_trainer::export::export_dsr;
use dsrnet_trainer::inspect::describe;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions, TrainState, CHECKPOINT_FILE, MODEL_FILE};

fn smoke(learner: LearnerKind) {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = common::tiny(learner, 400);
    cfg.n_uavs = 3;
    cfg.seed = 4;
    let out = dir.path().join("run");
    let opts = TrainOptions {
        out_dir: out.clone(),
        resume: false,
    };
    train(cfg, &opts, None, &Silent).unwrap();
    // Metrics carry namespaced names and finite losses.
    let jsonl = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
    assert!(jsonl.contains("\"eval/success\"") && jsonl.contains("\"loss/td\""));
    let last_train = jsonl.lines().rev().find(|l| l.contains("loss/td")).unwrap();
    let v: serde_json::Value = serde_json::from_str(last_train).unwrap();
    assert!(v["loss/td"].as_f64().unwrap().is_finite());
    assert!(v["env_steps"].as_u64().unwrap() >= 400);
    // The model exported at the end is the checkpoint's online agent, byte for byte.
    let dsr = out.join(MODEL_FILE);
    let again = dir.path().join("again.dsr");
    let ck = Checkpoint::load(&out.join(CHECKPOINT_FILE)).unwrap();
    let state = TrainState::from_checkpoint(&ck, None).unwrap();
    export_dsr(&state.learner.agent, &again).unwrap();
    assert_eq!(std::fs::read(&dsr).unwrap(), std::fs::read(&again).unwrap());
    let model_text = describe(&std::fs::read(&dsr).unwrap()).unwrap();
    assert!(model_text.contains("d_model 8"), "{model_text}");
    let ck_text = describe(&std::fs::read(out.join(CHECKPOINT_FILE)).unwrap()).unwrap();
    assert!(
        ck_text.contains("3 UAVs") && ck_text.contains("env steps"),
        "{ck_text}"
    );
}

#[test]
fn qmix_smoke() {
    smoke(LearnerKind::Qmix);
}

#[test]
fn iddqn_smoke() {
    smoke(LearnerKind::Iddqn);
}
