//! Parameter visiting: one walk over every tensor of a model, in a fixed order, by name.
//!
//! Gradients have the same type as the model (`let mut g = net.zeros_like();`), so the
//! optimizer, gradient clipping, target-network copies and checkpoints all work through
//! [`Parameters`] and the helpers of [`ParametersExt`].

/// Why a parameter operation could not be carried out.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ParamError {
    /// A flat parameter vector has the wrong length.
    LengthMismatch {
        /// Values the model holds.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// Two models disagree on a tensor's name or size.
    ShapeMismatch {
        /// Tensor name in the model being written.
        name: String,
        /// Its number of values.
        expected: usize,
        /// The other model's tensor name at the same position.
        found_name: String,
        /// Its number of values.
        found: usize,
    },
    /// A given weight tensor has the wrong number of values.
    BadTensor {
        /// What the tensor is.
        name: &'static str,
        /// Values expected.
        expected: usize,
        /// Values given.
        found: usize,
    },
}

impl core::fmt::Display for ParamError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParamError::LengthMismatch { expected, found } => {
                write!(
                    f,
                    "flat parameter vector has {found} values; the model holds {expected}"
                )
            }
            ParamError::ShapeMismatch {
                name,
                expected,
                found_name,
                found,
            } => write!(
                f,
                "tensor `{name}` ({expected} values) does not match `{found_name}` ({found} values)"
            ),
            ParamError::BadTensor {
                name,
                expected,
                found,
            } => {
                write!(f, "tensor `{name}` needs {expected} values, got {found}")
            }
        }
    }
}

impl std::error::Error for ParamError {}

/// A model (or a gradient of one) made of named `f32` tensors.
pub trait Parameters {
    /// Visits every parameter tensor in a fixed order: (runtime tensor name, values).
    fn visit(&self, f: &mut dyn FnMut(&str, &[f32]));
    /// Visits every parameter tensor mutably, in the same order as [`Parameters::visit`].
    fn visit_mut(&mut self, f: &mut dyn FnMut(&str, &mut [f32]));
}

/// Visits `inner`'s tensors with names `"{prefix}.{name}"` (composite models use this).
pub fn visit_prefixed(prefix: &str, inner: &dyn Parameters, f: &mut dyn FnMut(&str, &[f32])) {
    let mut full = String::new();
    inner.visit(&mut |name, v| {
        full.clear();
        full.push_str(prefix);
        full.push('.');
        full.push_str(name);
        f(&full, v)
    });
}

/// Mutable twin of [`visit_prefixed`].
pub fn visit_prefixed_mut(
    prefix: &str,
    inner: &mut dyn Parameters,
    f: &mut dyn FnMut(&str, &mut [f32]),
) {
    let mut full = String::new();
    inner.visit_mut(&mut |name, v| {
        full.clear();
        full.push_str(prefix);
        full.push('.');
        full.push_str(name);
        f(&full, v)
    });
}

/// A visitor over matching tensors of two models: (name, mine, theirs).
pub type ZipVisitor<'a> = dyn FnMut(&str, &mut [f32], &[f32]) + 'a;

/// (name, offset, length) of one tensor inside a flat parameter vector.
type TensorSpan = (String, usize, usize);

/// Helpers every [`Parameters`] type gets.
pub trait ParametersExt: Parameters {
    /// Total number of scalar parameters.
    fn n_params(&self) -> usize {
        let mut n = 0;
        self.visit(&mut |_, v| n += v.len());
        n
    }

    /// (name, number of values) of every tensor, in visiting order.
    fn tensor_shapes(&self) -> Vec<(String, usize)> {
        let mut out = Vec::new();
        self.visit(&mut |name, v| out.push((name.to_owned(), v.len())));
        out
    }

