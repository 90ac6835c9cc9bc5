//! Kind-typed entity embedding: `e_j = relu(W_{kind j} x_j + b_{kind j})`, one [`Linear`] per
//! entity kind. x: (rows, d_in) with a kind index and a presence flag per row; e: (rows, d),
//! absent rows are zero.
//!
//! Rows of one kind are gathered into one contiguous block so each kind costs one GEMM for the
//! whole batch. Backward: per kind, `dW_k += (dy ⊙ [e > 0])ᵀ X_k`, `db_k += Σ dy ⊙ [e > 0]`,
//! `dx = (dy ⊙ [e > 0]) W_k`.
//!
//! ```
//! use dsrnet_trainer::nn::{KindEmbedding, Linear};
//! let uav = Linear::new(1, 1, vec![2.0], vec![0.0]).unwrap();
//! let obstacle = Linear::new(1, 1, vec![-1.0], vec![0.5]).unwrap();
//! let emb = KindEmbedding::new(vec![uav, obstacle]).unwrap();
//! // rows: a UAV at 1.0, an obstacle at 0.25, an absent row
//! let (e, _) = emb.forward(&[1.0, 0.25, 9.0], &[0, 1, 0], &[true, true, false]);
//! assert_eq!(e, vec![2.0, 0.25, 0.0]);
//! ```

use rand::Rng;

use super::kernels::{dispatch, gemm_ab, View, ViewMut};
use super::linear::Linear;
use super::params::{visit_prefixed, visit_prefixed_mut, ParamError, Parameters};

/// Tensor-name stem of each kind table, indexed by `EntityKind::index()`.
pub const KIND_NAMES: [&str; 2] = ["uav", "obstacle"];

/// One embedding table per entity kind.
#[derive(Clone, Debug, PartialEq)]
pub struct KindEmbedding {
    tables: Vec<Linear>,
}

/// What the embedding saves for backward, per kind: source rows, gathered inputs, outputs.
#[derive(Clone, Debug, Default)]
pub struct EmbeddingCache {
    rows: Vec<Vec<usize>>,
    x: Vec<Vec<f32>>,
    e: Vec<Vec<f32>>,
}

impl KindEmbedding {
    /// An embedding from one table per kind (all with the same input and output sizes).
    pub fn new(tables: Vec<Linear>) -> Result<Self, ParamError> {
        if tables.len() != KIND_NAMES.len() {
            return Err(ParamError::BadTensor {
                name: "kind tables",
                expected: KIND_NAMES.len(),
                found: tables.len(),
            });
        }
        let (d_in, d) = (tables[0].d_in(), tables[0].d_out());
        for t in &tables {
            if t.d_in() != d_in || t.d_out() != d {
                return Err(ParamError::BadTensor {
                    name: "kind table weight",
                    expected: d_in * d,
                    found: t.d_in() * t.d_out(),
                });
            }
        }
        Ok(KindEmbedding { tables })
    }

    /// Random tables `d_in → d` for every kind.
    pub fn init<R: Rng + ?Sized>(d_in: usize, d: usize, rng: &mut R) -> Self {
        KindEmbedding {
            tables: KIND_NAMES
                .iter()
                .map(|_| Linear::init(d_in, d, rng))
                .collect(),
        }
    }

    /// Input size.
    pub fn d_in(&self) -> usize {
        self.tables[0].d_in()
    }

    /// Output size.
    pub fn d_out(&self) -> usize {
        self.tables[0].d_out()
    }

    /// The table of kind `k`.
    pub fn table(&self, k: usize) -> &Linear {
        &self.tables[k]
    }

    /// Embeds `x` (rows, d_in) into a dense (rows, d) output; absent rows are zero.
    pub fn forward(&self, x: &[f32], kinds: &[u8], present: &[bool]) -> (Vec<f32>, EmbeddingCache) {
        let rows = kinds.len();
        let mut out = vec![0.0; rows * self.d_out()];
        let mut cache = EmbeddingCache::default();
        self.forward_scatter_into(
            View::new(x, rows, self.d_in()),
            kinds,
            present,
            &mut out,
            |m| m,
            &mut cache,
        );
        (out, cache)
    }

