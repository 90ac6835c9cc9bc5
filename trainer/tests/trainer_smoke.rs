//! Smoke runs of both learners through the CLI entry function, then export and inspect.

mod common;

use dsrnet_trainer::cli::{run, ExportArgs, InspectArgs, TrainArgs, TrainerCommand};
use dsrnet_trainer::config::LearnerKind;

fn smoke(learner: LearnerKind) {
    let dir = tempfile::tempdir().unwrap();
    let cfg_path = dir.path().join("tiny.toml");
    std::fs::write(&cfg_path, common::tiny(learner, 400).to_toml_string()).unwrap();
    let out = dir.path().join("run");
    run(TrainerCommand::Train(TrainArgs {
        config: Some(cfg_path),
        uavs: Some(3),
        steps: Some(400),
        seed: Some(4),
        learner: Some(learner),
        out: Some(out.clone()),
        resume: false,
        quiet: true,
    }))
    .unwrap();
    // Metrics carry namespaced names and finite losses.
    let jsonl = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
    assert!(jsonl.contains("\"eval/success\"") && jsonl.contains("\"loss/td\""));
    let last_train = jsonl.lines().rev().find(|l| l.contains("loss/td")).unwrap();
    let v: serde_json::Value = serde_json::from_str(last_train).unwrap();
    assert!(v["loss/td"].as_f64().unwrap().is_finite());
    assert!(v["env_steps"].as_u64().unwrap() >= 400);
    // The model exported at the end loads in the runtime; export from the checkpoint too.
    let dsr = out.join("model.dsr");
    let again = dir.path().join("again.dsr");
    run(TrainerCommand::Export(ExportArgs {
        checkpoint: out.join("checkpoint.bin"),
        out: again.clone(),
    }))
    .unwrap();
    assert_eq!(std::fs::read(&dsr).unwrap(), std::fs::read(&again).unwrap());
    let model_text = dsrnet_trainer::cli::describe(&std::fs::read(&dsr).unwrap()).unwrap();
    assert!(model_text.contains("d_model 8"), "{model_text}");
    let ck_text =
        dsrnet_trainer::cli::describe(&std::fs::read(out.join("checkpoint.bin")).unwrap()).unwrap();
    assert!(
        ck_text.contains("3 UAVs") && ck_text.contains("env steps"),
        "{ck_text}"
    );
    run(TrainerCommand::Inspect(InspectArgs { file: dsr })).unwrap();
}

#[test]
fn qmix_smoke_through_the_cli() {
    smoke(LearnerKind::Qmix);
}

#[test]
fn iddqn_smoke_through_the_cli() {
    smoke(LearnerKind::Iddqn);
}
