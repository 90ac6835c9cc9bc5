//! The whole `dsrnet distill` on tiny budgets with a random-weight teacher: the student file
//! loads and decides in the runtime, agreement is well above chance, the report and log are
//! written, and the DAgger rounds label student-flown states with the teacher.

use dsrnet_runtime::{random_model_bytes, Architecture, Model, Observation, OwnState, Scratch};
use dsrnet_trainer::config::Scenario;
use dsrnet_trainer::controller::argmax;
use dsrnet_trainer::distill::collect::{collect, Behaviour, CollectPlan};
use dsrnet_trainer::distill::{
    distill, Dataset, DistillConfig, DistillLoss, DistillOptions, FinalFit, FitStart, Teacher,
};
use dsrnet_trainer::nn::{DsrNet, DsrNetConfig};
use dsrnet_trainer::progress::Silent;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Options for a run into `<dir>/run` of the random teacher of seed 3.
fn run_opts(dir: &std::path::Path, compare_losses: bool) -> DistillOptions {
    DistillOptions {
        out_dir: dir.join("run"),
        compare_losses,
        teacher_name: "random teacher (seed 3)".into(),
        jobs: 2,
    }
}

fn tiny_cfg() -> DistillConfig {
    DistillConfig {
        exp_name: "smoke".into(),
        scenario: Scenario::PathwayV1,
        uavs: vec![2, 4],
        rounds: 2,
        steps_per_round: 60,
        max_episode_steps: 20,
        epochs_per_round: 15,
        batch_size: 32,
        lr: 3e-3,
        eval_episodes: 2,
        dataset_capacity: 2000,
        holdout_fraction: 0.3,
        student: DsrNetConfig {
            d_model: 8,
            n_heads: 2,
            mlp_hidden: vec![16],
            attention: dsrnet_runtime::Attention::Shared,
            action_set: dsrnet_runtime::ActionSet::V1,
        },
        ..DistillConfig::default()
    }
}

#[test]
fn distill_command_on_a_random_teacher() {
    let dir = tempfile::tempdir().unwrap();
    let teacher = random_model_bytes(&Architecture::teacher(), 3).unwrap();
    let opts = run_opts(dir.path(), true);
    let s = distill(&tiny_cfg(), &teacher, &opts, &Silent).unwrap();
    eprintln!(
        "samples {}, agreement held out {:.3} ({} samples), train {:.3} ({} samples), compare {:?}",
        s.collected.samples,
        s.held_out.agreement,
        s.held_out.samples,
        s.train.agreement,
        s.train.samples,
        s.compare
            .iter()
            .map(|c| (c.loss, c.agreement))
            .collect::<Vec<_>>()
    );
    assert_eq!(
        s.params,
        (
            53_065,
            8 * 13 + 8 + 2 * 88 + 4 * 64 + 3 * 8 + 16 * 16 + 16 + 9 * 16 + 9
        )
    );
    // A random teacher is a fixed function of the features; the tiny student fits it well
    // above chance (1/9) on the training distribution.
    assert!(
        s.train.agreement > 0.6,
        "train agreement {}",
        s.train.agreement
    );
    assert!(
        s.collected.student_actions > 0,
        "round 1 never let the student fly"
    );
    assert_eq!(s.eval.len(), 2);
    assert_eq!(s.compare.len(), 3);
    // The exported student loads and decides through the runtime.
    let bytes = std::fs::read(&s.student_path).unwrap();
    let model = Model::from_bytes_owned(&bytes).unwrap();
    let own = OwnState {
        vel_mps: [1.0, 0.0, 0.0],
        goal_rel_m: [20.0, 0.0, 0.5],
        wall_clearance_m: [3.0, 37.0, 6.0, 6.0, 2.0, 4.0],
        radius_m: 0.2,
    };
    let d = model.decide(&Observation { own, entities: &[] }, &mut Scratch::new());
    assert!(d.fallback.is_none() && d.q.iter().all(|q| q.is_finite()));
    let report = std::fs::read_to_string(&s.report_path).unwrap();
    for needle in [
        "53065",
        "Action agreement",
        "teacher success",
        "Loss comparison",
        "| nll |",
    ] {
        assert!(report.contains(needle), "report lacks {needle}:\n{report}");
    }
    let log = std::fs::read_to_string(dir.path().join("run/metrics.jsonl")).unwrap();
    assert!(log.contains("\"distill/loss\"") && log.contains("\"distill/agreement\""));
    for f in [
        "student_kl.dsr",
        "student_nll.dsr",
        "student_mse.dsr",
        "config.toml",
    ] {
        assert!(dir.path().join("run").join(f).exists(), "{f} missing");
    }
}

