//! `dsrnet.Policy`: a `.dsr` model deciding batches of feature vectors through the runtime.
//!
//! `decide` is `Model::decide` minus the featurizer (the batch already holds features):
//! the runtime's forward pass (`Model::q_values`, the default kernels), then the argmax with
//! the lowest index on ties, or `Hover` (0) when a Q-value is not finite — the runtime's
//! fallback. On features written by `_dsrnet.Env` it therefore decides exactly what
//! `Model::decide` decides on the raw observations.

use std::path::PathBuf;

use dsrnet_runtime::{Action, ActionSet, Model, Scratch};
use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::batch::read_batch;

/// A validated DSRNet policy (`dsrnet.Policy`).
#[pyclass(module = "dsrnet._dsrnet", name = "Policy")]
pub struct PyPolicy {
    pub(crate) model: Model<'static>,
    // Boxed: the scratch is ~23 KiB.
    pub(crate) scratch: Box<Scratch>,
    bytes: Vec<u8>,
    source: String,
    /// Decisions that fell back to hover because a Q-value was not finite.
    fallbacks: u64,
}

impl std::fmt::Debug for PyPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PyPolicy")
            .field("source", &self.source)
            .field("model", &self.model)
            .finish()
    }
}

/// The runtime's choice for `q`, one Q-value per action of `set`: the argmax, lowest index
/// on ties; hover when any is not finite.
pub fn choose(q: &[f32], set: ActionSet) -> (Action, bool) {
    if !q.iter().all(|v| v.is_finite()) {
        return (Action::Hover, true);
    }
    let mut best = 0;
    for (i, &v) in q.iter().enumerate().skip(1) {
        if v > q[best] {
            best = i;
        }
    }
    (set.action(best).unwrap_or(Action::Hover), false)
}

impl PyPolicy {
    fn from_dsr(bytes: Vec<u8>, source: String) -> PyResult<Self> {
        let model = Model::from_bytes_owned(&bytes)
            .map_err(|e| PyValueError::new_err(format!("loading model {source}: {e}")))?;
        Ok(PyPolicy {
            model,
            scratch: Box::new(Scratch::new()),
            bytes,
            source,
            fallbacks: 0,
        })
    }

    /// Q-values of every observation in `obs`, flat `(B * A)`, `A` = the model's actions.
    fn q_flat(&mut self, obs: &Bound<'_, PyAny>) -> PyResult<Vec<f32>> {
        let batch = read_batch(obs)?;
        let n_actions = self.model.action_set().len();
        let mut q = Vec::with_capacity(batch.len() * n_actions);
        for f in &batch {
            // The model's Q-values only, not the runtime buffer's zeros after them.
            q.extend_from_slice(&self.model.q_values(f, &mut self.scratch)[..n_actions]);
        }
        Ok(q)
    }
}

#[pymethods]
impl PyPolicy {
    /// Reads and validates a `.dsr` file (`OSError` when unreadable, `ValueError` with the
    /// runtime's reason when corrupt or unsupported).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let bytes = std::fs::read(&path)
            .map_err(|e| PyOSError::new_err(format!("reading {}: {e}", path.display())))?;
        Self::from_dsr(bytes, path.display().to_string())
    }

    /// Validates `.dsr` bytes.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        Self::from_dsr(data.to_vec(), "<bytes>".to_string())
    }

    /// Q-values `(B, n_actions)` float32 of a batch of observations (`own`, `entities`,
    /// `kind`, `mask`).
    fn q_values<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = self.q_flat(obs)?;
        let n_actions = self.model.action_set().len();
        let b = q.len() / n_actions;
        Ok(PyArray1::from_vec(py, q)
            .reshape([b, n_actions])?
            .into_any())
    }

    /// The action index `(B,)` int64 for each observation of the batch, as the runtime
    /// decides it.
    fn decide<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let q = self.q_flat(obs)?;
        let set = self.model.action_set();
        let mut actions = Vec::with_capacity(q.len() / set.len());
        for row in q.chunks_exact(set.len()) {
            let (a, fell_back) = choose(row, set);
            self.fallbacks += u64::from(fell_back);
            actions.push(a.index() as i64);
        }
        Ok(PyArray1::from_vec(py, actions))
    }

    /// This model as an ONNX graph (`ModelProto` bytes), written to `path` when given.
    #[pyo3(signature = (path = None))]
    fn to_onnx<'py>(
        &self,
        py: Python<'py>,
        path: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let onnx = dsrnet_onnx::export(&self.model)
            .map_err(|e| PyValueError::new_err(format!("exporting {}: {e}", self.source)))?;
        if let Some(p) = path {
            std::fs::write(&p, &onnx)
                .map_err(|e| PyOSError::new_err(format!("writing {}: {e}", p.display())))?;
        }
        Ok(PyBytes::new(py, &onnx))
    }

    /// The `.dsr` bytes this policy was loaded from.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.bytes)
    }

    /// Number of parameters.
    #[getter]
    fn param_count(&self) -> usize {
        self.model.param_count()
    }

    /// Token width `d`.
    #[getter]
    fn d_model(&self) -> u16 {
        self.model.architecture().d_model
    }

    /// Attention heads.
    #[getter]
    fn n_heads(&self) -> u16 {
        self.model.architecture().n_heads
    }

    /// MLP hidden widths.
    #[getter]
    fn mlp_hidden(&self) -> Vec<u16> {
        self.model.architecture().mlp_hidden.to_vec()
    }

    /// Number of actions the model chooses from (the width of `q_values`): 9 (action set 1,
    /// every shipped model) or 17 (set 2).
    #[getter]
    fn n_actions(&self) -> usize {
        self.model.action_set().len()
    }

    /// The version of the model's action set: 1 or 2 (`PathwayEnv(..., action_set=...)`).
    #[getter]
    fn action_set(&self) -> u16 {
        self.model.action_set().version()
    }

    /// Decisions so far that fell back to hover (a non-finite Q-value).
    #[getter]
    fn fallbacks(&self) -> u64 {
        self.fallbacks
    }

    fn __repr__(&self) -> String {
        let a = self.model.architecture();
        format!(
            "Policy('{}', d_model={}, n_heads={}, mlp_hidden={:?}, params={})",
            self.source,
            a.d_model,
            a.n_heads,
            a.mlp_hidden.as_slice(),
            self.model.param_count()
        )
    }
}
