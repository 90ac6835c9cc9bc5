//! The faer backend (feature `faer`): faer's matrix multiply, sequential, for companion
//! computers where an allocator exists. Every product is a `matmul` on zero-copy views of
//! the row-major weights; `Mᵀ x` is the same call on the transposed view.

use faer::linalg::matmul::matmul;
use faer::{Accum, ColMut, ColRef, MatRef, Par};

use super::{relu_in_place, Kernels};

/// faer backend; see the module docs.
#[derive(Clone, Copy, Debug, Default)]
pub struct Faer;

/// `y = M x` (`Accum::Replace`) or `y += M x` (`Accum::Add`).
#[inline]
fn gemv(m: MatRef<'_, f32>, x: &[f32], y: &mut [f32], accum: Accum) {
    matmul(
        ColMut::from_slice_mut(y).as_mat_mut(),
        accum,
        m,
        ColRef::from_slice(x).as_mat(),
        1.0f32,
        Par::Seq,
    );
}

impl Kernels for Faer {
    #[inline]
    fn affine(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
        y.copy_from_slice(b);
        let m = MatRef::from_row_major_slice(w, y.len(), x.len());
        gemv(m, x, y, Accum::Add);
        if relu {
            relu_in_place(y);
        }
    }

    #[inline]
    fn matvec(m: &[f32], x: &[f32], y: &mut [f32]) {
        let m = MatRef::from_row_major_slice(m, y.len(), x.len());
        gemv(m, x, y, Accum::Replace);
    }

    #[inline]
    fn matvec_t(m: &[f32], x: &[f32], y: &mut [f32]) {
        let m = MatRef::from_row_major_slice(m, x.len(), y.len()).transpose();
        gemv(m, x, y, Accum::Replace);
    }
}
