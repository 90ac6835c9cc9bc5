//! Multi-layer perceptron: `h_0 = relu(W_0 x + b_0)`, `h_i = relu(W_i h_{i−1} + b_i)`,
//! `y = W_L h_{L−1} + b_L` (no activation on the last layer).
//! x: (batch, d_in), y: (batch, d_out).
//!
//! Backward runs the layers in reverse: `dh ← dh ⊙ [h > 0]` on hidden layers, then each
//! [`Linear`]'s backward.
//!
//! ```
//! use dsrnet_trainer::nn::{Linear, Mlp};
//! let hidden = Linear::new(1, 2, vec![1.0, -1.0], vec![0.0, 0.0]).unwrap();
//! let last = Linear::new(2, 1, vec![1.0, 1.0], vec![0.5]).unwrap();
//! let mlp = Mlp::new(vec![hidden, last]).unwrap();
//! // relu([2, -2]) = [2, 0] → 2 + 0 + 0.5
//! assert_eq!(mlp.forward(&[2.0]).0, vec![2.5]);
//! ```

use rand::Rng;

use super::activation::relu_backward;
use super::kernels::{View, ViewMut};
use super::linear::Linear;
use super::params::{visit_prefixed, visit_prefixed_mut, ParamError, Parameters};

/// A stack of [`Linear`] layers with ReLU between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    layers: Vec<Linear>,
}

/// What the MLP saves for backward: every layer's output (post-activation).
#[derive(Clone, Debug, Default)]
pub struct MlpCache {
    batch: usize,
    acts: Vec<Vec<f32>>,
    /// Input copy, kept only by [`Mlp::forward`].
    x: Vec<f32>,
}

/// Reusable backward buffers of [`Mlp::backward_into`].
#[derive(Clone, Debug, Default)]
pub struct MlpScratch {
    cur: Vec<f32>,
    next: Vec<f32>,
}

impl MlpCache {
    /// The MLP output y, (batch, d_out).
    pub fn output(&self) -> &[f32] {
        self.acts.last().map_or(&[], |v| v.as_slice())
    }
}

impl Mlp {
    /// An MLP from given layers; each layer's input size must be the previous output size.
    pub fn new(layers: Vec<Linear>) -> Result<Self, ParamError> {
        if layers.is_empty() {
            return Err(ParamError::BadTensor {
                name: "mlp layers",
                expected: 1,
                found: 0,
            });
        }
        for pair in layers.windows(2) {
            if pair[1].d_in() != pair[0].d_out() {
                return Err(ParamError::BadTensor {
                    name: "mlp layer input",
                    expected: pair[0].d_out(),
                    found: pair[1].d_in(),
                });
            }
        }
        Ok(Mlp { layers })
    }

    /// Random layers `d_in → hidden[0] → .. → d_out`.
    pub fn init<R: Rng + ?Sized>(d_in: usize, hidden: &[usize], d_out: usize, rng: &mut R) -> Self {
        let mut sizes = vec![d_in];
        sizes.extend_from_slice(hidden);
        sizes.push(d_out);
        Mlp {
            layers: sizes
                .windows(2)
                .map(|w| Linear::init(w[0], w[1], rng))
                .collect(),
        }
    }

    /// The layers, first to last.
    pub fn layers(&self) -> &[Linear] {
        &self.layers
    }

    /// Mutable layers (for name-mapped parameter visiting).
    pub(crate) fn layers_mut(&mut self) -> &mut [Linear] {
        &mut self.layers
    }

    /// Input size.
    pub fn d_in(&self) -> usize {
        self.layers[0].d_in()
    }

    /// Output size.
    pub fn d_out(&self) -> usize {
        self.layers[self.layers.len() - 1].d_out()
    }

    /// y for a batch `x` of `x.len() / d_in` rows.
    pub fn forward(&self, x: &[f32]) -> (Vec<f32>, MlpCache) {
        let batch = x.len() / self.d_in();
        let mut cache = MlpCache::default();
        self.forward_into(View::new(x, batch, self.d_in()), &mut cache);
        cache.x = x.to_vec();
        (cache.output().to_vec(), cache)
    }

