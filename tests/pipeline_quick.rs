//! The whole method end to end with tiny budgets, through the real binary:
//! `dsrnet pipeline --quick` trains a teacher, runs the transfer study, distills, exports and
//! evaluates through the runtime. Checks every stage's output exists and is sane, that a
//! second invocation on the same folder reuses the finished runs instead of redoing them, and
//! that the planned path (`--plan`, each step its own `--step` process, `--report-only`)
//! writes the local executor's folder but for wall times.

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
    // The same episodes' crash tally: one row per policy and size.
    let crashes = read(&out.join("eval/crashes.csv"));
    assert_eq!(crashes.lines().count(), 1 + 4 * 2, "{crashes}");
    assert!(crashes.contains("pathway-v1,teacher,4,3,12,"), "{crashes}");
    let report = read(&out.join("report.md"));
    assert!(report.contains("What the crashed UAVs hit"), "{report}");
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

    // The shipped teacher is the pick among the last size's fine-tuned states, by its
    // recorded validation figures, and the report and the card say which.
    let pick: serde_json::Value = serde_json::from_str(&read(&out.join("pick/pick.json"))).unwrap();
    let candidates = pick["candidates"].as_array().unwrap();
    assert_eq!(candidates.len(), 2, "one run at N = 4, best and final");
    let means: Vec<f64> = candidates
        .iter()
        .map(|c| c["mean_success"].as_f64().unwrap())
        .collect();
    let picked = pick["picked"].as_u64().unwrap() as usize;
    assert!(means.iter().all(|&m| m <= means[picked]), "{pick}");
    let file = match candidates[picked]["snapshot"].as_str().unwrap() {
        "best" => "best.dsr",
        other => {
            assert_eq!(other, "final");
            "model.dsr"
        }
    };
    assert_eq!(
        std::fs::read(out.join("models/teacher.dsr")).unwrap(),
        std::fs::read(out.join("runs/transfer_n4_seed0").join(file)).unwrap()
    );
    assert!(read(&out.join("pick/metrics.csv")).contains("transfer_n4_seed0/best,3,2,"));
    assert!(report.contains("## Shipped teacher"), "{report}");
    let card = read(&out.join("models/teacher.MODEL_CARD.md"));
    assert!(card.contains("`transfer_n4_seed0`"), "{card}");

    // Again on the same folder: nothing is retrained, and the report keeps the recorded
    // wall times of the first invocation.
    let second = pipeline(&out);
    assert!(second.status.success());
    let log = String::from_utf8_lossy(&second.stderr);
    assert_eq!(log.matches(": already done").count(), 9, "{log}");
    let report = read(&out.join("report.md"));
    let tasks = report.split("## Tasks").nth(1).unwrap();
    assert_eq!(tasks.matches(" s |").count(), 9, "{tasks}");
}

/// Every file under `root` (relative paths) but the wall-time records, which depend on the
/// executor and the machine's load: `task_times.json` and `steps/`.
fn report_files(root: &Path) -> Vec<std::path::PathBuf> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            if rel == Path::new("task_times.json") || rel.starts_with("steps") {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(rel);
            }
        }
    }
    let mut out = Vec::new();
    walk(root, root, &mut out);
    out.sort();
    out
}

/// A report file as the executors must agree on it: wall times masked (the report's
/// invocation line and task-table times, the model cards' "Wall time … on" phrases), and
/// `distill/metrics.jsonl` sorted (the distillation's parallel fits append their lines in
/// the order they finish, which varies from run to run with either executor).
fn comparable(rel: &Path, bytes: Vec<u8>) -> Vec<u8> {
    let name = rel.to_string_lossy();
    if rel == Path::new("distill/metrics.jsonl") {
        let text = String::from_utf8(bytes).unwrap();
        let mut lines: Vec<&str> = text.lines().collect();
        lines.sort_unstable();
        return lines.join("\n").into_bytes();
    }
    if name != "report.md" && !name.ends_with(".MODEL_CARD.md") {
        return bytes;
    }
    let text = String::from_utf8(bytes).unwrap();
    let mut in_tasks = false;
    let mut out = String::new();
    for line in text.lines() {
        in_tasks |= line.starts_with("## Tasks");
        let masked = if line.contains("This invocation took") {
            "<invocation wall time>".to_string()
        } else if in_tasks && line.ends_with(" s |") {
            // `| task | 12 s |`: keep the task's name.
            let cut = line[..line.len() - 2].rfind("| ").unwrap();
            format!("{}<wall time>", &line[..cut])
        } else if let Some(start) = line.find("Wall time ") {
            let end = line[start..].find(" on ").map_or(line.len(), |e| start + e);
            format!("{}<wall time>{}", &line[..start], &line[end..])
        } else {
            line.to_string()
        };
        out.push_str(&masked);
        out.push('\n');
    }
    out.into_bytes()
}

fn dsrnet(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dsrnet"))
        .args(args)
        .output()
        .expect("running dsrnet")
}

#[test]
fn planned_steps_and_report_only_write_the_local_report() {
    let dir = tempfile::tempdir().unwrap();
    let local = dir.path().join("local");
    let planned = dir.path().join("planned");
    let plan_dir = dir.path().join("plan");
    let run = pipeline(&local);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );

    let (p, o) = (plan_dir.to_str().unwrap(), planned.to_str().unwrap());
    let planning = dsrnet(&["pipeline", "--quick", "--out", o, "--plan", p]);
    assert!(planning.status.success(), "{planning:?}");
    let plan: serde_json::Value = serde_json::from_str(&read(&plan_dir.join("plan.json"))).unwrap();
    assert_eq!(plan["format"], "dsrnet-pipeline-plan/1");
    let steps = plan["steps"].as_array().unwrap();
    // 7 training runs, the pick, the distillation, the report.
    assert_eq!(steps.len(), 10);
    assert!(read(&plan_dir.join("slurm.sh")).contains("--step"));

    // Before the steps have run, the report refuses and names what is missing.
    let early = dsrnet(&["pipeline", "--quick", "--out", o, "--report-only"]);
    assert!(!early.status.success());
    assert!(String::from_utf8_lossy(&early.stderr).contains("teacher_n2"));
    // A step whose dependency has not run says so.
    let early = dsrnet(&["pipeline", "--quick", "--out", o, "--step", "distill"]);
    assert!(!early.status.success());

    // Each step as its own process, in the plan's order, as a cluster engine would run them.
    for step in steps {
        let argv: Vec<&str> = step["argv"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap())
            .collect();
        assert_eq!(argv[0], "dsrnet");
        let r = dsrnet(&argv[1..]);
        assert!(
            r.status.success(),
            "{}: {}",
            step["id"],
            String::from_utf8_lossy(&r.stderr)
        );
    }
    // Every step that ran recorded its time, and the report shows it.
    let report = read(&planned.join("report.md"));
    let tasks = report.split("## Tasks").nth(1).unwrap();
    assert_eq!(tasks.matches(" s |").count(), 9, "{tasks}");

    let files = report_files(&local);
    assert_eq!(files, report_files(&planned));
    assert!(files.len() > 50, "{files:?}");
    for rel in &files {
        let a = comparable(rel, std::fs::read(local.join(rel)).unwrap());
        let b = comparable(rel, std::fs::read(planned.join(rel)).unwrap());
        assert!(a == b, "{} differs", rel.display());
    }
}
