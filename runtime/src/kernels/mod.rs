//! Dense kernels behind the forward pass: matrix–vector products on row-major weights.
//!
//! The forward pass ([`crate::Model::q_values_with`]) is generic over [`Kernels`] so one
//! definition of the network runs on every backend: [`Blocked`] (plain Rust shaped for
//! vertical SIMD, no_std, no dependency; the default, used by [`crate::Model::decide`]),
//! [`Nalgebra`] (nalgebra matrix views, no_std) and [`Faer`] (feature `faer`, for companion
//! computers). Every kernel is property-tested against plain loops below, and the whole
//! forward pass against [`crate::reference`](mod@crate::reference).

mod blocked;
#[cfg(feature = "faer")]
mod faer;
mod nalgebra;

pub use self::blocked::Blocked;
#[cfg(feature = "faer")]
pub use self::faer::Faer;
pub use self::nalgebra::Nalgebra;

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

    /// [`Kernels::affine`] on several rows at once (a small GEMM, `Y = X Wᵀ + b`): `x` holds
    /// `rows` inputs of `w.len() / b.len()` values, `y` the `rows` outputs of `b.len()`
    /// values, both row-major. The default runs [`Kernels::affine`] row by row.
    fn affine_rows(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
        affine_rows_one_by_one::<Self>(w, b, x, y, relu);
    }
}

/// [`Kernels::affine_rows`] as one [`Kernels::affine`] per row.
pub(crate) fn affine_rows_one_by_one<K: Kernels + ?Sized>(
    w: &[f32],
    b: &[f32],
    x: &[f32],
    y: &mut [f32],
    relu: bool,
) {
    let out = b.len();
    if out == 0 {
        return;
    }
    let cols = w.len() / out;
    for (r, yr) in y.chunks_exact_mut(out).enumerate() {
        K::affine(w, b, &x[r * cols..(r + 1) * cols], yr, relu);
    }
}

/// `max(x, 0)` that keeps NaN (so an overflow is reported, not hidden by the activation).
///
/// Written as a select (an unconditional store) so that it compiles to a vector
/// compare-and-mask instead of a branch per value.
#[inline]
pub(crate) fn relu_in_place(y: &mut [f32]) {
    for v in y {
        *v = if *v < 0.0 { 0.0 } else { *v };
    }
}

#[cfg(test)]
mod tests {
    //! Every backend kernel against plain loops, on random shapes (including empty ones).
    use super::*;
    use proptest::prelude::*;

    fn loops_matvec(m: &[f32], x: &[f32], rows: usize) -> std::vec::Vec<f32> {
        (0..rows)
            .map(|i| (0..x.len()).map(|j| m[i * x.len() + j] * x[j]).sum())
            .collect()
    }

    fn loops_matvec_t(m: &[f32], x: &[f32], cols: usize) -> std::vec::Vec<f32> {
        (0..cols)
            .map(|j| (0..x.len()).map(|i| m[i * cols + j] * x[i]).sum())
            .collect()
    }

    /// `a` and `b` are two summation orders of the same dot products, each of `terms` products
    /// of values in [-2, 2): equal within relative 1e-5, or within twice the worst-case
    /// rounding error of a k-term sum (k·ε·Σ|products|, Σ|products| ≤ 4k) — a near-cancelling
    /// sum can differ by more than 1e-5 of its tiny result (seed 4087193340, 43×67, did on
    /// every backend order), while an indexing bug is off by O(1).
    fn close(a: &[f32], b: &[f32], terms: usize) -> bool {
        let k = terms as f32 + 1.0;
        let rounding = 2.0 * k * f32::EPSILON * 4.0 * k;
        a.iter().zip(b).all(|(x, y)| {
            let d = (x - y).abs();
            d <= 1e-5 * 1f32.max(x.abs()).max(y.abs()) || d <= rounding
        })
    }

