//! A loaded, validated model and the decision it makes for one observation.

use core::fmt;

use crate::action::{Action, ActionSet, MAX_ACTIONS};
use crate::arch::{Architecture, MAX_TENSORS};
use crate::featurize::{featurize, FallbackReason, Features};
use crate::format::header;
use crate::format::validate::{validate, TensorRange, Validated};
use crate::format::{LoadError, ModelSpec};
use crate::forward::{forward, Dims, Weights};
use crate::kernels::{Blocked, Kernels};
use crate::observation::Observation;
use crate::scratch::Scratch;

/// Where the weights live.
enum Storage<'a> {
    /// In the loaded bytes themselves (no copy).
    InPlace(&'a [f32]),
    /// Copied into a caller buffer.
    Copied(&'a [f32]),
    /// On the heap, owned by the model.
    #[cfg(feature = "alloc")]
    Owned(alloc::vec::Vec<f32>),
}

/// A validated DSRNet policy, ready to decide.
///
/// Everything is checked once, at load; afterwards [`Model::decide`] cannot fail, allocate
/// or panic. Three ways to load:
/// - [`Model::from_bytes`]: weights used **in place**, no copy (flash on a microcontroller).
///   Needs the tensor data 4-byte aligned in memory (true when the file starts at a
///   4-aligned address) and a little-endian target.
/// - [`Model::from_bytes_in`]: weights copied into a caller buffer of
///   [`Model::required_buffer_len`] f32s; any alignment, any endianness.
/// - `Model::from_bytes_owned` (feature `alloc`): weights copied to the heap.
pub struct Model<'a> {
    spec: ModelSpec,
    dims: Dims,
    ranges: [TensorRange; MAX_TENSORS],
    storage: Storage<'a>,
}

/// What the policy decided for one observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    /// The action to fly: the argmax of the model's Q-values (lowest index on ties), always
    /// one of [`Decision::action_set`]'s, or [`Action::Hover`] on a fallback.
    pub action: Action,
    /// The Q-values in the first [`ActionSet::len`] entries ([`Decision::q_values`]),
    /// indexed like [`ActionSet::actions`]; the entries after them are zero. All zero when
    /// the input was rejected; the (non-finite) network output on
    /// [`FallbackReason::NonFiniteOutput`].
    pub q: [f32; MAX_ACTIONS],
    /// The model's action set: how many entries of `q` are its.
    pub action_set: ActionSet,
    /// Why the safe action was returned instead of the policy's, if it was.
    pub fallback: Option<FallbackReason>,
}

impl Decision {
    fn fallback(reason: FallbackReason, action_set: ActionSet, q: [f32; MAX_ACTIONS]) -> Self {
        Decision {
            action: Action::Hover,
            q,
            action_set,
            fallback: Some(reason),
        }
    }

    /// The model's Q-values, one per action of [`Decision::action_set`].
    pub fn q_values(&self) -> &[f32] {
        self.q.get(..self.action_set.len()).unwrap_or(&self.q)
    }
}

/// Index of the largest value, the lowest index on ties (the input is finite).
fn argmax(q: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in q.iter().enumerate().skip(1) {
        if v > q[best] {
            best = i;
        }
    }
    best
}

impl<'a> Model<'a> {
    fn assemble(v: Validated, storage: Storage<'a>) -> Self {
        Model {
            dims: Dims::new(&v.spec.architecture),
            spec: v.spec,
            ranges: v.ranges,
            storage,
        }
    }

    /// Validates `bytes` and uses its tensors in place, without copying.
    ///
    /// Fails with [`LoadError::UnalignedData`] when the tensor data is not 4-byte aligned in
    /// memory and with [`LoadError::InPlaceUnsupported`] on big-endian targets; use
    /// [`Model::from_bytes_in`] or [`Model::from_bytes_or_copy`] then.
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Self, LoadError> {
        let v = validate(bytes)?;
        let data = bytes
            .get(v.data_start..v.data_start + 4 * v.data_len_elems)
            .unwrap_or_default();
        let weights = in_place(data)?;
        Ok(Self::assemble(v, Storage::InPlace(weights)))
    }

