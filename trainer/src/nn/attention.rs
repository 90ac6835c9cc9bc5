//! Multi-head single-query attention pooling, reassociated (docs/NETWORK.md).
//!
//! Tokens T: (batch, n_tok, d) with a presence mask (batch, n_tok); the query comes from
//! token 0 of each row (the own token). With `d_h = d / H` and `W_{k,h}` the rows
//! `h·d_h .. (h+1)·d_h` of `W_k` (likewise `W_{v,h}`, `b_{v,h}`):
//!
//! ```text
//! q    = W_q t_0 + b_q                        (d), heads q_h (d_h)
//! r_h  = W_{k,h}ᵀ q_h                          (d)   key projection never runs per token
//! s_hj = t_j · r_h / √d_h                      present j only
//! α_h  = softmax_j(s_hj)
//! p_h  = Σ_j α_hj t_j                          (d)
//! o_h  = W_{v,h} p_h + b_{v,h}                 (d_h) value projection runs once per head
//! c    = W_o concat_h(o_h) + b_o               (d)   output: (batch, d)
//! ```
//!
//! Backward (per row, head): `dp_h = W_{v,h}ᵀ do_h`, `dα_hj = dp_h · t_j`,
//! `ds_hj = α_hj (dα_hj − Σ_k α_hk dα_hk)`, `dt_j += α_hj dp_h + ds_hj r_h / √d_h`,
//! `dr_h = Σ_j ds_hj t_j / √d_h`, `dW_{k,h} += q_hᵀ dr_h`, `dq_h = W_{k,h} dr_h`.
//! A row with no present token pools to zero (the own token is always present in DSRNet).

use rand::Rng;

use super::kernels::{
    add_col_sums, axpy, dot, exp_fast, gemm_ab, gemm_abt, gemm_atb, View, ViewMut,
};
use super::linear::{uniform_fan_in, Linear};
use super::params::{visit_prefixed, visit_prefixed_mut, ParamError, Parameters};

/// Attention pooling over a token set, query from token 0.
#[derive(Clone, Debug, PartialEq)]
pub struct AttentionPool {
    n_heads: usize,
    q: Linear,
    /// W_k, (d, d) row-major; no bias (it cancels in the softmax).
    k_w: Vec<f32>,
    v: Linear,
    o: Linear,
}

/// What attention saves for backward.
#[derive(Clone, Debug, Default)]
pub struct AttentionCache {
    batch: usize,
    n_tok: usize,
    /// q, (batch, d).
    q: Vec<f32>,
    /// r, (batch, H, d).
    r: Vec<f32>,
    /// α, (batch, H, n_tok); zero for absent tokens.
    alpha: Vec<f32>,
    /// p, (batch, H, d).
    p: Vec<f32>,
    /// concat_h o_h, (batch, d).
    o: Vec<f32>,
    /// Input copy, kept only by [`AttentionPool::forward`].
    tokens: Vec<f32>,
    /// Mask copy, kept only by [`AttentionPool::forward`].
    mask: Vec<bool>,
}

/// Reusable backward buffers of [`AttentionPool::backward_into`] (no allocation per step).
#[derive(Clone, Debug, Default)]
pub struct AttentionScratch {
    d_o: Vec<f32>,
    dp: Vec<f32>,
    dr: Vec<f32>,
    dq: Vec<f32>,
    da: Vec<f32>,
}

/// `buf` resized to `n` values; contents unspecified unless `zero`.
pub(crate) fn sized(buf: &mut Vec<f32>, n: usize, zero: bool) -> &mut [f32] {
    if zero {
        buf.clear();
    }
    buf.resize(n, 0.0);
    &mut buf[..n]
}

impl AttentionCache {
    /// Attention weights α, (batch, H, n_tok).
    pub fn alpha(&self) -> &[f32] {
        &self.alpha
    }
}