    /// Every value, tensors concatenated in visiting order (checkpoints).
    fn flatten(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.n_params());
        self.visit(&mut |_, v| out.extend_from_slice(v));
        out
    }

    /// Overwrites every value from a vector produced by [`ParametersExt::flatten`].
    fn unflatten(&mut self, flat: &[f32]) -> Result<(), ParamError> {
        let expected = self.n_params();
        if flat.len() != expected {
            return Err(ParamError::LengthMismatch {
                expected,
                found: flat.len(),
            });
        }
        let mut at = 0;
        self.visit_mut(&mut |_, v| {
            v.copy_from_slice(&flat[at..at + v.len()]);
            at += v.len();
        });
        Ok(())
    }

    /// Sets every value to `value` (`zero` a gradient with 0.0).
    fn fill(&mut self, value: f32) {
        self.visit_mut(&mut |_, v| v.fill(value));
    }

    /// Multiplies every value by `s` (gradient clipping).
    fn scale(&mut self, s: f32) {
        self.visit_mut(&mut |_, v| v.iter_mut().for_each(|x| *x *= s));
    }

    /// Σ x² over every value, accumulated in f64 (for the global gradient norm).
    fn sq_norm(&self) -> f64 {
        let mut s = 0.0f64;
        self.visit(&mut |_, v| s += v.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>());
        s
    }

    /// A copy of `self` with every value zero: the gradient buffer of a model.
    fn zeros_like(&self) -> Self
    where
        Self: Clone + Sized,
    {
        let mut z = self.clone();
        z.fill(0.0);
        z
    }

    /// Walks `self` (mutably) and `other` tensor by tensor; both must have the same layout.
    fn zip_visit_mut(&mut self, other: &Self, f: &mut ZipVisitor<'_>) -> Result<(), ParamError> {
        // (name, offset, length) of each of `other`'s tensors in its flat vector.
        let mut theirs: Vec<TensorSpan> = Vec::new();
        let mut at = 0;
        other.visit(&mut |name, v| {
            theirs.push((name.to_owned(), at, v.len()));
            at += v.len();
        });
        let flat = other.flatten();
        // Check the layouts first so a mismatch leaves `self` untouched.
        let shapes = self.tensor_shapes();
        if shapes.len() != theirs.len() {
            return Err(ParamError::LengthMismatch {
                expected: shapes.len(),
                found: theirs.len(),
            });
        }
        for ((name, n), (their_name, _, their_n)) in shapes.iter().zip(&theirs) {
            if n != their_n || name != their_name {
                return Err(ParamError::ShapeMismatch {
                    name: name.clone(),
                    expected: *n,
                    found_name: their_name.clone(),
                    found: *their_n,
                });
            }
        }
        let mut i = 0;
        self.visit_mut(&mut |name, v| {
            let (_, start, len) = &theirs[i];
            f(name, v, &flat[*start..*start + *len]);
            i += 1;
        });
        Ok(())
    }

    /// Hard copy: `self ← other` (target-network sync).
    fn copy_from(&mut self, other: &Self) -> Result<(), ParamError> {
        self.zip_visit_mut(other, &mut |_, mine, theirs| mine.copy_from_slice(theirs))
    }

    /// Polyak averaging: `self ← (1 − tau) · self + tau · other`.
    fn polyak(&mut self, other: &Self, tau: f32) -> Result<(), ParamError> {
        self.zip_visit_mut(other, &mut |_, mine, theirs| {
            for (m, t) in mine.iter_mut().zip(theirs) {
                *m += tau * (t - *m);
            }
        })
    }

    /// `self += alpha · other` (accumulating gradients of several losses).
    fn add_scaled(&mut self, alpha: f32, other: &Self) -> Result<(), ParamError> {
        self.zip_visit_mut(other, &mut |_, mine, theirs| {
            super::kernels::axpy(mine, alpha, theirs)
        })
    }

    /// Every tensor as (name, values), in visiting order (for the model writer).
    fn named_tensors(&self) -> Vec<(String, Vec<f32>)> {
        let mut out = Vec::new();
        self.visit(&mut |name, v| out.push((name.to_owned(), v.to_vec())));
        out
    }

    /// True when every value is finite.
    fn all_finite(&self) -> bool {
        let mut ok = true;
        self.visit(&mut |_, v| ok &= v.iter().all(|x| x.is_finite()));
        ok
    }
}

impl<T: Parameters + ?Sized> ParametersExt for T {}
