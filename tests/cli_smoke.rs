//! `train`, `export` and `inspect` through the real binary on a tiny run: the flags override
//! the config file, the exported model is the one training left, and `inspect` describes
//! both files.

use std::path::Path;
use std::process::Command;

fn dsrnet(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_dsrnet"))
        .args(args)
        .output()
        .expect("running dsrnet");
    assert!(
        out.status.success(),
        "dsrnet {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn train_export_inspect_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("tiny.toml");
    // A d 8 network on 60-step episodes of the open corridor: seconds in a debug build.
    std::fs::write(
        &cfg,
        "exp_name = \"tiny\"\nscenario = \"pathway-v1-open\"\nn_uavs = 2\n\
         epsilon_anneal_steps = 400\nreplay_capacity_episodes = 6\nbatch_episodes = 3\n\
         learning_starts_episodes = 3\neval_every_steps = 250\neval_episodes = 2\n\
         checkpoint_every_steps = 0\nmax_episode_steps = 60\n\
         [agent]\nd_model = 8\nn_heads = 2\nmlp_hidden = [8]\n\
         [mixer]\nd_embed = 4\nd_mix = 4\n",
    )
    .unwrap();
    let run = dir.path().join("run");
    let said = dsrnet(&[
        "train",
        "--config",
        path(&cfg),
        "--uavs",
        "3",
        "--steps",
        "300",
        "--seed",
        "4",
        "--learner",
        "iddqn",
        "--out",
        path(&run),
        "--quiet",
    ]);
    assert!(said.starts_with("trained "), "{said}");
    // A resume continues the stored run to its stored budget (here already reached), not to
    // the default config's 500k env steps.
    let resumed = dsrnet(&["train", "--resume", "--out", path(&run), "--quiet"]);
    let steps = |s: &str| s.split(' ').nth(1).unwrap().to_owned();
    assert_eq!(steps(&resumed), steps(&said), "{resumed}");
    let refused = Command::new(env!("CARGO_BIN_EXE_dsrnet"))
        .args([
            "train",
            "--resume",
            "--out",
            path(&run),
            "--config",
            path(&cfg),
        ])
        .output()
        .unwrap();
    let why = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && why.contains("--config would not apply"),
        "{why}"
    );
    let again = dir.path().join("again.dsr");
    dsrnet(&[
        "export",
        "--checkpoint",
        path(&run.join("checkpoint.bin")),
        "--out",
        path(&again),
    ]);
    assert_eq!(
        std::fs::read(run.join("model.dsr")).unwrap(),
        std::fs::read(&again).unwrap()
    );
    let model = dsrnet(&["inspect", path(&again)]);
    assert!(model.contains("d_model 8"), "{model}");
    let ck = dsrnet(&["inspect", path(&run.join("checkpoint.bin"))]);
    assert!(
        ck.contains("3 UAVs") && ck.contains("Iddqn") && ck.contains("env steps"),
        "{ck}"
    );
}

/// `eval --first-seed` runs the episodes `first..first + episodes`: its CSV row is the one
/// the sim's own evaluation of those seeds gives, and differs from the benchmark seeds' row.
#[test]
fn eval_first_seed_runs_the_named_seeds() {
    use dsrnet_sim::baselines::Baseline;
    use dsrnet_sim::{evaluate_seeds, ScenarioConfig};

    let dir = tempfile::tempdir().unwrap();
    let rows = |first: &str| {
        let out = dir.path().join(format!("from{first}"));
        dsrnet(&[
            "eval",
            "--controller",
            "straight",
            "--uavs",
            "4",
            "--episodes",
            "3",
            "--first-seed",
            first,
            "--out",
            path(&out),
        ]);
        std::fs::read_to_string(out.join("metrics.csv")).unwrap()
    };
    let validation = rows("900000");
    let config = ScenarioConfig::pathway_v1();
    let mut ctl = Baseline::Straight.controller();
    let m = evaluate_seeds(&mut ctl, &config, 4, 900_000..900_003, |_| {}).unwrap();
    let expected = format!("{},{}", config.name, m.csv_row("straight"));
    assert_eq!(validation.lines().nth(1), Some(expected.as_str()));
    assert_ne!(validation, rows("0"));
}

/// Two models of one file name are told apart in the CSV by their folders.
#[test]
fn eval_names_same_stem_models_by_their_folders() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let student = root.join("models/pathway-v1/student.dsr");
    let other = dir.path().join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::copy(&student, other.join("student.dsr")).unwrap();
    let out = dir.path().join("eval");
    dsrnet(&[
        "eval",
        "--model",
        path(&student),
        "--model",
        path(&other.join("student.dsr")),
        "--model",
        path(&other.join("student.dsr")),
        "--uavs",
        "2",
        "--episodes",
        "1",
        "--out",
        path(&out),
    ]);
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let names: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(names, ["student", "other/student", "other/student'"]);
}