#[test]
fn dagger_rounds_label_student_states_with_the_teacher() {
    let teacher_bytes = random_model_bytes(&Architecture::student(), 5).unwrap();
    let mut teacher = Teacher::from_bytes(&teacher_bytes).unwrap();
    let student =
        DsrNet::init(&DsrNetConfig::student(), &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    let mut dataset = Dataset::new(100, 0.0, ChaCha8Rng::seed_from_u64(2));
    let scenario = dsrnet_sim::ScenarioConfig::pathway_v1();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let plan = CollectPlan {
        scenario: &scenario,
        n_uavs: 4,
        env_steps: 50,
    };
    let behaviour = Behaviour {
        student: Some(&student),
        beta: 0.5,
    };
    let mut seeds = Vec::new();
    let stats = collect(
        &mut teacher,
        behaviour,
        plan,
        |k| {
            seeds.push(1_000_000 + k);
            1_000_000 + k
        },
        &mut rng,
        &mut dataset,
    )
    .unwrap();
    assert_eq!(stats.env_steps, 50);
    assert!(seeds.iter().all(|&s| s >= 1_000_000));
    let total = stats.teacher_actions + stats.student_actions;
    assert_eq!(total, stats.samples);
    // β = 0.5 over ~200 decisions: both policies fly a fair share.
    assert!(
        stats.student_actions * 4 > total && stats.teacher_actions * 4 > total,
        "{stats:?}"
    );
    // Bounded: the reservoir keeps 100 of the ~200 samples; every label is the teacher's.
    assert!(stats.samples > 100);
    assert_eq!(dataset.train.len(), 100);
    for s in dataset.train.items() {
        assert_eq!(s.q_teacher, teacher.q_values(&s.features));
    }
}

#[test]
fn shipped_distill_configs_parse_and_validate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    for name in ["distill.toml", "distill-smoke.toml"] {
        let c = DistillConfig::from_toml_file(&dir.join(name)).unwrap();
        c.validate().unwrap();
    }
    let c = DistillConfig::from_toml_file(&dir.join("distill.toml")).unwrap();
    assert_eq!(
        c,
        DistillConfig::default(),
        "distill.toml documents the defaults"
    );
}

#[test]
fn final_fit_is_chosen_on_validation_worlds_and_reuses_the_comparison_run() {
    let dir = tempfile::tempdir().unwrap();
    let teacher = random_model_bytes(&Architecture::teacher(), 3).unwrap();
    let mut cfg = tiny_cfg();
    cfg.epochs_per_round = 4;
    // The same loss and epoch count as the comparison's KL student: one run serves both.
    cfg.final_fit = Some(FinalFit {
        loss: DistillLoss::Kl,
        epochs: cfg.rounds * cfg.epochs_per_round,
        selection_episodes: 2,
        ..FinalFit::default()
    });
    let opts = run_opts(dir.path(), true);
    let s = distill(&cfg, &teacher, &opts, &Silent).unwrap();
    let run = dir.path().join("run");
    let read = |f: &str| std::fs::read(run.join(f)).unwrap();
    assert_eq!(read("student_final_fit.dsr"), read("student_kl.dsr"));
    assert_ne!(read("student_dagger.dsr"), read("student_final_fit.dsr"));
    let sel = s.selection.expect("a final fit makes a selection");
    assert_eq!(sel.names.len(), 2);
    assert_eq!(sel.rows.len(), cfg.uavs.len());
    assert_eq!(sel.chosen, argmax(&sel.scores));
    let chosen_file = ["student_dagger.dsr", "student_final_fit.dsr"][sel.chosen];
    assert_eq!(read("student.dsr"), read(chosen_file));
    let report = std::fs::read_to_string(&s.report_path).unwrap();
    assert!(
        report.contains("## Final fit and the choice of the student") && report.contains("Chosen:"),
        "{report}"
    );
    let log = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    assert!(log.contains("\"final_fit\"") && log.contains("\"selection\""));
}

