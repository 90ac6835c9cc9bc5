//! Fully connected layer: `y = x Wᵀ + b`, x: (batch, d_in), W: (d_out, d_in) row-major,
//! b: (d_out), y: (batch, d_out).
//!
//! Backward: `dW += dyᵀ x`, `db += Σ_rows dy`, `dx = dy W`.
//!
//! ```
//! use dsrnet_trainer::nn::Linear;
//! // W = [[1, 2], [0, -1]], b = [0.5, 0]
//! let layer = Linear::new(2, 2, vec![1.0, 2.0, 0.0, -1.0], vec![0.5, 0.0]).unwrap();
//! let (y, _cache) = layer.forward(&[3.0, 1.0]);
//! assert_eq!(y, vec![5.5, -1.0]);
//! ```

use rand::Rng;

use super::kernels::{add_col_sums, dispatch, gemm_ab, gemm_abt, gemm_atb, View, ViewMut};
use super::params::{ParamError, Parameters};

/// A fully connected layer owning its weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    d_in: usize,
    d_out: usize,
    /// W, (d_out, d_in) row-major.
    pub(crate) w: Vec<f32>,
    /// b, (d_out).
    pub(crate) b: Vec<f32>,
}

/// What [`Linear::forward`] saves for backward: the input.
#[derive(Clone, Debug, Default)]
pub struct LinearCache {
    x: Vec<f32>,
}

/// Uniform `±1/√fan_in` (PyTorch's default for linear layers).
pub(crate) fn uniform_fan_in<R: Rng + ?Sized>(n: usize, fan_in: usize, rng: &mut R) -> Vec<f32> {
    let bound = 1.0 / (fan_in.max(1) as f32).sqrt();
    (0..n).map(|_| rng.random_range(-bound..bound)).collect()
}

impl Linear {
    /// A layer from given weights: `w` (d_out, d_in) row-major, `b` (d_out).
    pub fn new(d_in: usize, d_out: usize, w: Vec<f32>, b: Vec<f32>) -> Result<Self, ParamError> {
        if w.len() != d_in * d_out {
            return Err(ParamError::BadTensor {
                name: "linear weight",
                expected: d_in * d_out,
                found: w.len(),
            });
        }
        if b.len() != d_out {
            return Err(ParamError::BadTensor {
                name: "linear bias",
                expected: d_out,
                found: b.len(),
            });
        }
        Ok(Linear { d_in, d_out, w, b })
    }

    /// A randomly initialised layer (weights and biases uniform in `±1/√d_in`).
    pub fn init<R: Rng + ?Sized>(d_in: usize, d_out: usize, rng: &mut R) -> Self {
        let w = uniform_fan_in(d_in * d_out, d_in, rng);
        let b = uniform_fan_in(d_out, d_in, rng);
        Linear { d_in, d_out, w, b }
    }

    /// Input size.
    pub fn d_in(&self) -> usize {
        self.d_in
    }

    /// Output size.
    pub fn d_out(&self) -> usize {
        self.d_out
    }