impl AttentionPool {
    /// Attention from given weights: q, v, o are (d → d) layers, `k_w` is W_k (d, d).
    pub fn new(
        n_heads: usize,
        q: Linear,
        k_w: Vec<f32>,
        v: Linear,
        o: Linear,
    ) -> Result<Self, ParamError> {
        let d = q.d_out();
        for (name, l) in [("attn.q", &q), ("attn.v", &v), ("attn.o", &o)] {
            if l.d_in() != d || l.d_out() != d {
                return Err(ParamError::BadTensor {
                    name,
                    expected: d * d,
                    found: l.d_in() * l.d_out(),
                });
            }
        }
        if k_w.len() != d * d {
            return Err(ParamError::BadTensor {
                name: "attn.k.w",
                expected: d * d,
                found: k_w.len(),
            });
        }
        if n_heads == 0 || d % n_heads != 0 {
            return Err(ParamError::BadTensor {
                name: "attention heads (must divide d)",
                expected: d,
                found: n_heads,
            });
        }
        Ok(AttentionPool {
            n_heads,
            q,
            k_w,
            v,
            o,
        })
    }

    /// Random weights for `d` = d_model and `n_heads` heads (`n_heads` must divide `d`).
    pub fn init<R: Rng + ?Sized>(d: usize, n_heads: usize, rng: &mut R) -> Self {
        assert!(
            n_heads > 0 && d % n_heads == 0,
            "n_heads {n_heads} must divide d {d}"
        );
        let q = Linear::init(d, d, rng);
        let k_w = uniform_fan_in(d * d, d, rng);
        let v = Linear::init(d, d, rng);
        let o = Linear::init(d, d, rng);
        AttentionPool {
            n_heads,
            q,
            k_w,
            v,
            o,
        }
    }

    /// Token size d.
    pub fn d(&self) -> usize {
        self.q.d_out()
    }

    /// Number of heads H.
    pub fn n_heads(&self) -> usize {
        self.n_heads
    }

    /// Pools `tokens` (batch, n_tok, d) under `mask` (batch, n_tok) into (batch, d).
    pub fn forward(
        &self,
        tokens: &[f32],
        n_tok: usize,
        mask: &[bool],
    ) -> (Vec<f32>, AttentionCache) {
        let batch = mask.len() / n_tok;
        let d = self.d();
        let mut out = vec![0.0; batch * d];
        let mut cache = AttentionCache::default();
        self.forward_into(
            tokens,
            n_tok,
            mask,
            ViewMut::new(&mut out, batch, d),
            &mut cache,
        );
        cache.tokens = tokens.to_vec();
        cache.mask = mask.to_vec();
        (out, cache)
    }

    /// Adds the parameter gradients into `grads` and returns dL/dT (batch, n_tok, d).
    pub fn backward(
        &self,
        cache: &AttentionCache,
        dc: &[f32],
        grads: &mut AttentionPool,
    ) -> Vec<f32> {
        let mut dt = vec![0.0; cache.tokens.len()];
        let dc = View::new(dc, cache.batch, self.d());
        let mut scratch = AttentionScratch::default();
        self.backward_into(
            cache,
            &cache.tokens,
            &cache.mask,
            dc,
            grads,
            &mut dt,
            &mut scratch,
        );
        dt
    }

