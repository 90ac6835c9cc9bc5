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
