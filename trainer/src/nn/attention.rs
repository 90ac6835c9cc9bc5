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
//!
//! Per-kind attention ([`Attention::PerKind`]) pools each agent twice: the caller passes two
//! token rows per agent (`pools` = 2), both holding every token, the first masked to e_0 and
//! the UAVs, the second to e_0 and the obstacles. Every step above then runs unchanged over
//! those rows, so `concat_h o_h` of an agent's two rows, read back to back, is
//! `o = [o_uav ; o_obs]` (2d), and `W_o` is (d, 2d). Shared attention has one row per agent.

use dsrnet_runtime::Attention;
use rand::Rng;

use super::kernels::{
    add_col_sums, axpy, combine_rows, dispatch, dots, exp_fast, gemm_ab, gemm_abt, gemm_atb,
    pair_combination, View, ViewMut,
};
use super::linear::{uniform_fan_in, Linear};
use super::params::{visit_prefixed, visit_prefixed_mut, ParamError, Parameters};

/// Attention pooling over a token set, query from token 0.
#[derive(Clone, Debug, PartialEq)]
pub struct AttentionPool {
    n_heads: usize,
    /// One token row per agent (shared) or two (per-kind); `o` reads `n_pools · d` values.
    attention: Attention,
    q: Linear,
    /// W_k, (d, d) row-major; no bias (it cancels in the softmax).
    k_w: Vec<f32>,
    v: Linear,
    o: Linear,
}

