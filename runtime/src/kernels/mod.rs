//! Dense kernels behind the forward pass: matrix–vector products on row-major weights.
//!
//! The forward pass ([`crate::Model::q_values_with`]) is generic over [`Kernels`] so one
//! definition of the network runs on every backend: [`Nalgebra`] (no_std, the default) and
//! [`Faer`] (feature `faer`, for companion computers). Both are property-tested against the
//! plain loops in [`crate::reference`].

mod nalgebra;
#[cfg(feature = "faer")]
mod faer;

pub use self::nalgebra::Nalgebra;
#[cfg(feature = "faer")]
pub use self::faer::Faer;

/// Matrix–vector kernels over row-major f32 matrices (`M[row][col]`, rows contiguous).
///
/// Callers pass slices of exactly the implied lengths; the forward pass guarantees this for
/// validated models. Implementations may panic on a length mismatch.
pub trait Kernels {
    /// `y = W x + b`, then `relu` if asked; `W` is `y.len() × x.len()`, `b` has `y.len()`.
    fn affine(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool);
    /// `y = M x`; `M` is `y.len() × x.len()`.
    fn matvec(m: &[f32], x: &[f32], y: &mut [f32]);
    /// `y = Mᵀ x`; `M` is `x.len() × y.len()`.
    fn matvec_t(m: &[f32], x: &[f32], y: &mut [f32]);
}

/// `max(x, 0)` that keeps NaN (so an overflow is reported, not hidden by the activation).
#[inline]
pub(crate) fn relu_in_place(y: &mut [f32]) {
    for v in y {
        if *v < 0.0 {
            *v = 0.0;
        }
    }
}