    /// Adds the parameter gradients into `grads` and returns dL/dx.
    pub fn backward(&self, cache: &MlpCache, dy: &[f32], grads: &mut Mlp) -> Vec<f32> {
        let mut dx = vec![0.0; cache.batch * self.d_in()];
        let x = View::new(&cache.x, cache.batch, self.d_in());
        self.backward_into(
            x,
            cache,
            dy,
            grads,
            Some(ViewMut::new(&mut dx, cache.batch, self.d_in())),
            &mut MlpScratch::default(),
        );
        dx
    }

    /// Forward from a (possibly strided) view; the output is [`MlpCache::output`].
    pub fn forward_into(&self, x: View<'_>, cache: &mut MlpCache) {
        let batch = x.rows();
        cache.batch = batch;
        cache.acts.resize_with(self.layers.len(), Vec::new);
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            let (before, rest) = cache.acts.split_at_mut(i);
            let out = &mut rest[0];
            out.resize(batch * layer.d_out(), 0.0);
            let input = if i == 0 {
                x
            } else {
                View::new(&before[i - 1], batch, layer.d_in())
            };
            if i < last {
                layer.forward_relu_into(input, ViewMut::new(out, batch, layer.d_out()));
            } else {
                layer.forward_into(input, ViewMut::new(out, batch, layer.d_out()));
            }
        }
    }

    /// Backward of [`Mlp::forward_into`] given the same input `x`; writes dL/dx when asked.
    pub fn backward_into(
        &self,
        x: View<'_>,
        cache: &MlpCache,
        dy: &[f32],
        grads: &mut Mlp,
        dx: Option<ViewMut<'_>>,
        scratch: &mut MlpScratch,
    ) {
        let batch = cache.batch;
        let last = self.layers.len() - 1;
        assert_eq!(dy.len(), batch * self.d_out(), "dy shape");
        let MlpScratch { cur, next } = scratch;
        cur.clear();
        cur.extend_from_slice(dy);
        for i in (0..self.layers.len()).rev() {
            let layer = &self.layers[i];
            if i < last {
                relu_backward(&cache.acts[i], cur);
            }
            let dcur = View::new(cur, batch, layer.d_out());
            let input = if i == 0 {
                x
            } else {
                View::new(&cache.acts[i - 1], batch, layer.d_in())
            };
            layer.backward_params(input, dcur, &mut grads.layers[i]);
            if i > 0 {
                next.resize(batch * layer.d_in(), 0.0);
                layer.backward_input_into(dcur, ViewMut::new(next, batch, layer.d_in()), false);
                std::mem::swap(cur, next);
            } else if let Some(dx) = dx {
                layer.backward_input_into(dcur, dx, false);
                return;
            }
        }
    }
}

impl Parameters for Mlp {
    fn visit(&self, f: &mut dyn FnMut(&str, &[f32])) {
        for (i, l) in self.layers.iter().enumerate() {
            visit_prefixed(&i.to_string(), l, f);
        }
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&str, &mut [f32])) {
        for (i, l) in self.layers.iter_mut().enumerate() {
            visit_prefixed_mut(&i.to_string(), l, f);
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

    // Checks dL/dW_i, dL/db_i of every layer and dL/dx of L = Σ c ⊙ mlp(x).
    #[test]
    fn mlp_gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mlp = Mlp::init(6, &[7, 5], 3, &mut rng);
        let x = rand_vec(4 * 6, 1.0, &mut rng);
        let c = rand_vec(4 * 3, 1.0, &mut rng);
        let loss = |m: &Mlp, x: &[f32]| -> f64 {
            m.forward(x)
                .0
                .iter()
                .zip(&c)
                .map(|(&a, &b)| f64::from(a * b))
                .sum()
        };
        let (_, cache) = mlp.forward(&x);
        let mut g = mlp.zeros_like();
        let dx = mlp.backward(&cache, &c, &mut g);
        check_param_grads(&mlp, &g, |m| loss(m, &x), 1e-3, 0.01);
        check_input_grad(&x, &dx, |x| loss(&mlp, x), 1e-3, 0.01);
    }
}