    /// Validates `bytes` and copies its tensors into `buffer`, which must hold at least
    /// [`Model::required_buffer_len`] elements; `bytes` may be dropped afterwards.
    pub fn from_bytes_in(bytes: &[u8], buffer: &'a mut [f32]) -> Result<Self, LoadError> {
        let v = validate(bytes)?;
        let n = v.data_len_elems;
        let found = buffer.len();
        let Some(dst) = buffer.get_mut(..n) else {
            return Err(LoadError::BufferTooSmall { expected: n, found });
        };
        let data = bytes
            .get(v.data_start..v.data_start + 4 * n)
            .unwrap_or_default();
        copy_le(data, dst);
        let weights: &'a [f32] = dst;
        Ok(Self::assemble(v, Storage::Copied(weights)))
    }

    /// In place when possible ([`Model::from_bytes`]), copied into `buffer` otherwise.
    pub fn from_bytes_or_copy(bytes: &'a [u8], buffer: &'a mut [f32]) -> Result<Self, LoadError> {
        match Self::from_bytes(bytes) {
            Err(LoadError::UnalignedData { .. } | LoadError::InPlaceUnsupported) => {
                Self::from_bytes_in(bytes, buffer)
            }
            other => other,
        }
    }

    /// Number of f32 elements [`Model::from_bytes_in`] needs, from the header alone.
    pub fn required_buffer_len(bytes: &[u8]) -> Result<usize, LoadError> {
        Ok((header::parse(bytes)?.data_len / 4) as usize)
    }

    /// The file's spec: architecture, versions, tensor table.
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// The network's sizes.
    pub fn architecture(&self) -> &Architecture {
        &self.spec.architecture
    }

    /// The actions the model chooses from (its Q-values are indexed like
    /// [`ActionSet::actions`]).
    pub fn action_set(&self) -> ActionSet {
        self.spec.architecture.action_set()
    }

    /// Number of parameters.
    pub fn param_count(&self) -> usize {
        self.spec.architecture.param_count()
    }

    /// True when the weights are read from the loaded bytes themselves (no copy).
    pub fn is_in_place(&self) -> bool {
        matches!(self.storage, Storage::InPlace(_))
    }

    /// All weights, in file order.
    fn data(&self) -> &[f32] {
        match &self.storage {
            Storage::InPlace(w) | Storage::Copied(w) => w,
            #[cfg(feature = "alloc")]
            Storage::Owned(w) => w,
        }
    }

    /// The named tensor (row-major), or `None` when the architecture has no such tensor.
    pub fn tensor(&self, name: &str) -> Option<&[f32]> {
        let i = self
            .spec
            .architecture
            .expected_tensors()
            .iter()
            .position(|t| t.name == name)?;
        let r = self.ranges.get(i)?;
        self.data().get(r.start as usize..r.end() as usize)
    }