    /// Adds the table gradients into `grads` and returns dL/dx (rows, d_in).
    pub fn backward(
        &self,
        cache: &EmbeddingCache,
        de: &[f32],
        grads: &mut KindEmbedding,
    ) -> Vec<f32> {
        let rows = de.len() / self.d_out();
        let mut dx = vec![0.0; rows * self.d_in()];
        self.backward_gather_into(
            cache,
            de,
            |m| m,
            grads,
            Some(ViewMut::new(&mut dx, rows, self.d_in())),
            &mut Vec::new(),
        );
        dx
    }

    /// Embeds every present row `m` of `x` into row `out_row(m)` of `out` (row length d).
    /// Rows of `out` that no present row maps to are left untouched.
    pub fn forward_scatter_into(
        &self,
        x: View<'_>,
        kinds: &[u8],
        present: &[bool],
        out: &mut [f32],
        out_row: impl Fn(usize) -> usize,
        cache: &mut EmbeddingCache,
    ) {
        let (d_in, d) = (self.d_in(), self.d_out());
        assert_eq!(x.cols(), d_in);
        assert_eq!((kinds.len(), present.len()), (x.rows(), x.rows()));
        let n_kinds = self.tables.len();
        cache.rows.resize_with(n_kinds, Vec::new);
        cache.x.resize_with(n_kinds, Vec::new);
        cache.e.resize_with(n_kinds, Vec::new);
        for r in &mut cache.rows {
            r.clear();
        }
        for (m, (&k, &p)) in kinds.iter().zip(present).enumerate() {
            if p {
                cache.rows[usize::from(k)].push(m);
            }
        }
        for (k, table) in self.tables.iter().enumerate() {
            let rows = &cache.rows[k];
            let xk = &mut cache.x[k];
            xk.clear();
            for &m in rows {
                xk.extend_from_slice(x.row(m));
            }
            let ek = &mut cache.e[k];
            ek.resize(rows.len() * d, 0.0);
            table.forward_unbiased_into(
                View::new(xk, rows.len(), d_in),
                ViewMut::new(ek, rows.len(), d),
            );
            // Bias, relu and the scatter in one pass; `ek` keeps relu(·) for backward's mask.
            dispatch(BiasReluScatter {
                rows,
                e: ek,
                bias: table.bias(),
                out: &mut *out,
                out_row: &out_row,
            });
        }
    }

    /// Backward of [`KindEmbedding::forward_scatter_into`]: reads dL/de of row `m` from row
    /// `out_row(m)` of `dout`, adds the table gradients into `grads`, and writes dL/dx into
    /// `dx` when given (absent rows get zero).
    pub fn backward_gather_into(
        &self,
        cache: &EmbeddingCache,
        dout: &[f32],
        out_row: impl Fn(usize) -> usize,
        grads: &mut KindEmbedding,
        mut dx: Option<ViewMut<'_>>,
        dek: &mut Vec<f32>,
    ) {
        let (d_in, d) = (self.d_in(), self.d_out());
        if let Some(dx) = dx.as_mut() {
            for i in 0..dx.rows() {
                dx.row_mut(i).fill(0.0);
            }
        }
        for (k, table) in self.tables.iter().enumerate() {
            let rows = &cache.rows[k];
            if rows.is_empty() {
                continue;
            }
            // Gather and relu mask in one pass: dek_r = dout_{out_row(m)} ⊙ [e_r > 0].
            dek.resize(rows.len() * d, 0.0);
            for (r, &m) in rows.iter().enumerate() {
                let o = out_row(m) * d;
                let src = &dout[o..o + d];
                let e = &cache.e[k][r * d..(r + 1) * d];
                for ((g, &s), &v) in dek[r * d..(r + 1) * d].iter_mut().zip(src).zip(e) {
                    *g = if v > 0.0 { s } else { 0.0 };
                }
            }
            let dek = &dek[..rows.len() * d];
            let dy = View::new(dek, rows.len(), d);
            table.backward_params(
                View::new(&cache.x[k], rows.len(), d_in),
                dy,
                &mut grads.tables[k],
            );
            if let Some(dx) = dx.as_mut() {
                let mut dxk = vec![0.0; rows.len() * d_in];
                gemm_ab(
                    ViewMut::new(&mut dxk, rows.len(), d_in),
                    false,
                    dy,
                    table.weight(),
                );
                for (r, &m) in rows.iter().enumerate() {
                    dx.row_mut(m)
                        .copy_from_slice(&dxk[r * d_in..(r + 1) * d_in]);
                }
            }
        }
    }
}

