//! `dsrnet._dsrnet`: the Rust half of the `dsrnet` Python package.
//!
//! Thin bindings over the workspace crates, so Python flies exactly what Rust flies:
//! - [`env::PyEnv`] (`_dsrnet.Env`): the sim's `Env` with the runtime's feature vectors as
//!   numpy arrays; `dsrnet.PathwayEnv` wraps it as a PettingZoo `ParallelEnv`.
//! - [`policy::PyPolicy`] (`dsrnet.Policy`): a `.dsr` model deciding batches of feature
//!   vectors through `Model::q_values` (the runtime's forward pass and argmax).
//! - [`evaluate::evaluate`]: the benchmark metrics of a policy, a baseline or a Python
//!   callable, with Wilson 95 % intervals.
//! - [`export_onnx`]: the `dsrnet-onnx` graph of a model.
//! - [`raw::featurize`]: raw observations (own state, sensed entities) → features.
//!
//! Every failure the runtime or the sim reports (a corrupt model, a wrong shape, an
//! unsupported swarm size) becomes a Python exception carrying that message.
#![forbid(unsafe_code)]

mod batch;
mod env;
mod evaluate;
mod policy;
mod raw;

use std::path::PathBuf;

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// The ONNX graph (`ModelProto` bytes) of the `.dsr` model at `model_path`, also written to
/// `out_path` when given.
#[pyfunction]
#[pyo3(signature = (model_path, out_path = None))]
fn export_onnx<'py>(
    py: Python<'py>,
    model_path: PathBuf,
    out_path: Option<PathBuf>,
) -> PyResult<Bound<'py, PyBytes>> {
    let dsr = std::fs::read(&model_path)
        .map_err(|e| PyOSError::new_err(format!("reading {}: {e}", model_path.display())))?;
    let onnx = dsrnet_onnx::export_dsr(&dsr)
        .map_err(|e| PyValueError::new_err(format!("exporting {}: {e}", model_path.display())))?;
    if let Some(out) = out_path {
        std::fs::write(&out, &onnx)
            .map_err(|e| PyOSError::new_err(format!("writing {}: {e}", out.display())))?;
    }
    Ok(PyBytes::new(py, &onnx))
}

#[pymodule]
fn _dsrnet(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::PyEnv>()?;
    m.add_class::<policy::PyPolicy>()?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(export_onnx, m)?)?;
    m.add_function(wrap_pyfunction!(raw::featurize, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // Action set 1's count, the default of every env and every shipped model; a policy's
    // own is `Policy.n_actions`.
    m.add("N_ACTIONS", dsrnet_runtime::ActionSet::V1.len())?;
    m.add("MAX_ACTIONS", dsrnet_runtime::MAX_ACTIONS)?;
    m.add("MAX_ENTITIES", dsrnet_runtime::MAX_ENTITIES)?;
    m.add("D_OWN", dsrnet_runtime::D_OWN)?;
    m.add("D_ENT", dsrnet_runtime::D_ENT)?;
    m.add("GLOBAL_STATE_DIM", dsrnet_sim::GLOBAL_STATE_DIM)?;
    m.add("MAX_UAVS", dsrnet_sim::MAX_UAVS)?;
    // Every action of the largest set; set 1's are the first nine (an index names the same
    // action in both sets).
    let actions: Vec<String> = dsrnet_runtime::ActionSet::V2
        .actions()
        .iter()
        .map(|a| format!("{a:?}"))
        .collect();
    m.add("ACTION_NAMES", actions)?;
    Ok(())
}