#[test]
fn final_fit_from_the_dagger_student_continues_its_weights() {
    let dir = tempfile::tempdir().unwrap();
    let teacher = random_model_bytes(&Architecture::teacher(), 3).unwrap();
    let mut cfg = tiny_cfg();
    cfg.epochs_per_round = 4;
    cfg.eval_episodes = 0;
    cfg.final_fit = Some(FinalFit {
        loss: DistillLoss::Nll,
        epochs: 3,
        selection_episodes: 1,
        start: FitStart::Dagger,
        lr_end: Some(1e-5),
        ..FinalFit::default()
    });
    let opts = run_opts(dir.path(), false);
    let s = distill(&cfg, &teacher, &opts, &Silent).unwrap();
    let run = dir.path().join("run");
    let load = |f: &str| {
        let bytes = std::fs::read(run.join(f)).unwrap();
        Model::from_bytes_owned(&bytes).unwrap()
    };
    // The fit trained on (its Q-values moved) and is named for where it started.
    let (dagger, fit) = (load("student_dagger.dsr"), load("student_final_fit.dsr"));
    let own = OwnState {
        vel_mps: [1.0, 0.0, 0.0],
        goal_rel_m: [20.0, 0.0, 0.5],
        wall_clearance_m: [3.0, 37.0, 6.0, 6.0, 2.0, 4.0],
        radius_m: 0.2,
    };
    let obs = Observation { own, entities: &[] };
    let (qd, qf) = (
        dagger.decide(&obs, &mut Scratch::new()).q,
        fit.decide(&obs, &mut Scratch::new()).q,
    );
    assert_ne!(qd, qf, "the fit did not train");
    let sel = s.selection.unwrap();
    assert!(
        sel.names[1].contains("DAgger + 3 epochs"),
        "{:?}",
        sel.names
    );
    let report = std::fs::read_to_string(&s.report_path).unwrap();
    assert!(report.contains("falling linearly from"), "{report}");
}

#[test]
fn several_final_fit_candidates_compete_and_threads_change_no_byte() {
    let teacher = random_model_bytes(&Architecture::teacher(), 3).unwrap();
    let mut cfg = tiny_cfg();
    cfg.epochs_per_round = 3;
    cfg.eval_episodes = 0;
    let fit = FinalFit {
        loss: DistillLoss::Kl,
        epochs: 3,
        selection_episodes: 2,
        lr_end: Some(1e-4),
        ..FinalFit::default()
    };
    let run = |candidates: u32, jobs: usize| {
        let dir = tempfile::tempdir().unwrap();
        let cfg = DistillConfig {
            final_fit: Some(FinalFit { candidates, ..fit }),
            ..cfg.clone()
        };
        let opts = DistillOptions {
            jobs,
            ..run_opts(dir.path(), false)
        };
        let s = distill(&cfg, &teacher, &opts, &Silent).unwrap();
        (dir, s)
    };
    let (one_dir, _) = run(1, 1);
    let (serial_dir, serial) = run(3, 1);
    let (parallel_dir, parallel) = run(3, 3);
    let read = |dir: &tempfile::TempDir, f: &str| std::fs::read(dir.path().join("run").join(f));
    let files = [
        "student.dsr",
        "student_dagger.dsr",
        "student_final_fit.dsr",
        "student_final_fit_1.dsr",
        "student_final_fit_2.dsr",
    ];
    for f in files {
        let serial_bytes = read(&serial_dir, f).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(serial_bytes, read(&parallel_dir, f).unwrap(), "{f}");
    }
    assert_eq!(serial.selection, parallel.selection);
    // Candidate 0 is the one-candidate run's fit; the others start from other seeds.
    assert_eq!(
        read(&one_dir, "student_final_fit.dsr").unwrap(),
        read(&serial_dir, "student_final_fit.dsr").unwrap()
    );
    assert!(read(&one_dir, "student_final_fit_1.dsr").is_err());
    let fit0 = read(&serial_dir, "student_final_fit.dsr").unwrap();
    assert_ne!(fit0, read(&serial_dir, "student_final_fit_1.dsr").unwrap());
    assert_ne!(fit0, read(&serial_dir, "student_final_fit_2.dsr").unwrap());
    let sel = serial.selection.unwrap();
    assert_eq!(sel.names.len(), 4, "{:?}", sel.names);
    assert!(sel.names[3].ends_with("#2"), "{:?}", sel.names);
    assert!(sel.rows.iter().all(|r| r.candidates.len() == 4));
    assert_eq!(sel.chosen, argmax(&sel.scores));
    let chosen = [files[1], files[2], files[3], files[4]][sel.chosen];
    assert_eq!(
        read(&serial_dir, "student.dsr").unwrap(),
        read(&serial_dir, chosen).unwrap()
    );
    let report = std::fs::read_to_string(&serial.report_path).unwrap();
    assert!(report.contains("3 fresh students"), "{report}");
    let log = std::fs::read_to_string(serial_dir.path().join("run/metrics.jsonl")).unwrap();
    assert!(log.contains("\"final_fit_2\""), "{log}");
}
