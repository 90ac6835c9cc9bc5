//! Feature batches: the runtime's [`Features`] ⇄ the observation arrays of the Python API.
//!
//! A batch of `B` observations is a mapping of four float32 arrays, the ONNX graph's inputs:
//!
//! | key | shape | content |
//! |---|---|---|
//! | `own` | `(B, 13)` | own features |
//! | `entities` | `(B, 16, 10)` | entity rows; absent rows are zero |
//! | `kind` | `(B, 16)` | 0 = UAV, 1 = obstacle |
//! | `mask` | `(B, 16)` | 1 = row present, 0 = absent |
//!
//! Writing puts the featurizer's `n` rows first (UAVs, then obstacles), as the runtime holds
//! them; reading takes the present rows (`mask > 0.5`) in row order, so a batch written here
//! reads back into the same bits, and the network sees what `Model::decide` would.

use dsrnet_runtime::{EntityKind, Features, D_ENT, D_OWN, MAX_ENTITIES};
use numpy::prelude::*;
use numpy::{PyArray1, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyKeyError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The four arrays of a batch, flat and row-major.
#[derive(Debug, Default)]
pub struct FeatureBatch {
    own: Vec<f32>,
    entities: Vec<f32>,
    kind: Vec<f32>,
    mask: Vec<f32>,
    len: usize,
}

impl FeatureBatch {
    /// An empty batch with room for `capacity` observations.
    pub fn with_capacity(capacity: usize) -> Self {
        FeatureBatch {
            own: Vec::with_capacity(capacity * D_OWN),
            entities: Vec::with_capacity(capacity * MAX_ENTITIES * D_ENT),
            kind: Vec::with_capacity(capacity * MAX_ENTITIES),
            mask: Vec::with_capacity(capacity * MAX_ENTITIES),
            len: 0,
        }
    }

    /// Appends one featurized observation.
    pub fn push(&mut self, f: &Features) {
        self.own.extend_from_slice(&f.own);
        for j in 0..MAX_ENTITIES {
            let present = j < f.n_entities;
            if present {
                self.entities.extend_from_slice(&f.entities[j]);
            } else {
                self.entities.extend_from_slice(&[0.0; D_ENT]);
            }
            let obstacle = present && f.kinds[j] == EntityKind::Obstacle;
            self.kind.push(if obstacle { 1.0 } else { 0.0 });
            self.mask.push(if present { 1.0 } else { 0.0 });
        }
        self.len += 1;
    }

    /// The batch as a dict of numpy arrays (`own`, `entities`, `kind`, `mask`).
    pub fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let b = self.len;
        let d = PyDict::new(py);
        d.set_item("own", PyArray1::from_vec(py, self.own).reshape([b, D_OWN])?)?;
        d.set_item(
            "entities",
            PyArray1::from_vec(py, self.entities).reshape([b, MAX_ENTITIES, D_ENT])?,
        )?;
        d.set_item(
            "kind",
            PyArray1::from_vec(py, self.kind).reshape([b, MAX_ENTITIES])?,
        )?;
        d.set_item(
            "mask",
            PyArray1::from_vec(py, self.mask).reshape([b, MAX_ENTITIES])?,
        )?;
        Ok(d)
    }
}

/// `obs[key]` as a C-contiguous array of `T` (`dtype` its numpy name), converted by numpy
/// when it is not one; `expected` lists the keys for the error message.
pub fn array<'py, T: numpy::Element>(
    obs: &Bound<'py, PyAny>,
    key: &str,
    dtype: &str,
    expected: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    let py = obs.py();
    let item = obs.get_item(key).map_err(|_| {
        PyKeyError::new_err(format!(
            "the batch has no '{key}' array (expected keys {expected})"
        ))
    })?;
    let arr = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (item, dtype))
        .map_err(|e| PyValueError::new_err(format!("obs['{key}'] is not numeric: {e}")))?;
    arr.extract()
}

fn f32_array<'py>(obs: &Bound<'py, PyAny>, key: &str) -> PyResult<PyReadonlyArrayDyn<'py, f32>> {
    array(obs, key, "float32", "own, entities, kind, mask")
}

/// Checks that `arr` has shape `(batch, rest..)`; returns the batch size.
pub fn check_shape<T: numpy::Element>(
    arr: &PyReadonlyArrayDyn<'_, T>,
    key: &str,
    rest: &[usize],
) -> PyResult<usize> {
    let shape = arr.shape();
    if shape.len() != rest.len() + 1 || shape[1..] != *rest {
        let want: Vec<String> = core::iter::once("batch".to_string())
            .chain(rest.iter().map(usize::to_string))
            .collect();
        return Err(PyValueError::new_err(format!(
            "obs['{key}'] has shape {shape:?}; expected ({}) (stack single observations with \
             dsrnet.stack)",
            want.join(", ")
        )));
    }
    Ok(shape[0])
}

/// Reads a batch mapping (see the module docs) into the runtime's [`Features`].
pub fn read_batch(obs: &Bound<'_, PyAny>) -> PyResult<Vec<Features>> {
    let own = f32_array(obs, "own")?;
    let entities = f32_array(obs, "entities")?;
    let kind = f32_array(obs, "kind")?;
    let mask = f32_array(obs, "mask")?;
    let b = check_shape(&own, "own", &[D_OWN])?;
    let sizes = [
        check_shape(&entities, "entities", &[MAX_ENTITIES, D_ENT])?,
        check_shape(&kind, "kind", &[MAX_ENTITIES])?,
        check_shape(&mask, "mask", &[MAX_ENTITIES])?,
    ];
    if sizes.iter().any(|&s| s != b) {
        return Err(PyValueError::new_err(format!(
            "the batch sizes differ: own {b}, entities {}, kind {}, mask {}",
            sizes[0], sizes[1], sizes[2]
        )));
    }
    let (own, entities, kind, mask) = (
        slice(&own, "own")?,
        slice(&entities, "entities")?,
        slice(&kind, "kind")?,
        slice(&mask, "mask")?,
    );
    let mut out = Vec::with_capacity(b);
    for i in 0..b {
        let mut f = Features::default();
        f.own.copy_from_slice(&own[i * D_OWN..(i + 1) * D_OWN]);
        let mut n = 0;
        for j in 0..MAX_ENTITIES {
            let row = i * MAX_ENTITIES + j;
            // `> 0.5` as in the ONNX graph; NaN counts as absent there too.
            if mask[row] > 0.5 {
                f.entities[n].copy_from_slice(&entities[row * D_ENT..(row + 1) * D_ENT]);
                f.kinds[n] = if kind[row] > 0.5 {
                    EntityKind::Obstacle
                } else {
                    EntityKind::Uav
                };
                n += 1;
            }
        }
        f.n_entities = n;
        out.push(f);
    }
    Ok(out)
}

/// The elements of a contiguous array (true by construction: [`array`] makes it so).
pub fn slice<T: numpy::Element + Copy>(
    a: &PyReadonlyArrayDyn<'_, T>,
    key: &str,
) -> PyResult<Vec<T>> {
    a.as_slice()
        .map(<[T]>::to_vec)
        .map_err(|e| PyValueError::new_err(format!("obs['{key}']: {e}")))
}