/// What attention saves for backward.
#[derive(Clone, Debug, Default)]
pub struct AttentionCache {
    /// Token rows: agents × pools.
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
    /// concat_h o_h, (batch, d) = (agents, pools · d).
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
    /// Attention from given weights: q, v are (d → d) layers, `k_w` is W_k (d, d), o is
    /// (d → d) for shared attention and (2d → d) for per-kind, which is how it is told apart.
    pub fn new(
        n_heads: usize,
        q: Linear,
        k_w: Vec<f32>,
        v: Linear,
        o: Linear,
    ) -> Result<Self, ParamError> {
        let d = q.d_out();
        let attention = if o.d_in() == 2 * d && d > 0 {
            Attention::PerKind
        } else {
            Attention::Shared
        };
        let o_in = attention.n_pools() * d;
        for (name, l, d_in) in [("attn.q", &q, d), ("attn.v", &v, d), ("attn.o", &o, o_in)] {
            if l.d_in() != d_in || l.d_out() != d {
                return Err(ParamError::BadTensor {
                    name,
                    expected: d_in * d,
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
            attention,
            q,
            k_w,
            v,
            o,
        })
    }

    /// Random weights for `d` = d_model and `n_heads` heads (`n_heads` must divide `d`),
    /// shared attention.
    pub fn init<R: Rng + ?Sized>(d: usize, n_heads: usize, rng: &mut R) -> Self {
        Self::init_with(d, n_heads, Attention::Shared, rng)
    }

    /// Random weights as [`AttentionPool::init`] for either attention; the draws are the same
    /// up to `W_o`, which per-kind draws at fan-in 2d.
    pub fn init_with<R: Rng + ?Sized>(
        d: usize,
        n_heads: usize,
        attention: Attention,
        rng: &mut R,
    ) -> Self {
        assert!(
            n_heads > 0 && d % n_heads == 0,
            "n_heads {n_heads} must divide d {d}"
        );
        let q = Linear::init(d, d, rng);
        let k_w = uniform_fan_in(d * d, d, rng);
        let v = Linear::init(d, d, rng);
        let o = Linear::init(attention.n_pools() * d, d, rng);
        AttentionPool {
            n_heads,
            attention,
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

    /// Shared or per-kind pooling.
    pub fn attention(&self) -> Attention {
        self.attention
    }

    /// Token rows per agent: 1 (shared) or 2 (per-kind; UAV pool, then obstacle pool).
    pub fn n_pools(&self) -> usize {
        self.attention.n_pools()
    }

    /// Pools `tokens` (batch, n_tok, d) under `mask` (batch, n_tok) into
    /// (batch / [`AttentionPool::n_pools`], d).
    pub fn forward(
        &self,
        tokens: &[f32],
        n_tok: usize,
        mask: &[bool],
    ) -> (Vec<f32>, AttentionCache) {
        let agents = mask.len() / n_tok / self.n_pools();
        let d = self.d();
        let mut out = vec![0.0; agents * d];
        let mut cache = AttentionCache::default();
        self.forward_into(
            tokens,
            n_tok,
            mask,
            ViewMut::new(&mut out, agents, d),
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
        let dc = View::new(dc, cache.batch / self.n_pools(), self.d());
        let mut scratch = AttentionScratch::default();
        self.backward_into(
            cache,
            &cache.tokens,
            &cache.mask,
            dc,
            grads,
            (&mut dt, true),
            &mut scratch,
        );
        dt
    }

    /// Forward writing c into `out` (agents, d), which may be a column block of a wider
    /// buffer; `tokens` and `mask` hold [`AttentionPool::n_pools`] rows per agent.
    pub fn forward_into(
        &self,
        tokens: &[f32],
        n_tok: usize,
        mask: &[bool],
        mut out: ViewMut<'_>,
        cache: &mut AttentionCache,
    ) {
        let (d, n_heads) = (self.d(), self.n_heads);
        let batch = mask.len() / n_tok;
        assert_eq!(mask.len(), batch * n_tok, "mask shape");
        assert_eq!(tokens.len(), batch * n_tok * d, "token shape");
        let pools = self.n_pools();
        assert_eq!(batch % pools, 0, "token rows: {pools} per agent");
        assert_eq!((out.rows(), out.cols()), (batch / pools, d), "output shape");
        // 1.–2. q and r.
        self.project_query(tokens, n_tok, batch, cache);
        // 3. Scores, softmax and pooling per row, all heads at once.
        dispatch(PoolForward {
            tokens,
            mask,
            r: &cache.r,
            alpha: &mut cache.alpha,
            p: &mut cache.p,
            shape: RowShape { n_tok, d, n_heads },
        });
        // 4. o.
        self.project_values(batch, cache);
        // 5. c = W_o o + b_o, o read as (agents, pools · d): an agent's rows back to back.
        self.o
            .forward_into(View::new(&cache.o, batch / pools, pools * d), out.rb());
    }

    /// What [`AttentionPool::forward_into`] saves for backward, rebuilt from the tokens and
    /// that forward's α (batch, H, n_tok): q, r, p and o, bit-identical to the forward's,
    /// without recomputing the scores, the softmax or the output layer.
    pub(crate) fn restore_into(
        &self,
        tokens: &[f32],
        n_tok: usize,
        mask: &[bool],
        alpha: &[f32],
        cache: &mut AttentionCache,
    ) {
        let (d, n_heads) = (self.d(), self.n_heads);
        let batch = mask.len() / n_tok;
        assert_eq!(alpha.len(), batch * n_heads * n_tok, "alpha shape");
        self.project_query(tokens, n_tok, batch, cache);
        cache.alpha.clear();
        cache.alpha.extend_from_slice(alpha);
        dispatch(Pool {
            tokens,
            mask,
            alpha: &cache.alpha,
            p: &mut cache.p,
            shape: RowShape { n_tok, d, n_heads },
        });
        self.project_values(batch, cache);
    }

    /// Steps 1 and 2 of the forward: q and r of every row, into `cache`.
    fn project_query(
        &self,
        tokens: &[f32],
        n_tok: usize,
        batch: usize,
        cache: &mut AttentionCache,
    ) {
        let (d, n_heads) = (self.d(), self.n_heads);
        let d_h = d / n_heads;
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
            .forward_into(tok0, ViewMut::new(&mut cache.q, batch, d));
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
    }

    /// Step 4 of the forward: o from p, into `cache`.
    fn project_values(&self, batch: usize, cache: &mut AttentionCache) {
        let (d, n_heads) = (self.d(), self.n_heads);
        let d_h = d / n_heads;
        // 4. o_h = W_{v,h} p_h + b_{v,h}: one GEMM per head, (batch, d)·(d, d_h).
        for h in 0..n_heads {
            let dst = ViewMut::new(&mut cache.o, batch, d).into_cols(h * d_h, d_h);
            let p_h = View::new(&cache.p, batch, n_heads * d).cols_range(h * d, d);
            gemm_abt(dst, false, p_h, self.v.weight().rows_range(h * d_h, d_h));
        }
        for row in cache.o.chunks_exact_mut(d) {
            axpy(row, 1.0, self.v.bias());
        }
    }

    /// Backward of [`AttentionPool::forward_into`]: adds the parameter gradients into `grads`
    /// and dL/dT into `dtokens` (batch, n_tok, d).
    ///
    /// With `dtokens_add` false the pooling path overwrites the present tokens' rows instead
    /// (same bits as zeroing `dtokens` first) and leaves the absent tokens' rows as they were,
    /// so a caller that reads only present tokens need not zero the buffer; the query path is
    /// added into token 0's rows either way (token 0 is present in DSRNet).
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
        (dtokens, dtokens_add): (&mut [f32], bool),
        scratch: &mut AttentionScratch,
    ) {
        let (d, n_heads) = (self.d(), self.n_heads);
        let d_h = d / n_heads;
        let (batch, n_tok) = (cache.batch, cache.n_tok);
        let pools = self.n_pools();
        let agents = batch / pools;
        assert_eq!((dc.rows(), dc.cols()), (agents, d), "dc shape");
        assert_eq!(dtokens.len(), batch * n_tok * d, "dtokens shape");

        // 5. c = W_o o + b_o, o as (agents, pools · d)
        let o = View::new(&cache.o, agents, pools * d);
        self.o.backward_params(o, dc, &mut grads.o);
        let d_o = sized(&mut scratch.d_o, batch * d, false);
        self.o
            .backward_input_into(dc, ViewMut::new(d_o, agents, pools * d), false);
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
        // 3. pooling and softmax, per row, all heads at once
        let dr = sized(&mut scratch.dr, batch * n_heads * d, false);
        let da = sized(&mut scratch.da, n_heads * n_tok, false);
        dispatch(PoolBackward {
            tokens,
            mask,
            alpha: &cache.alpha,
            r: &cache.r,
            dp,
            dtokens,
            add: dtokens_add,
            dr,
            da,
            shape: RowShape { n_tok, d, n_heads },
        });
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
            .backward_input_into(dq, ViewMut::strided(dtokens, batch, d, n_tok * d), true);
    }
}

/// Sizes of one row's token set: `n_tok` tokens of size `d`, `n_heads` heads.
#[derive(Clone, Copy)]
struct RowShape {
    n_tok: usize,
    d: usize,
    n_heads: usize,
}

impl RowShape {
    /// Rows in a batch whose mask has `mask_len` entries.
    fn rows(self, mask_len: usize) -> usize {
        mask_len / self.n_tok.max(1)
    }

    /// Row `b`'s tokens (n_tok, d).
    fn tokens(self, b: usize) -> core::ops::Range<usize> {
        let td = self.n_tok * self.d;
        b * td..(b + 1) * td
    }

    /// Row `b`'s mask (n_tok).
    fn mask(self, b: usize) -> core::ops::Range<usize> {
        b * self.n_tok..(b + 1) * self.n_tok
    }

    /// Row `b`'s per-head vectors (H, d): r, p, dp, dr.
    fn heads(self, b: usize) -> core::ops::Range<usize> {
        let hd = self.n_heads * self.d;
        b * hd..(b + 1) * hd
    }

    /// Row `b`'s per-head token weights (H, n_tok): α, dα.
    fn weights(self, b: usize) -> core::ops::Range<usize> {
        let ht = self.n_heads * self.n_tok;
        b * ht..(b + 1) * ht
    }

    /// The score scale 1/√d_h.
    fn scale(self) -> f32 {
        1.0 / ((self.d / self.n_heads) as f32).sqrt()
    }
}

/// Step 3 of the forward over a whole batch: α (batch, H, n_tok) and p (batch, H, d) from
/// the tokens and r (batch, H, d). A struct so [`dispatch`] can compile it for wide SIMD.
struct PoolForward<'a> {
    tokens: &'a [f32],
    mask: &'a [bool],
    r: &'a [f32],
    alpha: &'a mut [f32],
    p: &'a mut [f32],
    shape: RowShape,
}

impl pulp::WithSimd for PoolForward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let sh = self.shape;
        for b in 0..sh.rows(self.mask.len()) {
            pool_row(
                &self.tokens[sh.tokens(b)],
                &self.mask[sh.mask(b)],
                &self.r[sh.heads(b)],
                &mut self.alpha[sh.weights(b)],
                &mut self.p[sh.heads(b)],
                sh,
            );
        }
    }
}

/// `put(h, t · rows_h)` for every head row of `rows` (H, d), up to eight heads per [`dots`].
#[inline(always)]
fn head_dots(t: &[f32], rows: &[f32], mut put: impl FnMut(usize, f32)) {
    let d = t.len();
    let mut buf = [0.0f32; 8];
    for (g, group) in rows.chunks(8 * d).enumerate() {
        let out = &mut buf[..group.len() / d];
        dots(t, group, out);
        for (i, &v) in out.iter().enumerate() {
            put(g * 8 + i, v);
        }
    }
}

/// One row: `s_hj = t_j · r_h / √d_h` (present j), `α_h = softmax_j(s_h)`, `p_h = Σ_j α_hj t_j`.
/// `a`: (H, n_tok), zero for absent tokens; `p`: (H, d), zero when nothing is present.
#[inline(always)]
fn pool_row(toks: &[f32], m: &[bool], r: &[f32], a: &mut [f32], p: &mut [f32], shape: RowShape) {
    let RowShape { n_tok, d, .. } = shape;
    let scale = shape.scale();
    // Scores, token-major: each token row is read once for all heads.
    for j in 0..n_tok {
        if m[j] {
            head_dots(&toks[j * d..(j + 1) * d], r, |h, v| {
                a[h * n_tok + j] = v * scale
            });
        }
    }
    p.fill(0.0);
    if !m.iter().any(|&x| x) {
        a.fill(0.0);
        return; // nothing present: pool to zero
    }
    for a_h in a.chunks_exact_mut(n_tok) {
        let mut max_s = f32::NEG_INFINITY;
        for (&v, &mj) in a_h.iter().zip(m) {
            if mj {
                max_s = max_s.max(v);
            }
        }
        // Branch-free over all tokens so the exponentials vectorise; the sum stays in order.
        for (aj, &mj) in a_h.iter_mut().zip(m) {
            let e = exp_fast(*aj - max_s);
            *aj = if mj { e } else { 0.0 };
        }
        let mut sum = 0.0;
        for &aj in a_h.iter() {
            sum += aj;
        }
        let inv = 1.0 / sum;
        for aj in a_h.iter_mut() {
            *aj *= inv;
        }
    }
    pool_with_weights(toks, m, a, p, shape);
}

/// `p_h = Σ_j α_hj t_j` for every head of one row, summed over j in order.
#[inline(always)]
fn pool_with_weights(toks: &[f32], m: &[bool], a: &[f32], p: &mut [f32], shape: RowShape) {
    let RowShape { n_tok, d, .. } = shape;
    for (h, p_h) in p.chunks_exact_mut(d).enumerate() {
        combine_rows(p_h, false, &a[h * n_tok..(h + 1) * n_tok], toks, m);
    }
}

/// The pooling half of step 3 from a known α: p (batch, H, d).
struct Pool<'a> {
    tokens: &'a [f32],
    mask: &'a [bool],
    alpha: &'a [f32],
    p: &'a mut [f32],
    shape: RowShape,
}

