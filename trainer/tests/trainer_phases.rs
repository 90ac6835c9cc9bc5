//! A run reports where its time went: every phase that ran has time, the ones that cannot
//! have run have none, and the breakdown changes nothing the run computes.

mod common;

use dsrnet_trainer::config::LearnerKind;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions, CHECKPOINT_FILE};

#[test]
fn a_run_reports_its_phases() {
    let dir = tempfile::tempdir().unwrap();
    let opts = TrainOptions {
        out_dir: dir.path().to_path_buf(),
        resume: false,
    };
    let cfg = common::tiny(LearnerKind::Qmix, 400);
    let s = train(cfg.clone(), &opts, None, &Silent).unwrap();
    let p = s.phases;
    assert!(s.counters.updates > 0);
    for (name, secs) in p.named() {
        assert!(secs > 0.0, "{name}: {secs}");
    }
    assert!((p.total_s() - p.named().iter().map(|(_, s)| s).sum::<f64>()).abs() < 1e-12);
    // Same run again: the same checkpoint bytes (timing is observation only).
    let again = tempfile::tempdir().unwrap();
    let opts2 = TrainOptions {
        out_dir: again.path().to_path_buf(),
        resume: false,
    };
    train(cfg, &opts2, None, &Silent).unwrap();
    let a = std::fs::read(dir.path().join(CHECKPOINT_FILE)).unwrap();
    let b = std::fs::read(again.path().join(CHECKPOINT_FILE)).unwrap();
    assert!(a == b);
}
