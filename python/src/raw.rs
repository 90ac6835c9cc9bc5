//! `dsrnet.featurize`: raw observations (what a UAV senses) → the observation batch.
//!
//! The raw format is the one `_dsrnet.Env.own_states()` and `raw_entities()` return, so
//! `featurize(env.own_states(), env.raw_entities())` is `env.features()`; a perception stack
//! that is not the sim fills the same arrays and gets the features the runtime would compute.

use dsrnet_runtime::{
    featurize as runtime_featurize, Entity, EntityKind, Features, Observation, OwnState,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::batch::{array, check_shape, slice, FeatureBatch};

const OWN_KEYS: &str = "vel_mps, goal_rel_m, wall_clearance_m, radius_m";
const ENTITY_KEYS: &str = "counts, kind, rel_pos_m, rel_vel_mps, radius_m";

/// Featurizes `B` raw observations: `own` holds `vel_mps (B, 3)`, `goal_rel_m (B, 3)`,
/// `wall_clearance_m (B, 6)`, `radius_m (B,)` (world frame, metres, m/s); `entities` holds
/// `counts (B,)` and, concatenated over the observations, `kind (M,)` (0 UAV, 1 obstacle),
/// `rel_pos_m (M, 3)`, `rel_vel_mps (M, 3)`, `radius_m (M,)`. Any number of entities per
/// observation: the featurizer keeps the nearest 8 of each kind. Raises `ValueError` with
/// the runtime's reason when an observation is unusable (NaN, out of range).
#[pyfunction]
pub fn featurize<'py>(
    py: Python<'py>,
    own: &Bound<'py, PyAny>,
    entities: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let vel = array::<f32>(own, "vel_mps", "float32", OWN_KEYS)?;
    let goal = array::<f32>(own, "goal_rel_m", "float32", OWN_KEYS)?;
    let walls = array::<f32>(own, "wall_clearance_m", "float32", OWN_KEYS)?;
    let radius = array::<f32>(own, "radius_m", "float32", OWN_KEYS)?;
    let b = check_shape(&vel, "vel_mps", &[3])?;
    let sizes = [
        check_shape(&goal, "goal_rel_m", &[3])?,
        check_shape(&walls, "wall_clearance_m", &[6])?,
        check_shape(&radius, "radius_m", &[])?,
    ];
    let counts = array::<i64>(entities, "counts", "int64", ENTITY_KEYS)?;
    let kind = array::<i64>(entities, "kind", "int64", ENTITY_KEYS)?;
    let pos = array::<f32>(entities, "rel_pos_m", "float32", ENTITY_KEYS)?;
    let evel = array::<f32>(entities, "rel_vel_mps", "float32", ENTITY_KEYS)?;
    let erad = array::<f32>(entities, "radius_m", "float32", ENTITY_KEYS)?;
    let n_counts = check_shape(&counts, "counts", &[])?;
    if sizes.iter().chain([&n_counts]).any(|&s| s != b) {
        return Err(PyValueError::new_err(format!(
            "the batch sizes differ: vel_mps {b}, goal_rel_m {}, wall_clearance_m {}, \
             radius_m {}, counts {n_counts}",
            sizes[0], sizes[1], sizes[2]
        )));
    }
    let m = check_shape(&kind, "kind", &[])?;
    let m_sizes = [
        check_shape(&pos, "rel_pos_m", &[3])?,
        check_shape(&evel, "rel_vel_mps", &[3])?,
        check_shape(&erad, "radius_m", &[])?,
    ];
    let counts = slice(&counts, "counts")?;
    let total: i64 = counts.iter().sum();
    if counts.iter().any(|&c| c < 0) || m_sizes.iter().any(|&s| s != m) || total != m as i64 {
        return Err(PyValueError::new_err(format!(
            "entities: counts must be non-negative and sum to the rows of kind, rel_pos_m, \
             rel_vel_mps and radius_m (counts sum to {total}; rows {m}, {}, {}, {})",
            m_sizes[0], m_sizes[1], m_sizes[2]
        )));
    }
    let (vel, goal, walls, radius) = (
        slice(&vel, "vel_mps")?,
        slice(&goal, "goal_rel_m")?,
        slice(&walls, "wall_clearance_m")?,
        slice(&radius, "radius_m")?,
    );
    let (kind, pos, evel, erad) = (
        slice(&kind, "kind")?,
        slice(&pos, "rel_pos_m")?,
        slice(&evel, "rel_vel_mps")?,
        slice(&erad, "radius_m")?,
    );
    let three = |v: &[f32], i: usize| [v[3 * i], v[3 * i + 1], v[3 * i + 2]];
    let mut batch = FeatureBatch::with_capacity(b);
    let mut features = Features::default();
    let mut ents: Vec<Entity> = Vec::new();
    let mut start = 0usize;
    for i in 0..b {
        let own = OwnState {
            vel_mps: three(&vel, i),
            goal_rel_m: three(&goal, i),
            wall_clearance_m: core::array::from_fn(|k| walls[6 * i + k]),
            radius_m: radius[i],
        };
        let end = start + counts[i] as usize;
        ents.clear();
        for j in start..end {
            let kind = match kind[j] {
                0 => EntityKind::Uav,
                1 => EntityKind::Obstacle,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "entity {j}: kind {other}; supported kinds are 0 (UAV) and 1 (obstacle)"
                    )))
                }
            };
            ents.push(Entity {
                kind,
                rel_pos_m: three(&pos, j),
                rel_vel_mps: three(&evel, j),
                radius_m: erad[j],
            });
        }
        start = end;
        let obs = Observation {
            own,
            entities: &ents,
        };
        runtime_featurize(&obs, &mut features).map_err(|reason| {
            PyValueError::new_err(format!("observation {i} cannot be featurized: {reason}"))
        })?;
        batch.push(&features);
    }
    batch.into_dict(py)
}