impl pulp::WithSimd for Pool<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let sh = self.shape;
        for b in 0..sh.rows(self.mask.len()) {
            pool_with_weights(
                &self.tokens[sh.tokens(b)],
                &self.mask[sh.mask(b)],
                &self.alpha[sh.weights(b)],
                &mut self.p[sh.heads(b)],
                sh,
            );
        }
    }
}

/// Step 3 of the backward over a whole batch given dp: writes dr, and dT of the present
/// tokens (added to what `dtokens` holds when `add`; absent tokens' rows are not touched).
struct PoolBackward<'a> {
    tokens: &'a [f32],
    mask: &'a [bool],
    alpha: &'a [f32],
    r: &'a [f32],
    dp: &'a [f32],
    dtokens: &'a mut [f32],
    add: bool,
    dr: &'a mut [f32],
    /// Scratch dα, (H, n_tok).
    da: &'a mut [f32],
    shape: RowShape,
}

impl pulp::WithSimd for PoolBackward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let sh = self.shape;
        let RowShape { n_tok, d, n_heads } = sh;
        let scale = sh.scale();
        let da = self.da;
        // Column j of α and ds, gathered per token.
        let (mut wa, mut wd) = (vec![0.0f32; n_heads], vec![0.0f32; n_heads]);
        for b in 0..sh.rows(self.mask.len()) {
            let toks = &self.tokens[sh.tokens(b)];
            let dtoks = &mut self.dtokens[sh.tokens(b)];
            let m = &self.mask[sh.mask(b)];
            let a = &self.alpha[sh.weights(b)];
            let dp = &self.dp[sh.heads(b)];
            let r = &self.r[sh.heads(b)];
            let dr = &mut self.dr[sh.heads(b)];
            // dα_hj = dp_h · t_j, token-major like the forward scores.
            for j in 0..n_tok {
                if m[j] {
                    head_dots(&toks[j * d..(j + 1) * d], dp, |h, v| da[h * n_tok + j] = v);
                }
            }
            // ds_hj = α_hj (dα_hj − Σ_k α_hk dα_hk) / √d_h, in place of dα.
            for h in 0..n_heads {
                let (a_h, da_h) = (
                    &a[h * n_tok..(h + 1) * n_tok],
                    &mut da[h * n_tok..(h + 1) * n_tok],
                );
                let mut a_da = 0.0;
                for j in 0..n_tok {
                    if m[j] {
                        a_da += a_h[j] * da_h[j];
                    }
                }
                for j in 0..n_tok {
                    da_h[j] = if m[j] {
                        a_h[j] * (da_h[j] - a_da) * scale
                    } else {
                        0.0
                    };
                }
            }
            // dt_j += Σ_h α_hj dp_h + ds_hj r_h (over h in order), dr_h += Σ_j ds_hj t_j (over j).
            for j in 0..n_tok {
                if m[j] {
                    for h in 0..n_heads {
                        (wa[h], wd[h]) = (a[h * n_tok + j], da[h * n_tok + j]);
                    }
                    let dt_j = &mut dtoks[j * d..(j + 1) * d];
                    pair_combination(dt_j, self.add, &wa, dp, &wd, r);
                }
            }
            for (h, dr_h) in dr.chunks_exact_mut(d).enumerate() {
                combine_rows(dr_h, false, &da[h * n_tok..(h + 1) * n_tok], toks, m);
            }
        }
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
    use crate::nn::kernels::dot;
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
    fn restoring_from_alpha_rebuilds_the_forward_cache_bit_for_bit() {
        let (att, tokens, mask, n_tok) = setup();
        let (_, fwd) = att.forward(&tokens, n_tok, &mask);
        let mut back = AttentionCache::default();
        att.restore_into(&tokens, n_tok, &mask, fwd.alpha(), &mut back);
        assert_eq!(
            (&fwd.q, &fwd.r, &fwd.alpha, &fwd.p, &fwd.o),
            (&back.q, &back.r, &back.alpha, &back.p, &back.o)
        );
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

    /// Three agents as per-kind input: each agent's 5 tokens twice, the UAV copy's mask then
    /// the obstacle copy's (agent 1 senses no obstacle, agent 2 no UAV).
    fn setup_per_kind() -> (AttentionPool, Vec<f32>, Vec<bool>, usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let (d, heads, n_tok) = (8, 2, 5);
        let att = AttentionPool::init_with(d, heads, Attention::PerKind, &mut rng);
        let mut tokens = Vec::new();
        for _ in 0..3 {
            let agent = rand_vec(n_tok * d, 1.0, &mut rng);
            tokens.extend_from_slice(&agent);
            tokens.extend_from_slice(&agent);
        }
        let mask = [
            [true, true, false, true, false],
            [true, false, true, false, true],
            [true, true, true, false, false],
            [true, false, false, false, false],
            [true, false, false, false, false],
            [true, true, false, true, false],
        ]
        .concat();
        (att, tokens, mask, n_tok)
    }

    #[test]
    fn per_kind_output_reads_both_pools_of_an_agent() {
        let (att, tokens, mask, n_tok) = setup_per_kind();
        assert_eq!(att.n_pools(), 2);
        let (c, cache) = att.forward(&tokens, n_tok, &mask);
        assert_eq!(c.len(), 3 * 8);
        assert_eq!(cache.alpha().len(), 6 * 2 * n_tok);
        // c = W_o [o_uav ; o_obs] + b_o from the cached per-row o.
        for b in 0..3 {
            let (want, _) = att.o.forward(&cache.o[b * 16..(b + 1) * 16]);
            for (x, y) in c[b * 8..(b + 1) * 8].iter().zip(&want) {
                assert!((x - y).abs() < 1e-5, "agent {b}: {x} vs {y}");
            }
        }
        // Each row's o is the shared pooling of that row (same q/k/v, W_o aside).
        let shared = AttentionPool::new(
            2,
            att.q.clone(),
            att.k_w.clone(),
            att.v.clone(),
            Linear::init(8, 8, &mut ChaCha8Rng::seed_from_u64(1)),
        )
        .unwrap();
        let mut sc = AttentionCache::default();
        let mut out = vec![0.0; 6 * 8];
        shared.forward_into(&tokens, n_tok, &mask, ViewMut::new(&mut out, 6, 8), &mut sc);
        assert_eq!(sc.o, cache.o);
    }

    // Checks dL/dθ and dL/dT of L = Σ c ⊙ attn(T; masks) for per-kind pooling: q/k/v get
    // gradient from both pools, W_o (d, 2d) from both halves.
    #[test]
    fn per_kind_attention_gradients_match_finite_differences() {
        let (att, tokens, mask, n_tok) = setup_per_kind();
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let c = rand_vec(3 * 8, 1.0, &mut rng);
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