    /// Forward writing c into `out` (batch, d), which may be a column block of a wider buffer.
    pub fn forward_into(
        &self,
        tokens: &[f32],
        n_tok: usize,
        mask: &[bool],
        mut out: ViewMut<'_>,
        cache: &mut AttentionCache,
    ) {
        let (d, n_heads) = (self.d(), self.n_heads);
        let d_h = d / n_heads;
        let batch = mask.len() / n_tok;
        assert_eq!(mask.len(), batch * n_tok, "mask shape");
        assert_eq!(tokens.len(), batch * n_tok * d, "token shape");
        assert_eq!((out.rows(), out.cols()), (batch, d), "output shape");
        cache.batch = batch;
        cache.n_tok = n_tok;
        cache.q.resize(batch * d, 0.0);
        cache.r.resize(batch * n_heads * d, 0.0);
        cache.alpha.resize(batch * n_heads * n_tok, 0.0);
        cache.p.resize(batch * n_heads * d, 0.0);
        cache.o.resize(batch * d, 0.0);

        // 1. q for every row in one GEMM, from the own tokens (row stride n_tok·d).
        let tok0 = View::strided(tokens, batch, d, n_tok * d);
        self.q
            .forward_view(tok0, ViewMut::new(&mut cache.q, batch, d));
        // 2. r_h = W_{k,h}ᵀ q_h: one GEMM per head, (batch, d_h)·(d_h, d).
        let k_w = View::new(&self.k_w, d, d);
        for h in 0..n_heads {
            let dst = ViewMut::new(&mut cache.r, batch, n_heads * d).into_cols(h * d, d);
            gemm_ab(
                dst,
                false,
                View::new(&cache.q, batch, d).cols_range(h * d_h, d_h),
                k_w.rows_range(h * d_h, d_h),
            );
        }
        // 3. Scores, softmax and pooling per row and head.
        let scale = 1.0 / (d_h as f32).sqrt();
        for b in 0..batch {
            let toks = &tokens[b * n_tok * d..(b + 1) * n_tok * d];
            let m = &mask[b * n_tok..(b + 1) * n_tok];
            for h in 0..n_heads {
                let bh = b * n_heads + h;
                let r = &cache.r[bh * d..(bh + 1) * d];
                let a = &mut cache.alpha[bh * n_tok..(bh + 1) * n_tok];
                let mut max_s = f32::NEG_INFINITY;
                for j in 0..n_tok {
                    if m[j] {
                        let s = dot(&toks[j * d..(j + 1) * d], r) * scale;
                        a[j] = s;
                        max_s = max_s.max(s);
                    } else {
                        a[j] = 0.0;
                    }
                }
                let p = &mut cache.p[bh * d..(bh + 1) * d];
                p.fill(0.0);
                if max_s == f32::NEG_INFINITY {
                    continue; // nothing present: pool to zero
                }
                let mut sum = 0.0;
                for (aj, &mj) in a.iter_mut().zip(m) {
                    let e = exp_fast(*aj - max_s);
                    *aj = if mj { e } else { 0.0 };
                    sum += *aj;
                }
                let inv = 1.0 / sum;
                for j in 0..n_tok {
                    if m[j] {
                        a[j] *= inv;
                        axpy(p, a[j], &toks[j * d..(j + 1) * d]);
                    }
                }
            }
        }
        // 4. o_h = W_{v,h} p_h + b_{v,h}: one GEMM per head, (batch, d)·(d, d_h).
        for h in 0..n_heads {
            let dst = ViewMut::new(&mut cache.o, batch, d).into_cols(h * d_h, d_h);
            let p_h = View::new(&cache.p, batch, n_heads * d).cols_range(h * d, d);
            gemm_abt(dst, false, p_h, self.v.weight().rows_range(h * d_h, d_h));
        }
        for row in cache.o.chunks_exact_mut(d) {
            axpy(row, 1.0, self.v.bias());
        }
        // 5. c = W_o o + b_o.
        self.o.forward_view(View::new(&cache.o, batch, d), out.rb());
    }

