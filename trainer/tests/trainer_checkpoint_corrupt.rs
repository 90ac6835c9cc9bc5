//! Corrupt or truncated checkpoints give a clear typed error, never a panic or a silent load.

mod common;

use dsrnet_trainer::checkpoint::{Checkpoint, CheckpointError};
use dsrnet_trainer::config::LearnerKind;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::{train, TrainOptions, CHECKPOINT_FILE};

#[test]
fn truncated_flipped_and_foreign_checkpoints_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let opts = TrainOptions {
        out_dir: dir.path().to_path_buf(),
        resume: false,
    };
    train(common::tiny(LearnerKind::Qmix, 250), &opts, None, &Silent).unwrap();
    let path = dir.path().join(CHECKPOINT_FILE);
    let good = std::fs::read(&path).unwrap();
    assert!(Checkpoint::from_bytes(&good).is_ok());

    let n = good.len();
    for cut in [0, 3, 8, 20, 23, 24, 25, n / 3, n / 2, n - 5, n - 1] {
        match Checkpoint::from_bytes(&good[..cut]) {
            Err(CheckpointError::Truncated { expected, found }) => {
                assert_eq!(found, cut as u64);
                assert!(expected > found);
            }
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
    for at in [0, 9, 13, 21, 30, n / 2, n - 1] {
        let mut bad = good.clone();
        bad[at] ^= 0x5a;
        let err = Checkpoint::from_bytes(&bad).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(
                err,
                CheckpointError::BadMagic { .. }
                    | CheckpointError::UnsupportedVersion { .. }
                    | CheckpointError::Truncated { .. }
                    | CheckpointError::TrailingBytes { .. }
                    | CheckpointError::ChecksumMismatch { .. }
            ),
            "flip at {at}: {msg}"
        );
    }
    // Payload corruption is caught by the CRC and says so.
    let mut bad = good.clone();
    bad[n / 2] ^= 1;
    let msg = Checkpoint::from_bytes(&bad).unwrap_err().to_string();
    assert!(msg.contains("corrupt") && msg.contains("CRC-32"), "{msg}");

    // Resuming from a truncated checkpoint fails with that message.
    std::fs::write(&path, &good[..n / 2]).unwrap();
    let err = train(
        common::tiny(LearnerKind::Qmix, 500),
        &TrainOptions {
            resume: true,
            ..opts
        },
        None,
        &Silent,
    )
    .unwrap_err();
    let msg = format!("{err:#}");
    assert!(msg.contains("truncated"), "{msg}");
}