/// `e_r ← relu(e_r + b)`, copied into row `out_row(rows[r])` of `out`, for every row r of
/// `e` (rows.len(), d). Element-wise, so every instruction set gives the same bits; a struct
/// so [`dispatch`] compiles it for wide SIMD (the baseline build has SSE2 only, and this loop
/// touches every entity token three times per update).
struct BiasReluScatter<'a, F> {
    rows: &'a [usize],
    e: &'a mut [f32],
    bias: &'a [f32],
    out: &'a mut [f32],
    out_row: &'a F,
}

impl<F: Fn(usize) -> usize> pulp::WithSimd for BiasReluScatter<'_, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let d = self.bias.len();
        for (r, &m) in self.rows.iter().enumerate() {
            let o = (self.out_row)(m) * d;
            let dst = &mut self.out[o..o + d];
            for ((e, y), &b) in self.e[r * d..(r + 1) * d]
                .iter_mut()
                .zip(dst)
                .zip(self.bias)
            {
                *e = (*e + b).max(0.0);
                *y = *e;
            }
        }
    }
}

impl Parameters for KindEmbedding {
    fn visit(&self, f: &mut dyn FnMut(&str, &[f32])) {
        for (t, name) in self.tables.iter().zip(KIND_NAMES) {
            visit_prefixed(name, t, f);
        }
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&str, &mut [f32])) {
        for (t, name) in self.tables.iter_mut().zip(KIND_NAMES) {
            visit_prefixed_mut(name, t, f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grads, rand_vec};
    use crate::nn::params::ParametersExt;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    // Checks dL/dW_k, dL/db_k (both kinds) and dL/dx of L = Σ c ⊙ relu(W_kind x + b_kind),
    // with an absent row that must get no gradient.
    #[test]
    fn embedding_gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let emb = KindEmbedding::init(4, 6, &mut rng);
        let rows = 7;
        let x = rand_vec(rows * 4, 1.5, &mut rng);
        let kinds = [0u8, 1, 1, 0, 1, 0, 0];
        let present = [true, true, false, true, true, true, false];
        let c = rand_vec(rows * 6, 1.0, &mut rng);
        let loss = |e: &KindEmbedding, x: &[f32]| -> f64 {
            let (y, _) = e.forward(x, &kinds, &present);
            y.iter().zip(&c).map(|(&a, &b)| f64::from(a * b)).sum()
        };
        let (y, cache) = emb.forward(&x, &kinds, &present);
        assert!(
            y[2 * 6..3 * 6].iter().all(|&v| v == 0.0),
            "absent row is zero"
        );
        let mut g = emb.zeros_like();
        let dx = emb.backward(&cache, &c, &mut g);
        assert!(
            dx[2 * 4..3 * 4].iter().all(|&v| v == 0.0),
            "absent row gets no gradient"
        );
        check_param_grads(&emb, &g, |e| loss(e, &x), 1e-2, 0.01);
        check_input_grad(&x, &dx, |x| loss(&emb, x), 1e-2, 0.01);
    }
}