    /// W as a (d_out, d_in) view.
    pub fn weight(&self) -> View<'_> {
        View::new(&self.w, self.d_out, self.d_in)
    }

    /// b.
    pub fn bias(&self) -> &[f32] {
        &self.b
    }

    /// `y = x Wᵀ + b` on a batch `x` of `x.len() / d_in` rows.
    pub fn forward(&self, x: &[f32]) -> (Vec<f32>, LinearCache) {
        let batch = x.len() / self.d_in;
        assert_eq!(
            batch * self.d_in,
            x.len(),
            "input is not a multiple of d_in"
        );
        let mut y = vec![0.0; batch * self.d_out];
        self.forward_into(
            View::new(x, batch, self.d_in),
            ViewMut::new(&mut y, batch, self.d_out),
        );
        (y, LinearCache { x: x.to_vec() })
    }

    /// Adds `dW = dyᵀ x`, `db = Σ dy` into `grads` and returns `dx = dy W`.
    pub fn backward(&self, cache: &LinearCache, dy: &[f32], grads: &mut Linear) -> Vec<f32> {
        let batch = cache.x.len() / self.d_in;
        assert_eq!(dy.len(), batch * self.d_out, "dy shape");
        let x = View::new(&cache.x, batch, self.d_in);
        let dy = View::new(dy, batch, self.d_out);
        self.backward_params(x, dy, grads);
        let mut dx = vec![0.0; batch * self.d_in];
        self.backward_input_into(dy, ViewMut::new(&mut dx, batch, self.d_in), false);
        dx
    }

    /// `y = x Wᵀ + b` between (possibly strided) views.
    pub fn forward_into(&self, x: View<'_>, mut y: ViewMut<'_>) {
        y.fill_rows(&self.b);
        gemm_abt(y, true, x, self.weight());
    }

    /// `y = relu(x Wᵀ + b)`: bias and activation in one pass over `y` after the GEMM, which
    /// saves two sweeps over large activations.
    pub fn forward_relu_into(&self, x: View<'_>, mut y: ViewMut<'_>) {
        self.forward_unbiased_into(x, y.rb());
        dispatch(BiasRelu { y, b: &self.b });
    }

    /// `y = x Wᵀ` (the caller adds the bias).
    pub fn forward_unbiased_into(&self, x: View<'_>, y: ViewMut<'_>) {
        gemm_abt(y, false, x, self.weight());
    }

    /// `grads.W += dyᵀ x`, `grads.b += Σ_rows dy`.
    pub fn backward_params(&self, x: View<'_>, dy: View<'_>, grads: &mut Linear) {
        assert_eq!(
            (grads.d_in, grads.d_out),
            (self.d_in, self.d_out),
            "gradient shape"
        );
        gemm_atb(
            ViewMut::new(&mut grads.w, self.d_out, self.d_in),
            true,
            dy,
            x,
        );
        add_col_sums(&mut grads.b, dy);
    }

    /// `dx (+)= dy W`; `add` accumulates into `dx` instead of overwriting it.
    pub fn backward_input_into(&self, dy: View<'_>, dx: ViewMut<'_>, add: bool) {
        gemm_ab(dx, add, dy, self.weight());
    }
}

/// `y ← relu(y + b)` row by row. Element-wise, so every instruction set gives the same bits;
/// a struct so [`dispatch`] compiles it for wide SIMD (the baseline build has SSE2 only).
struct BiasRelu<'a> {
    y: ViewMut<'a>,
    b: &'a [f32],
}

impl pulp::WithSimd for BiasRelu<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let BiasRelu { mut y, b } = self;
        for i in 0..y.rows() {
            for (v, &b) in y.row_mut(i).iter_mut().zip(b) {
                *v = (*v + b).max(0.0);
            }
        }
    }
}

impl Parameters for Linear {
    fn visit(&self, f: &mut dyn FnMut(&str, &[f32])) {
        f("w", &self.w);
        f("b", &self.b);
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&str, &mut [f32])) {
        f("w", &mut self.w);
        f("b", &mut self.b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grads, rand_vec};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    // Checks dL/dW, dL/db and dL/dx of L = Σ c ⊙ (x Wᵀ + b) against central differences.
    #[test]
    fn linear_gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let layer = Linear::init(5, 3, &mut rng);
        let x = rand_vec(4 * 5, 1.0, &mut rng);
        let c = rand_vec(4 * 3, 1.0, &mut rng);
        let loss = |l: &Linear, x: &[f32]| -> f64 {
            let (y, _) = l.forward(x);
            y.iter().zip(&c).map(|(&a, &b)| f64::from(a * b)).sum()
        };
        let (_, cache) = layer.forward(&x);
        let mut g = Linear::new(5, 3, vec![0.0; 15], vec![0.0; 3]).unwrap();
        let dx = layer.backward(&cache, &c, &mut g);
        check_param_grads(&layer, &g, |l| loss(l, &x), 1e-2, 0.01);
        check_input_grad(&x, &dx, |x| loss(&layer, x), 1e-2, 0.01);
    }

    #[test]
    fn backward_adds_into_existing_gradients() {
        let layer = Linear::new(1, 1, vec![2.0], vec![0.0]).unwrap();
        let (_, cache) = layer.forward(&[3.0]);
        let mut g = Linear::new(1, 1, vec![1.0], vec![1.0]).unwrap();
        let dx = layer.backward(&cache, &[1.0], &mut g);
        // dW = dy·x = 3 added to 1; db = 1 added to 1; dx = dy·W = 2.
        assert_eq!((g.w[0], g.b[0], dx[0]), (4.0, 2.0, 2.0));
    }
}