    pub(crate) fn weights(&self) -> Weights<'_> {
        Weights::resolve(self.data(), &self.ranges, self.dims.n_mlp)
    }

    pub(crate) fn dims(&self) -> &Dims {
        &self.dims
    }

    /// Whether working memory for `d_model <= max_d_model` and MLP widths `<= max_hidden`
    /// holds this model (check once at load; see [`Model::fits_scratch`]).
    pub fn fits(&self, max_d_model: usize, max_hidden: usize) -> bool {
        self.dims.fits(max_d_model, max_hidden)
    }

    /// Whether a [`Scratch<D, H>`] holds this model; when not, [`Model::decide`] with it
    /// always falls back to [`Action::Hover`] ([`FallbackReason::ScratchTooSmall`]).
    pub fn fits_scratch<const D: usize, const H: usize>(&self) -> bool {
        self.fits(D, H)
    }

    /// Featurizes `obs`, runs the network and picks the action ([`Blocked`] kernels).
    ///
    /// Never fails, allocates or panics: unusable input (non-finite, out of range), a
    /// `scratch` too small for the model or a non-finite network output gives
    /// [`Action::Hover`] with the reason in `fallback`.
    pub fn decide<const D: usize, const H: usize>(
        &self,
        obs: &Observation<'_>,
        scratch: &mut Scratch<D, H>,
    ) -> Decision {
        self.decide_with::<Blocked, D, H>(obs, scratch)
    }

    /// [`Model::decide`] on the kernel backend `K`.
    pub fn decide_with<K: Kernels, const D: usize, const H: usize>(
        &self,
        obs: &Observation<'_>,
        scratch: &mut Scratch<D, H>,
    ) -> Decision {
        let set = self.action_set();
        if !self.fits_scratch::<D, H>() {
            return Decision::fallback(FallbackReason::ScratchTooSmall, set, [0.0; MAX_ACTIONS]);
        }
        if let Err(reason) = featurize(obs, &mut scratch.features) {
            return Decision::fallback(reason, set, [0.0; MAX_ACTIONS]);
        }
        let q = forward::<K, D, H>(
            &self.weights(),
            &self.dims,
            &scratch.features,
            &mut scratch.buffers,
        );
        // The model's actions only: the zeros after them are no Q-values.
        let q_model = q.get(..set.len()).unwrap_or(&q);
        if !q_model.iter().all(|v| v.is_finite()) {
            return Decision::fallback(FallbackReason::NonFiniteOutput, set, q);
        }
        Decision {
            // `argmax` is below `set.len()`, so `action` always succeeds.
            action: set.action(argmax(q_model)).unwrap_or(Action::Hover),
            q,
            action_set: set,
            fallback: None,
        }
    }

    /// Q-values for already featurized input ([`Blocked`] kernels); for parity tests and
    /// trainers. The first [`Model::action_set`]`.len()` entries are the model's, the rest
    /// zero. Rows beyond [`crate::MAX_ENTITIES`] are ignored; non-finite features give
    /// non-finite Q-values, and so does a `scratch` the model does not fit (all NaN).
    pub fn q_values<const D: usize, const H: usize>(
        &self,
        features: &Features,
        scratch: &mut Scratch<D, H>,
    ) -> [f32; MAX_ACTIONS] {
        self.q_values_with::<Blocked, D, H>(features, scratch)
    }

    /// [`Model::q_values`] on the kernel backend `K`.
    pub fn q_values_with<K: Kernels, const D: usize, const H: usize>(
        &self,
        features: &Features,
        scratch: &mut Scratch<D, H>,
    ) -> [f32; MAX_ACTIONS] {
        if !self.fits_scratch::<D, H>() {
            return [f32::NAN; MAX_ACTIONS];
        }
        forward::<K, D, H>(&self.weights(), &self.dims, features, &mut scratch.buffers)
    }
}

#[cfg(feature = "alloc")]
impl Model<'static> {
    /// Validates `bytes` and copies its tensors to the heap.
    pub fn from_bytes_owned(bytes: &[u8]) -> Result<Self, LoadError> {
        let v = validate(bytes)?;
        let data = bytes
            .get(v.data_start..v.data_start + 4 * v.data_len_elems)
            .unwrap_or_default();
        let mut weights = alloc::vec![0.0; v.data_len_elems];
        copy_le(data, &mut weights);
        Ok(Self::assemble(v, Storage::Owned(weights)))
    }
}

/// Little-endian bytes → f32s (any alignment, any target endianness).
fn copy_le(bytes: &[u8], out: &mut [f32]) {
    for (o, le) in out.iter_mut().zip(bytes.chunks_exact(4)) {
        *o = f32::from_le_bytes([le[0], le[1], le[2], le[3]]);
    }
}

/// The tensor data as f32s without copying: a checked cast, so alignment is verified, not
/// assumed. Only on little-endian targets, where the file's byte order is the native one.
#[cfg(target_endian = "little")]
fn in_place(data: &[u8]) -> Result<&[f32], LoadError> {
    bytemuck::try_cast_slice(data).map_err(|_| LoadError::UnalignedData {
        address_mod_4: (data.as_ptr() as usize % 4) as u8,
    })
}

#[cfg(target_endian = "big")]
fn in_place(_data: &[u8]) -> Result<&[f32], LoadError> {
    Err(LoadError::InPlaceUnsupported)
}

impl fmt::Debug for Model<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Model")
            .field("architecture", &self.spec.architecture)
            .field("feature_spec_version", &self.spec.feature_spec_version)
            .field("action_set_version", &self.spec.action_set_version)
            .field("n_actions", &self.spec.architecture.n_actions)
            .field("param_count", &self.param_count())
            .field("in_place", &self.is_in_place())
            .finish_non_exhaustive()
    }
}
