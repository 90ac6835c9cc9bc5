//! The whole method end to end with tiny budgets, through the real binary:
//! `dsrnet pipeline --quick` trains a teacher, runs the transfer study, distills, exports and
//! evaluates through the runtime. Checks every stage's output exists and is sane, and that a
//! second invocation on the same folder reuses the finished runs instead of redoing them.

use std::path::Path;
use std::process::Command;

use dsrnet_runtime::{Model, Observation, Scratch};

fn pipeline(out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dsrnet"))
        .args(["pipeline", "--quick", "--out"])
        .arg(out)
        .output()
        .expect("running dsrnet pipeline")
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn quick_pipeline_writes_every_stage_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let first = pipeline(&out);
    assert!(
        first.status.success(),
        "pipeline failed: {}",
        String::from_utf8_lossy(&first.stderr)
    );

    // Training runs: teacher, transfer chain 2 -> 3 -> 4 and scratch twins, each with its
    // validation curve, a final checkpoint and an exported model.
    for run in [
        "teacher_n2",
        "transfer_n3_seed0",
        "transfer_n3_seed1",
        "transfer_n4_seed0",
        "scratch_n3_seed0",
        "scratch_n3_seed1",
        "scratch_n4_seed0",
    ] {
        let d = out.join("runs").join(run);
        for f in [
            "eval.csv",
            "checkpoint.bin",
            "model.dsr",
            "best.dsr",
            "best.json",
            "best.bin",
        ] {
            assert!(d.join(f).is_file(), "{run}/{f} missing");
        }
        // Curve from step 0 to the budget: at least the step-0 and one later evaluation.
        assert!(
            read(&d.join("eval.csv")).lines().count() >= 3,
            "{run} curve"
        );
    }
    let transfer_cfg = read(&out.join("runs/transfer_n4_seed0/config.toml"));
    assert!(transfer_cfg.contains("n_uavs = 4"), "{transfer_cfg}");

    // Both shipped models load with the runtime and decide on a crowded scene.
    let (own, entities) = dsrnet_runtime::scenes::crowded(12);
    for name in ["teacher", "student"] {
        let bytes = std::fs::read(out.join("models").join(format!("{name}.dsr"))).unwrap();
        let model = Model::from_bytes_owned(&bytes).unwrap();
        let d = model.decide(
            &Observation {
                own,
                entities: &entities,
            },
            &mut Scratch::new(),
        );
        assert!(d.fallback.is_none(), "{name}: {:?}", d.fallback);
        assert!(d.q.iter().all(|q| q.is_finite()));
    }

    // Each model has a card that names its size and carries its benchmark rows.
    for name in ["teacher", "student"] {
        let card = read(&out.join("models").join(format!("{name}.MODEL_CARD.md")));
        assert!(
            card.contains("## How it was made") && card.contains("parameters"),
            "{card}"
        );
        assert!(
            card.contains(&format!("{name} ")) && card.contains("orca"),
            "{card}"
        );
    }

    // The benchmark CSV has every policy at every size; the report has every section.
    let csv = read(&out.join("eval/metrics.csv"));
    for policy in ["teacher", "student", "orca", "straight"] {
        for n in [2, 4] {
            let row = format!("pathway-v1,{policy},{n},");
            assert!(csv.contains(&row), "no {row} in\n{csv}");
        }
    }
    let report = read(&out.join("report.md"));
    for section in [
        "## Teacher",
        "## Transfer vs scratch",
        "## Distillation",
        "## Benchmark",
    ] {
        assert!(report.contains(section), "report lacks {section}");
    }
    for svg in [
        "curves_teacher.svg",
        "curves_n3.svg",
        "curves_n4.svg",
        "eval/success.svg",
    ] {
        assert!(read(&out.join(svg)).starts_with("<svg"), "{svg}");
    }
    // The quick config has a final fit: both candidates are kept, the shipped student is
    // one of them, and the distillation report shows the validation choice.
    let distill_report = read(&out.join("distill/report.md"));
    assert!(
        distill_report.contains("## Final fit and the choice of the student"),
        "{distill_report}"
    );
    let shipped = std::fs::read(out.join("models/student.dsr")).unwrap();
    let candidates = ["student_dagger.dsr", "student_final_fit.dsr"]
        .map(|f| std::fs::read(out.join("distill").join(f)).unwrap());
    assert!(
        candidates.contains(&shipped),
        "student.dsr is neither candidate"
    );

    // Again on the same folder: nothing is retrained, and the report keeps the recorded
    // wall times of the first invocation.
    let second = pipeline(&out);
    assert!(second.status.success());
    let log = String::from_utf8_lossy(&second.stderr);
    assert_eq!(log.matches(": already done").count(), 8, "{log}");
    let report = read(&out.join("report.md"));
    let tasks = report.split("## Tasks").nth(1).unwrap();
    assert_eq!(tasks.matches(" s |").count(), 8, "{tasks}");
}