    /// Backward of [`AttentionPool::forward_into`]: adds the parameter gradients into `grads`
    /// and dL/dT into `dtokens` (batch, n_tok, d).
    // The inputs are exactly forward's inputs, the cache, the two outputs and the scratch;
    // bundling them would only rename them.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_into(
        &self,
        cache: &AttentionCache,
        tokens: &[f32],
        mask: &[bool],
        dc: View<'_>,
        grads: &mut AttentionPool,
        dtokens: &mut [f32],
        scratch: &mut AttentionScratch,
    ) {
        let (d, n_heads) = (self.d(), self.n_heads);
        let d_h = d / n_heads;
        let (batch, n_tok) = (cache.batch, cache.n_tok);
        assert_eq!((dc.rows(), dc.cols()), (batch, d), "dc shape");
        assert_eq!(dtokens.len(), batch * n_tok * d, "dtokens shape");

        // 5. c = W_o o + b_o
        let o = View::new(&cache.o, batch, d);
        self.o.backward_params(o, dc, &mut grads.o);
        let d_o = sized(&mut scratch.d_o, batch * d, false);
        self.o
            .backward_input(dc, ViewMut::new(d_o, batch, d), false);
        // 4. o_h = W_{v,h} p_h + b_{v,h}
        let d_o = View::new(d_o, batch, d);
        add_col_sums(&mut grads.v.b, d_o);
        let dp = sized(&mut scratch.dp, batch * n_heads * d, false);
        for h in 0..n_heads {
            let do_h = d_o.cols_range(h * d_h, d_h);
            let p_h = View::new(&cache.p, batch, n_heads * d).cols_range(h * d, d);
            let gw = &mut grads.v.w[h * d_h * d..(h + 1) * d_h * d];
            gemm_atb(ViewMut::new(gw, d_h, d), true, do_h, p_h);
            let dst = ViewMut::new(&mut *dp, batch, n_heads * d).into_cols(h * d, d);
            gemm_ab(dst, false, do_h, self.v.weight().rows_range(h * d_h, d_h));
        }
        // 3. pooling and softmax, per row and head
        let scale = 1.0 / (d_h as f32).sqrt();
        let dr = sized(&mut scratch.dr, batch * n_heads * d, true);
        let da = sized(&mut scratch.da, n_tok, false);
        for b in 0..batch {
            let toks = &tokens[b * n_tok * d..(b + 1) * n_tok * d];
            let dtoks = &mut dtokens[b * n_tok * d..(b + 1) * n_tok * d];
            let m = &mask[b * n_tok..(b + 1) * n_tok];
            for h in 0..n_heads {
                let bh = b * n_heads + h;
                let a = &cache.alpha[bh * n_tok..(bh + 1) * n_tok];
                let dp_h = &dp[bh * d..(bh + 1) * d];
                let r = &cache.r[bh * d..(bh + 1) * d];
                let mut a_da = 0.0;
                for j in 0..n_tok {
                    if m[j] {
                        da[j] = dot(dp_h, &toks[j * d..(j + 1) * d]);
                        a_da += a[j] * da[j];
                    }
                }
                let dr_h = &mut dr[bh * d..(bh + 1) * d];
                for j in 0..n_tok {
                    if m[j] {
                        let ds = a[j] * (da[j] - a_da) * scale;
                        let dt = &mut dtoks[j * d..(j + 1) * d];
                        let t = &toks[j * d..(j + 1) * d];
                        // dt_j += α_j dp_h + ds r_h and dr_h += ds t_j in one pass.
                        for (((dtc, drc), (&dpc, &rc)), &tc) in dt
                            .iter_mut()
                            .zip(dr_h.iter_mut())
                            .zip(dp_h.iter().zip(r))
                            .zip(t)
                        {
                            *dtc += a[j] * dpc + ds * rc;
                            *drc += ds * tc;
                        }
                    }
                }
            }
        }
        // 2. r_h = W_{k,h}ᵀ q_h
        let dq = sized(&mut scratch.dq, batch * d, false);
        let q = View::new(&cache.q, batch, d);
        let k_w = View::new(&self.k_w, d, d);
        for h in 0..n_heads {
            let q_h = q.cols_range(h * d_h, d_h);
            let dr_h = View::new(dr, batch, n_heads * d).cols_range(h * d, d);
            let gk = &mut grads.k_w[h * d_h * d..(h + 1) * d_h * d];
            gemm_atb(ViewMut::new(gk, d_h, d), true, q_h, dr_h);
            let dst = ViewMut::new(&mut *dq, batch, d).into_cols(h * d_h, d_h);
            gemm_abt(dst, false, dr_h, k_w.rows_range(h * d_h, d_h));
        }
        // 1. q = W_q t_0 + b_q
        let dq = View::new(dq, batch, d);
        let tok0 = View::strided(tokens, batch, d, n_tok * d);
        self.q.backward_params(tok0, dq, &mut grads.q);
        self.q
            .backward_input(dq, ViewMut::strided(dtokens, batch, d, n_tok * d), true);
    }
}