    fn values(n: usize, seed: u32) -> std::vec::Vec<f32> {
        // A cheap deterministic spread in [-2, 2), distinct per seed.
        (0..n)
            .map(|i| {
                let h = (i as u32 ^ seed).wrapping_mul(2_654_435_761);
                (h >> 8) as f32 / (1u32 << 24) as f32 * 4.0 - 2.0
            })
            .collect()
    }

    fn check<K: Kernels>(rows: usize, cols: usize, seed: u32) -> Result<(), TestCaseError> {
        let m = values(rows * cols, seed);
        let x = values(cols, seed.wrapping_add(1));
        let b = values(rows, seed.wrapping_add(2));
        let mut y = std::vec![7.0; rows];
        K::matvec(&m, &x, &mut y);
        let want = loops_matvec(&m, &x, rows);
        prop_assert!(
            close(&y, &want, cols),
            "matvec {rows}x{cols}: {y:?} vs {want:?}"
        );

        for relu in [false, true] {
            K::affine(&m, &b, &x, &mut y, relu);
            let want: std::vec::Vec<f32> = want
                .iter()
                .zip(&b)
                .map(|(v, b)| if relu { (v + b).max(0.0) } else { v + b })
                .collect();
            prop_assert!(close(&y, &want, cols), "affine {rows}x{cols} relu {relu}");
        }

        // Several input rows through one affine layer, against one affine call per row.
        for n_rows in [0usize, 1, 2, 3, 4, 5, 8, 9, 13, 16] {
            let xs = values(n_rows * cols, seed.wrapping_add(4));
            let mut ys = std::vec![7.0; n_rows * rows];
            for relu in [false, true] {
                K::affine_rows(&m, &b, &xs, &mut ys, relu);
                for r in 0..n_rows {
                    let x_r = &xs[r * cols..(r + 1) * cols];
                    let want: std::vec::Vec<f32> = loops_matvec(&m, x_r, rows)
                        .iter()
                        .zip(&b)
                        .map(|(v, b)| if relu { (v + b).max(0.0) } else { v + b })
                        .collect();
                    let got = &ys[r * rows..(r + 1) * rows];
                    prop_assert!(
                        close(got, &want, cols),
                        "affine_rows {n_rows}x{cols} -> {rows} row {r} relu {relu}"
                    );
                }
            }
        }

        let xt = values(rows, seed.wrapping_add(3));
        let mut yt = std::vec![7.0; cols];
        K::matvec_t(&m, &xt, &mut yt);
        let want = loops_matvec_t(&m, &xt, cols);
        prop_assert!(
            close(&yt, &want, rows),
            "matvec_t {rows}x{cols}: {yt:?} vs {want:?}"
        );
        Ok(())
    }

    #[test]
    fn relu_keeps_nan() {
        let mut v = [-1.0, 0.5, f32::NAN, -0.0];
        relu_in_place(&mut v);
        assert_eq!(v[..2], [0.0, 0.5]);
        assert!(v[2].is_nan());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        #[test]
        fn nalgebra_matches_loops(rows in 0usize..70, cols in 0usize..70, seed in any::<u32>()) {
            check::<Nalgebra>(rows, cols, seed)?;
        }

        #[test]
        fn blocked_matches_loops(rows in 0usize..70, cols in 0usize..70, seed in any::<u32>()) {
            check::<Blocked>(rows, cols, seed)?;
        }

        /// The entity width, which `Blocked::affine_rows` runs as a slab GEMM (every output
        /// count, so full and partial 16-output slabs, and odd and even row counts).
        #[test]
        fn blocked_entity_gemm_matches_loops(rows in 0usize..70, seed in any::<u32>()) {
            check::<Blocked>(rows, crate::featurize::D_ENT, seed)?;
        }

        #[cfg(feature = "faer")]
        #[test]
        fn faer_matches_loops(rows in 0usize..70, cols in 0usize..70, seed in any::<u32>()) {
            check::<Faer>(rows, cols, seed)?;
        }
    }
}
