//! Action set 2 in the trainer: a short QMIX run with `[agent] action_set = 2` trains, flies
//! half-speed actions and writes a set-2 `.dsr` the runtime loads; its checkpoint resumes;
//! distillation keeps the teacher's set and refuses a student of another.

mod common;

use dsrnet_runtime::{
    random_model_bytes, ActionSet, Architecture, Model, Observation, OwnState, Scratch,
};
use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::config::{LearnerKind, Scenario};
use dsrnet_trainer::distill::{distill, DistillConfig, DistillOptions};
use dsrnet_trainer::inspect::describe;
use dsrnet_trainer::nn::DsrNetConfig;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions, TrainState, CHECKPOINT_FILE, MODEL_FILE};

fn own() -> OwnState {
    OwnState {
        vel_mps: [1.0, 0.0, 0.0],
        goal_rel_m: [20.0, 0.0, 0.5],
        wall_clearance_m: [3.0, 37.0, 6.0, 6.0, 2.0, 4.0],
        radius_m: 0.2,
    }
}

#[test]
fn a_short_qmix_run_with_action_set_2_writes_a_set_2_model() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = common::tiny(LearnerKind::Qmix, 400);
    cfg.agent.action_set = ActionSet::V2;
    cfg.n_uavs = 3;
    cfg.seed = 4;
    // The config says so in its TOML (and only then).
    assert!(cfg.to_toml_string().contains("action_set = 2"));
    let out = dir.path().join("run");
    let opts = TrainOptions {
        out_dir: out.clone(),
        resume: false,
    };
    train(cfg.clone(), &opts, None, &Silent).unwrap();
    let jsonl = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
    let last_train = jsonl.lines().rev().find(|l| l.contains("loss/td")).unwrap();
    let v: serde_json::Value = serde_json::from_str(last_train).unwrap();
    assert!(v["loss/td"].as_f64().unwrap().is_finite(), "{last_train}");

    // The exported model is set 2 and decides through the runtime.
    let bytes = std::fs::read(out.join(MODEL_FILE)).unwrap();
    let model = Model::from_bytes_owned(&bytes).unwrap();
    assert_eq!(model.action_set(), ActionSet::V2);
    assert_eq!(model.architecture().n_actions, 17);
    assert_eq!(model.spec().action_set_version, 2);
    let d = model.decide(
        &Observation {
            own: own(),
            entities: &[],
        },
        &mut Scratch::new(),
    );
    assert!(d.fallback.is_none());
    assert_eq!(d.q_values().len(), 17);
    assert!(ActionSet::V2.contains(d.action));
    assert!(describe(&bytes).unwrap().contains("actions 17"));

    // The checkpoint comes back as a set-2 learner, and its replay holds the actions the
    // ε-greedy runner flew: half-speed ones among them, none past set 2.
    let ck = Checkpoint::load(&out.join(CHECKPOINT_FILE)).unwrap();
    assert!(ck.config_toml.contains("action_set = 2"));
    let state = TrainState::from_checkpoint(&ck, None).unwrap();
    assert_eq!(state.learner.agent.config().action_set, ActionSet::V2);
    assert_eq!(state.learner.agent.n_actions(), 17);
    assert_eq!(state.learner.agent.export_dsr().unwrap(), bytes);
    let replay = ck.replay.as_ref().expect("tiny keeps its replay");
    let actions: Vec<u8> = replay
        .episodes
        .iter()
        .flat_map(|e| e.actions.iter().copied())
        .collect();
    assert!(
        actions.iter().any(|&a| a >= 9),
        "no half-speed action flown"
    );
    assert!(actions.iter().all(|&a| a < 17));
}

#[test]
fn a_replay_action_outside_the_configs_set_is_refused_on_resume() {
    // A set-1 run whose stored replay holds a set-2 action (a checkpoint edited or mixed up):
    // resuming would index past each agent's 9 Q-values, so it is an error instead.
    let dir = tempfile::tempdir().unwrap();
    let cfg = common::tiny(LearnerKind::Qmix, 250);
    let out = dir.path().join("run");
    let opts = TrainOptions {
        out_dir: out.clone(),
        resume: false,
    };
    train(cfg, &opts, None, &Silent).unwrap();
    let mut ck = Checkpoint::load(&out.join(CHECKPOINT_FILE)).unwrap();
    assert!(!ck.config_toml.contains("action_set"));
    assert!(TrainState::from_checkpoint(&ck, None).is_ok());
    let replay = ck.replay.as_mut().unwrap();
    replay.episodes[0].actions[0] = 12;
    let err = TrainState::from_checkpoint(&ck, None).unwrap_err();
    let msg = format!("{err:#}");
    assert!(
        msg.contains("action 12") && msg.contains("action set 1"),
        "{msg}"
    );
}

fn tiny_distill(student_set: ActionSet) -> DistillConfig {
    DistillConfig {
        exp_name: "set2".into(),
        scenario: Scenario::PathwayV1,
        uavs: vec![2],
        rounds: 1,
        steps_per_round: 30,
        max_episode_steps: 15,
        epochs_per_round: 3,
        batch_size: 16,
        eval_episodes: 0,
        dataset_capacity: 500,
        holdout_fraction: 0.3,
        student: DsrNetConfig {
            d_model: 8,
            n_heads: 2,
            mlp_hidden: vec![8],
            attention: dsrnet_runtime::Attention::Shared,
            action_set: student_set,
        },
        ..DistillConfig::default()
    }
}

fn opts(dir: &std::path::Path) -> DistillOptions {
    DistillOptions {
        out_dir: dir.join("run"),
        compare_losses: false,
        teacher_name: "random set-2 teacher".into(),
        jobs: 1,
    }
}

#[test]
fn distill_refuses_a_student_of_another_action_set() {
    let v2_teacher =
        random_model_bytes(&Architecture::student().with_action_set(ActionSet::V2), 3).unwrap();
    let v1_teacher = random_model_bytes(&Architecture::student(), 3).unwrap();
    for (teacher, student, names) in [
        (
            &v2_teacher,
            ActionSet::V1,
            "2 (17 actions), found 1 (9 actions)",
        ),
        (
            &v1_teacher,
            ActionSet::V2,
            "1 (9 actions), found 2 (17 actions)",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let err = distill(&tiny_distill(student), teacher, &opts(dir.path()), &Silent)
            .expect_err("a mismatched student must be refused");
        let msg = format!("{err:#}");
        assert!(
            msg.contains("student action_set") && msg.contains(names),
            "{msg}"
        );
        // Refused before anything was written.
        assert!(!dir.path().join("run").exists());
    }
}

#[test]
fn distill_of_a_set_2_teacher_gives_a_set_2_student() {
    let dir = tempfile::tempdir().unwrap();
    let teacher =
        random_model_bytes(&Architecture::student().with_action_set(ActionSet::V2), 5).unwrap();
    let s = distill(
        &tiny_distill(ActionSet::V2),
        &teacher,
        &opts(dir.path()),
        &Silent,
    )
    .unwrap();
    assert!(s.collected.samples > 0);
    let bytes = std::fs::read(&s.student_path).unwrap();
    let model = Model::from_bytes_owned(&bytes).unwrap();
    assert_eq!(model.action_set(), ActionSet::V2);
    assert_eq!(model.architecture().d_model, 8);
    let d = model.decide(
        &Observation {
            own: own(),
            entities: &[],
        },
        &mut Scratch::new(),
    );
    assert!(d.fallback.is_none() && ActionSet::V2.contains(d.action));
    assert!(s.held_out.agreement.is_finite());
}