impl Parameters for AttentionPool {
    fn visit(&self, f: &mut dyn FnMut(&str, &[f32])) {
        visit_prefixed("q", &self.q, f);
        f("k.w", &self.k_w);
        visit_prefixed("v", &self.v, f);
        visit_prefixed("o", &self.o, f);
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&str, &mut [f32])) {
        visit_prefixed_mut("q", &mut self.q, f);
        f("k.w", &mut self.k_w);
        visit_prefixed_mut("v", &mut self.v, f);
        visit_prefixed_mut("o", &mut self.o, f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grads, rand_vec};
    use crate::nn::params::ParametersExt;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Plain per-token multi-head attention (keys and values projected per token), the
    /// definition the reassociation must reproduce.
    fn naive(att: &AttentionPool, tokens: &[f32], n_tok: usize, mask: &[bool]) -> Vec<f32> {
        let d = att.d();
        let d_h = d / att.n_heads;
        let batch = mask.len() / n_tok;
        let mut out = Vec::new();
        for b in 0..batch {
            let t = |j: usize| &tokens[(b * n_tok + j) * d..(b * n_tok + j + 1) * d];
            let (q, _) = att.q.forward(t(0));
            let mut concat = vec![0.0f32; d];
            for h in 0..att.n_heads {
                let rows = h * d_h..(h + 1) * d_h;
                let mut scores = Vec::new();
                let mut values = Vec::new();
                for j in (0..n_tok).filter(|&j| mask[b * n_tok + j]) {
                    let k: Vec<f32> = rows
                        .clone()
                        .map(|i| dot(&att.k_w[i * d..(i + 1) * d], t(j)))
                        .collect();
                    let (v, _) = att.v.forward(t(j));
                    scores.push(dot(&q[rows.clone()], &k) / (d_h as f32).sqrt());
                    values.push(v[rows.clone()].to_vec());
                }
                let mx = scores.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
                let z: f32 = scores.iter().map(|s| (s - mx).exp()).sum();
                for (s, v) in scores.iter().zip(&values) {
                    axpy(&mut concat[rows.clone()], (s - mx).exp() / z, v);
                }
            }
            out.extend(att.o.forward(&concat).0);
        }
        out
    }

    fn setup() -> (AttentionPool, Vec<f32>, Vec<bool>, usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (d, heads, n_tok, batch) = (8, 2, 5, 4);
        let att = AttentionPool::init(d, heads, &mut rng);
        let tokens = rand_vec(batch * n_tok * d, 1.0, &mut rng);
        // Row 0 full, row 1 only the own token, rows 2 and 3 with gaps in the mask.
        let mask = [
            [true, true, true, true, true],
            [true, false, false, false, false],
            [true, false, true, true, false],
            [true, true, false, false, true],
        ]
        .concat();
        (att, tokens, mask, n_tok)
    }

    #[test]
    fn reassociated_attention_matches_per_token_attention() {
        let (att, tokens, mask, n_tok) = setup();
        let (fast, _) = att.forward(&tokens, n_tok, &mask);
        let slow = naive(&att, &tokens, n_tok, &mask);
        for (a, b) in fast.iter().zip(&slow) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn absent_tokens_do_not_change_the_output() {
        let (att, mut tokens, mask, n_tok) = setup();
        let (before, _) = att.forward(&tokens, n_tok, &mask);
        for (i, m) in mask.iter().enumerate() {
            if !m {
                tokens[i * 8..(i + 1) * 8].fill(123.0);
            }
        }
        let (after, _) = att.forward(&tokens, n_tok, &mask);
        assert_eq!(before, after);
    }

    // Checks dL/dθ (W_q, b_q, W_k, W_v, b_v, W_o, b_o) and dL/dT of L = Σ c ⊙ attn(T; mask)
    // against central differences; absent tokens must get zero gradient.
    #[test]
    fn attention_gradients_match_finite_differences() {
        let (att, tokens, mask, n_tok) = setup();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let c = rand_vec(4 * 8, 1.0, &mut rng);
        let loss = |a: &AttentionPool, t: &[f32]| -> f64 {
            let (y, _) = a.forward(t, n_tok, &mask);
            y.iter().zip(&c).map(|(&a, &b)| f64::from(a * b)).sum()
        };
        let (_, cache) = att.forward(&tokens, n_tok, &mask);
        let mut g = att.zeros_like();
        let dt = att.backward(&cache, &c, &mut g);
        for (i, m) in mask.iter().enumerate() {
            if !m {
                assert!(dt[i * 8..(i + 1) * 8].iter().all(|&v| v == 0.0));
            }
        }
        check_param_grads(&att, &g, |a| loss(a, &tokens), 1e-2, 0.01);
        check_input_grad(&tokens, &dt, |t| loss(&att, t), 1e-2, 0.01);
    }
}
