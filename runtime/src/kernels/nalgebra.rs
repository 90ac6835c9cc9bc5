//! The default backend: nalgebra matrix views (no_std, no allocator, no `matrixmultiply`).
//!
//! nalgebra is column-major, so a row-major `rows × cols` matrix is viewed as its transpose
//! (`cols × rows`, column-major) without copying: `W x` is `gemv_tr` on that view (one dot
//! product per output, contiguous) and `Mᵀ x` is `gemv` (one axpy per input).

use nalgebra::{DMatrixView, DVectorView, DVectorViewMut};

use super::{relu_in_place, Kernels};

/// nalgebra backend; see the module docs.
#[derive(Clone, Copy, Debug, Default)]
pub struct Nalgebra;

impl Kernels for Nalgebra {
    #[inline]
    fn affine(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
        y.copy_from_slice(b);
        let (rows, cols) = (y.len(), x.len());
        let wt = DMatrixView::from_slice(w, cols, rows);
        let xv = DVectorView::from_slice(x, cols);
        DVectorViewMut::from_slice(y, rows).gemv_tr(1.0, &wt, &xv, 1.0);
        if relu {
            relu_in_place(y);
        }
    }

    #[inline]
    fn matvec(m: &[f32], x: &[f32], y: &mut [f32]) {
        let (rows, cols) = (y.len(), x.len());
        let mt = DMatrixView::from_slice(m, cols, rows);
        let xv = DVectorView::from_slice(x, cols);
        DVectorViewMut::from_slice(y, rows).gemv_tr(1.0, &mt, &xv, 0.0);
    }

    #[inline]
    fn matvec_t(m: &[f32], x: &[f32], y: &mut [f32]) {
        let (rows, cols) = (x.len(), y.len());
        let mt = DMatrixView::from_slice(m, cols, rows);
        let xv = DVectorView::from_slice(x, rows);
        DVectorViewMut::from_slice(y, cols).gemv(1.0, &mt, &xv, 0.0);
    }
}
