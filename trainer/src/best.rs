//! The best validation snapshot of a run: `best.dsr` (the agent network when validation
//! success was highest so far), `best.json` (when and how good) and `best.bin` (the whole
//! learner then, without replay, written by the training loop). Both are written
//! atomically; a resumed run reads `best.json` back so it only replaces the snapshot with a
//! better one. Validation uses its own seeds ([`crate::env::FIRST_VALIDATION_SEED`]), so
//! picking the best snapshot never looks at the benchmark's evaluation seeds.

use std::path::Path;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::checkpoint::write_atomic;
use crate::export::export_dsr;
use crate::nn::DsrNet;

/// File name of the best snapshot's model in a run directory.
pub const BEST_MODEL_FILE: &str = "best.dsr";
/// File name of the best snapshot's description in a run directory.
pub const BEST_INFO_FILE: &str = "best.json";
/// File name of the best snapshot's checkpoint (no replay) in a run directory: the source
/// for `transfer --from`.
pub const BEST_CHECKPOINT_FILE: &str = "best.bin";

/// When the best snapshot was taken and its validation figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BestSnapshot {
    /// Env steps of the run at the snapshot.
    pub env_steps: u64,
    /// Learner updates at the snapshot.
    pub updates: u64,
    /// Greedy validation success (share of UAVs).
    pub success: f64,
    /// Lower end of its Wilson 95 % interval.
    pub success_lo: f64,
    /// Upper end of its Wilson 95 % interval.
    pub success_hi: f64,
    /// Validation episodes behind the figure (per size).
    pub episodes: u32,
    /// The swarm sizes `success` is the mean over, in a run over several
    /// (`n_uavs_choices`; its bounds are then the means of the per-size bounds); empty, and
    /// left out of `best.json`, in a run at one size.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mean_over_n_uavs: Vec<usize>,
}

impl BestSnapshot {
    /// Reads `dir/best.json`; `None` when the run has no snapshot yet.
    pub fn load(dir: &Path) -> anyhow::Result<Option<Self>> {
        let path = dir.join(BEST_INFO_FILE);
        match std::fs::read(&path) {
            Ok(bytes) => serde_json::from_slice(&bytes)
                .map(Some)
                .with_context(|| format!("{} is not a best-snapshot record", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
        }
    }

    /// Whether `success` beats this snapshot (a first snapshot always counts).
    pub fn is_beaten_by(best: Option<&Self>, success: f64) -> bool {
        best.is_none_or(|b| success > b.success)
    }

    /// Writes `net` as `dir/best.dsr`, then this record as `dir/best.json`.
    pub fn save(&self, dir: &Path, net: &DsrNet) -> anyhow::Result<()> {
        export_dsr(net, &dir.join(BEST_MODEL_FILE))?;
        let path = dir.join(BEST_INFO_FILE);
        let json = serde_json::to_vec_pretty(self)?;
        write_atomic(&path, &json).with_context(|| format!("writing {}", path.display()))
    }
}
