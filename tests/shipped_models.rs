//! Every model file shipped under `models/` loads with the current runtime and decides: a
//! format or featurizer change that would strand a shipped model fails here, not on a UAV.

use std::path::{Path, PathBuf};

use dsrnet_runtime::{Model, Observation, Scratch, StudentScratch};

fn dsr_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            dsr_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "dsr") {
            out.push(path);
        }
    }
}

#[test]
fn every_shipped_model_loads_and_decides() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut files = Vec::new();
    dsr_files(&root, &mut files);
    assert!(!files.is_empty(), "no .dsr files under {}", root.display());
    let (own, entities) = dsrnet_runtime::scenes::crowded(12);
    let obs = Observation {
        own,
        entities: &entities,
    };
    for path in &files {
        let bytes = std::fs::read(path).unwrap();
        let model = Model::from_bytes_owned(&bytes)
            .unwrap_or_else(|e| panic!("{} does not load: {e}", path.display()));
        let d = model.decide(&obs, &mut Scratch::new());
        assert!(d.fallback.is_none(), "{}: {:?}", path.display(), d.fallback);
        assert!(d.q.iter().all(|q| q.is_finite()), "{}", path.display());
        // A model small enough for the flight controller's scratch decides the same there.
        if model.fits_scratch::<16, 32>() {
            let small = model.decide(&obs, &mut StudentScratch::zeroed());
            assert_eq!(small.action, d.action, "{}", path.display());
        }
    }
    // The shipped student is the one that flies on the Cortex-M7: it must fit the
    // flight controller's scratch (d_model ≤ 16, hidden ≤ 32).
    let student = root.join("pathway-v1/student.dsr");
    if student.exists() {
        let model = Model::from_bytes_owned(&std::fs::read(&student).unwrap()).unwrap();
        assert!(
            model.fits_scratch::<16, 32>(),
            "shipped student too large for StudentScratch"
        );
    }
}
