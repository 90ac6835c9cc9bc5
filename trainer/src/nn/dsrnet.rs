//! The DSRNet agent network, batched, exactly as docs/NETWORK.md defines it.
//!
//! ```text
//! e_0 = relu(W_own s + b_own)                     own token            (B, d)
//! e_j = relu(W_kind(j) x_j + b_kind(j))           entity tokens        (B, k_pad, d)
//! c   = attention_pool([e_0, e_1 .. e_n])         query from e_0       (B, d)
//!       (per-kind: one pool over [e_0, UAVs], one over [e_0, obstacles], W_o (d, 2d))
//! z   = [e_0 ; c]                                                      (B, 2d)
//! Q   = MLP(z)                                    relu hidden, linear head (B, A)
//! ```
//!
//! The batch runs as up to two row shards on two threads (`Plan::DEFAULT` says why the layout
//! is fixed). Within a shard the encoder (embeddings and attention) runs 128 agents at a
//! time: the chunk's tokens are embedded with one GEMM per kind, q/r/o/c are GEMMs over the
//! chunk, only the scores, softmax and pooling run per agent, and the tokens never leave L2.
//! Forward keeps z, the MLP activations, α and a copy of the input; backward rebuilds each
//! chunk's tokens and attention cache from those, then differentiates it while it is hot.

use dsrnet_runtime::{ActionSet, Architecture, Attention, EntityKind, D_ENT, D_OWN};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::activation::relu_backward;
use super::attention::{sized, AttentionCache, AttentionPool, AttentionScratch};
use super::batch::AgentBatch;
use super::embedding::{EmbeddingCache, KindEmbedding};
use super::kernels::{axpy, View, ViewMut};
use super::linear::Linear;
use super::mlp::{Mlp, MlpCache, MlpScratch};
use super::params::{visit_prefixed, visit_prefixed_mut, Parameters, ParametersExt};
use super::shard::{run_shards, Plan};

/// Sizes of a DSRNet agent (see `docs/NETWORK.md`): the `[agent]` table of a training
/// config and the `[student]` table of a distillation config.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DsrNetConfig {
    /// Token width d (default 64, the teacher).
    pub d_model: usize,
    /// Attention heads H; must divide `d_model` (default 4).
    pub n_heads: usize,
    /// MLP hidden sizes after the attention pooling (default [128, 128]).
    pub mlp_hidden: Vec<usize>,
    /// `"shared"` (default: one softmax over all tokens) or `"per-kind"` (one over e_0 and the
    /// UAVs, one over e_0 and the obstacles; `attn.o.w` becomes (d, 2d), `docs/NETWORK.md`).
    /// Left out of the TOML when shared, so configs and checkpoints of shared runs keep the
    /// bytes they had before the option existed.
    #[serde(default, skip_serializing_if = "is_shared")]
    pub attention: Attention,
    /// The actions the head scores, written as the set's version: `1` (default: hover and
    /// the eight directions at full speed, 9 Q-values) or `2` (those, then the same eight
    /// directions at half speed, 17; `docs/FORMAT.md`). Left out of the TOML when 1, like
    /// `attention`.
    #[serde(default, skip_serializing_if = "is_v1")]
    pub action_set: ActionSet,
}

fn is_shared(a: &Attention) -> bool {
    *a == Attention::Shared
}

fn is_v1(set: &ActionSet) -> bool {
    *set == ActionSet::V1
}

/// A [`DsrNetConfig`] that cannot be built.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConfigError {
    /// `n_heads` is zero or does not divide `d_model`.
    HeadsDoNotDivide {
        /// The token size.
        d_model: usize,
        /// The head count.
        n_heads: usize,
    },
    /// A size is zero or the MLP has no hidden layer.
    EmptyLayer,
    /// A given layer's sizes are not the ones the configuration implies.
    LayerShape {
        /// Which layer (`own`, `mlp.1`, `attention`, `phi`, …).
        layer: String,
        /// The sizes the configuration implies: (inputs, outputs), for attention
        /// (d_model, heads).
        expected: (usize, usize),
        /// The layer's sizes, in the same order.
        found: (usize, usize),
    },
    /// The given MLP has another number of layers than the configuration implies.
    MlpDepth {
        /// Hidden layers plus the head.
        expected: usize,
        /// Layers given.
        found: usize,
    },
}

/// `Ok` when a layer's `found` sizes are the `expected` ones, else [`ConfigError::LayerShape`].
pub(crate) fn check_layer(
    layer: &str,
    expected: (usize, usize),
    found: (usize, usize),
) -> Result<(), ConfigError> {
    if expected == found {
        return Ok(());
    }
    Err(ConfigError::LayerShape {
        layer: layer.to_owned(),
        expected,
        found,
    })
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ConfigError::HeadsDoNotDivide { d_model, n_heads } => {
                write!(
                    f,
                    "{n_heads} attention heads do not divide d_model {d_model}"
                )
            }
            ConfigError::EmptyLayer => f.write_str(
                "every size must be positive and the MLP needs at least one hidden layer",
            ),
            ConfigError::LayerShape {
                layer,
                expected,
                found,
            } => write!(
                f,
                "layer `{layer}` has sizes {found:?}, the configuration needs {expected:?}"
            ),
            ConfigError::MlpDepth { expected, found } => write!(
                f,
                "the MLP has {found} layers, the configuration needs {expected} (hidden layers \
                 and the head)"
            ),
        }
    }
}

impl std::error::Error for ConfigError {}

impl Default for DsrNetConfig {
    fn default() -> Self {
        DsrNetConfig::teacher()
    }
}

impl DsrNetConfig {
    /// The reference teacher, [`Architecture::teacher`]: d 64, 4 heads, MLP 128, 128.
    pub fn teacher() -> Self {
        DsrNetConfig::from_architecture(&Architecture::teacher())
    }

    /// The reference student, [`Architecture::student`]: d 16, 2 heads, MLP 32, 32.
    pub fn student() -> Self {
        DsrNetConfig::from_architecture(&Architecture::student())
    }

    /// Checks the sizes.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.d_model == 0 || self.mlp_hidden.is_empty() || self.mlp_hidden.contains(&0) {
            return Err(ConfigError::EmptyLayer);
        }
        if self.n_heads == 0 || self.d_model % self.n_heads != 0 {
            return Err(ConfigError::HeadsDoNotDivide {
                d_model: self.d_model,
                n_heads: self.n_heads,
            });
        }
        Ok(())
    }
}

/// The DSRNet agent: own and entity embeddings, attention pooling, MLP head.
#[derive(Clone, Debug, PartialEq)]
pub struct DsrNet {
    cfg: DsrNetConfig,
    own: Linear,
    ent: KindEmbedding,
    attn: AttentionPool,
    /// Hidden layers then the head (the last layer).
    mlp: Mlp,
}

/// The encoder's buffers for one chunk of agents: tokens and what attention saved.
#[derive(Clone, Debug, Default)]
struct Encoder {
    /// Tokens T, (chunk, k_pad + 1, d): own token first, absent rows zero.
    tokens: Vec<f32>,
    token_mask: Vec<bool>,
    /// Per-kind only: every agent's tokens twice, (chunk, 2, k_pad + 1, d), and their masks
    /// (chunk, 2, k_pad + 1): copy 0 keeps e_0 and the UAVs, copy 1 e_0 and the obstacles.
    pool_tokens: Vec<f32>,
    pool_mask: Vec<bool>,
    emb: EmbeddingCache,
    attn: AttentionCache,
}

/// What forward keeps of one shard: z and the MLP activations. Tokens are not kept; backward
/// recomputes them chunk by chunk from the input copy (cheaper than the memory traffic).
#[derive(Clone, Debug, Default)]
struct ShardCache {
    /// z = [e_0 ; c], (shard, 2d).
    z: Vec<f32>,
    mlp: MlpCache,
    enc: Encoder,
}

/// Everything the batched forward computed, for backward; reuse it across calls
/// ([`DsrNet::forward_into`]) to keep the big buffers allocated.
#[derive(Clone, Debug, Default)]
pub struct DsrCache {
    batch: usize,
    /// The plan's chunk size, for backward.
    chunk_agents: usize,
    /// Copy of the forward's input (backward recomputes the encoder from it).
    input: AgentBatch,
    /// (rows, k_pad) of the input of an uncopied forward ([`DsrNet::forward_uncopied_into`]),
    /// which the caller hands to backward.
    input_shape: Option<(usize, usize)>,
    /// Q, (B, A).
    q: Vec<f32>,
    /// α, (B, P, H, k_pad + 1), P = 1 pool (shared) or 2 (per-kind: UAVs, then obstacles).
    alpha: Vec<f32>,
    /// Row ranges of the shards, and what each kept.
    ranges: Vec<std::ops::Range<usize>>,
    shards: Vec<ShardCache>,
}

impl DsrCache {
    /// An empty cache; its buffers grow to the largest batch it has seen and stay allocated.
    pub fn new() -> Self {
        DsrCache::default()
    }

    /// Q of the last forward, (B, A) row-major.
    pub fn q(&self) -> &[f32] {
        &self.q
    }

    /// Number of agents of the last forward.
    pub fn n_agents(&self) -> usize {
        self.batch
    }

    /// Attention weights of the last forward, (B, P, H, k_pad + 1) with P pools (1 shared,
    /// 2 per-kind: the UAV pool's heads, then the obstacle pool's).
    pub fn attention(&self) -> &[f32] {
        &self.alpha
    }
}

impl DsrNet {
    /// A network from given layers (sizes are checked against `cfg`).
    pub fn new(
        cfg: DsrNetConfig,
        own: Linear,
        ent: KindEmbedding,
        attn: AttentionPool,
        mlp: Mlp,
    ) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let d = cfg.d_model;
        let mut sizes = vec![2 * d];
        sizes.extend_from_slice(&cfg.mlp_hidden);
        sizes.push(cfg.action_set.len());
        check_layer("own", (D_OWN, d), (own.d_in(), own.d_out()))?;
        check_layer("entity", (D_ENT, d), (ent.d_in(), ent.d_out()))?;
        check_layer("attention", (d, cfg.n_heads), (attn.d(), attn.n_heads()))?;
        check_layer(
            "attention pools",
            (cfg.attention.n_pools(), d),
            (attn.n_pools(), attn.d()),
        )?;
        if mlp.layers().len() + 1 != sizes.len() {
            return Err(ConfigError::MlpDepth {
                expected: sizes.len() - 1,
                found: mlp.layers().len(),
            });
        }
        for (i, (l, w)) in mlp.layers().iter().zip(sizes.windows(2)).enumerate() {
            check_layer(&format!("mlp.{i}"), (w[0], w[1]), (l.d_in(), l.d_out()))?;
        }
        Ok(DsrNet {
            cfg,
            own,
            ent,
            attn,
            mlp,
        })
    }

    /// A randomly initialised network.
    pub fn init<R: Rng + ?Sized>(cfg: &DsrNetConfig, rng: &mut R) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let d = cfg.d_model;
        let own = Linear::init(D_OWN, d, rng);
        let ent = KindEmbedding::init(D_ENT, d, rng);
        let attn = AttentionPool::init_with(d, cfg.n_heads, cfg.attention, rng);
        let mlp = Mlp::init(2 * d, &cfg.mlp_hidden, cfg.action_set.len(), rng);
        Ok(DsrNet {
            cfg: cfg.clone(),
            own,
            ent,
            attn,
            mlp,
        })
    }

    /// The sizes.
    pub fn config(&self) -> &DsrNetConfig {
        &self.cfg
    }

    /// Q-values per agent, `A`: the length of the configuration's action set (9 or 17).
    pub fn n_actions(&self) -> usize {
        self.cfg.action_set.len()
    }

    /// Attention weights per agent for `n_tok` tokens: pools × heads × tokens.
    fn alpha_per_agent(&self, n_tok: usize) -> usize {
        self.cfg.attention.n_pools() * self.cfg.n_heads * n_tok
    }

    /// Q-values (B, A) row-major and the cache for backward, in fresh buffers (tests, one-off
    /// calls; a learner keeps its buffers and calls [`DsrNet::forward_into`]).
    pub fn forward(&self, batch: &AgentBatch) -> (Vec<f32>, DsrCache) {
        let mut cache = DsrCache::new();
        self.forward_into(batch, &mut cache);
        (cache.q().to_vec(), cache)
    }

    /// Q-values only (acting), in fresh buffers: no input copy for backward.
    pub fn q_values(&self, batch: &AgentBatch) -> Vec<f32> {
        let mut cache = DsrCache::new();
        self.q_values_into(batch, &mut cache);
        std::mem::take(&mut cache.q)
    }

    /// Forward into a caller-owned cache (kept for [`DsrNet::backward_into`]); returns Q
    /// (B, A) row-major.
    pub fn forward_into<'c>(&self, batch: &AgentBatch, cache: &'c mut DsrCache) -> &'c [f32] {
        self.forward_into_plan(batch, cache, true, Plan::DEFAULT);
        &cache.q
    }

    /// [`DsrNet::forward_into`] without the input copy: `cache` can then serve only
    /// [`DsrNet::backward_given_input_into`] with this same `batch`, which the caller keeps
    /// (a learner's batch outlives its update; copying it cost 3 % of one).
    pub fn forward_uncopied_into<'c>(
        &self,
        batch: &AgentBatch,
        cache: &'c mut DsrCache,
    ) -> &'c [f32] {
        self.forward_into_plan(batch, cache, false, Plan::DEFAULT);
        cache.input_shape = Some((batch.n_agents(), batch.k_pad()));
        &cache.q
    }

    /// Q-values only (target network) into a caller-owned cache, which then cannot serve a
    /// backward (no input copy); returns Q (B, A) row-major.
    pub fn q_values_into<'c>(&self, batch: &AgentBatch, cache: &'c mut DsrCache) -> &'c [f32] {
        self.forward_into_plan(batch, cache, false, Plan::FORWARD_ONLY);
        &cache.q
    }

    /// Forward under an explicit [`Plan`]; `keep_input` copies the input for backward.
    pub(crate) fn forward_into_plan(
        &self,
        batch: &AgentBatch,
        cache: &mut DsrCache,
        keep_input: bool,
        plan: Plan,
    ) {
        let n = batch.n_agents();
        let per_agent_alpha = self.alpha_per_agent(batch.n_tokens());
        cache.batch = n;
        cache.chunk_agents = plan.chunk_agents;
        cache.input_shape = None;
        if keep_input {
            cache.input.copy_from(batch);
        } else {
            cache.input.clear(0);
        }
        let n_actions = self.n_actions();
        cache.q.resize(n * n_actions, 0.0);
        cache.alpha.resize(n * per_agent_alpha, 0.0);
        cache.ranges = plan.shards(n);
        cache
            .shards
            .resize_with(cache.ranges.len(), ShardCache::default);
        // One work item per shard: its rows, its kept state and its slices of Q and α.
        let mut items = Vec::with_capacity(cache.ranges.len());
        let (mut q_rest, mut a_rest) = (&mut cache.q[..], &mut cache.alpha[..]);
        for (range, shard) in cache.ranges.iter().zip(cache.shards.iter_mut()) {
            let (q, qr) = std::mem::take(&mut q_rest).split_at_mut(range.len() * n_actions);
            let (a, ar) = std::mem::take(&mut a_rest).split_at_mut(range.len() * per_agent_alpha);
            (q_rest, a_rest) = (qr, ar);
            items.push((range.clone(), shard, q, a));
        }
        run_shards(items, |(range, shard, q, alpha)| {
            self.forward_shard(batch, range, shard, q, alpha, plan.chunk_agents);
        });
    }

    /// Forward of rows `range` of `batch`: encoder chunk by chunk into z, then the MLP.
    fn forward_shard(
        &self,
        batch: &AgentBatch,
        range: std::ops::Range<usize>,
        shard: &mut ShardCache,
        q: &mut [f32],
        alpha: &mut [f32],
        chunk_agents: usize,
    ) {
        let d = self.cfg.d_model;
        let n = range.len();
        let per_agent_alpha = self.alpha_per_agent(batch.n_tokens());
        shard.z.resize(n * 2 * d, 0.0);
        let chunk = chunk_agents.max(1);
        for c0 in (0..n).step_by(chunk) {
            let nb = chunk.min(n - c0);
            let z = &mut shard.z[c0 * 2 * d..(c0 + nb) * 2 * d];
            self.encode_chunk(batch, range.start + c0, nb, &mut shard.enc, z);
            alpha[c0 * per_agent_alpha..(c0 + nb) * per_agent_alpha]
                .copy_from_slice(shard.enc.attn.alpha());
        }
        self.mlp
            .forward_into(View::new(&shard.z, n, 2 * d), &mut shard.mlp);
        q.copy_from_slice(shard.mlp.output());
    }

    /// Embeddings and attention of agents `b0 .. b0 + nb`, writing z = [e_0 ; c] (nb, 2d).
    fn encode_chunk(
        &self,
        batch: &AgentBatch,
        b0: usize,
        nb: usize,
        enc: &mut Encoder,
        z: &mut [f32],
    ) {
        let d = self.cfg.d_model;
        let n_tok = batch.n_tokens();
        self.embed_chunk(batch, b0, nb, enc);
        // 3. z = [e_0 ; c], attention writing straight into the right half.
        for b in 0..nb {
            z[b * 2 * d..b * 2 * d + d]
                .copy_from_slice(&enc.tokens[b * n_tok * d..b * n_tok * d + d]);
        }
        let c = ViewMut::new(z, nb, 2 * d).into_cols(d, d);
        if self.cfg.attention == Attention::PerKind {
            split_pools(batch, b0, nb, d, enc);
            let (t, m) = (&enc.pool_tokens, &enc.pool_mask);
            self.attn.forward_into(t, n_tok, m, c, &mut enc.attn);
        } else {
            self.attn
                .forward_into(&enc.tokens, n_tok, &enc.token_mask, c, &mut enc.attn);
        }
    }

    /// Tokens and token mask of agents `b0 .. b0 + nb` (steps 1 and 2).
    fn embed_chunk(&self, batch: &AgentBatch, b0: usize, nb: usize, enc: &mut Encoder) {
        let d = self.cfg.d_model;
        let k = batch.k_pad();
        let n_tok = k + 1;
        enc.tokens.resize(nb * n_tok * d, 0.0);
        // 1. Own tokens straight into token slot 0 of every agent (row stride n_tok·d).
        let own_in = View::new(&batch.own[b0 * D_OWN..(b0 + nb) * D_OWN], nb, D_OWN);
        self.own
            .forward_relu_into(own_in, ViewMut::strided(&mut enc.tokens, nb, d, n_tok * d));
        // 2. Entity tokens: one GEMM per kind over the chunk, scattered into slots 1..=k.
        let (e0, e1) = (b0 * k, (b0 + nb) * k);
        let ents = View::new(&batch.entities[e0 * D_ENT..e1 * D_ENT], nb * k, D_ENT);
        let mask = &batch.mask[e0..e1];
        let slot = |m: usize| (m / k) * n_tok + 1 + m % k;
        self.ent.forward_scatter_into(
            ents,
            &batch.kinds[e0..e1],
            mask,
            &mut enc.tokens,
            slot,
            &mut enc.emb,
        );
        // Absent rows must be zero: the buffer is reused across chunks.
        enc.token_mask.clear();
        for b in 0..nb {
            enc.token_mask.push(true);
            for j in 0..k {
                let present = mask[b * k + j];
                enc.token_mask.push(present);
                if !present {
                    let o = (b * n_tok + 1 + j) * d;
                    enc.tokens[o..o + d].fill(0.0);
                }
            }
        }
    }

    /// Adds dL/dθ into `grads` (same shape as `self`, e.g. from `zeros_like`) given
    /// `dq` = dL/dQ (B, A) row-major, in fresh scratch buffers (tests, one-off calls).
    pub fn backward(&self, cache: &DsrCache, dq: &[f32], grads: &mut DsrNet) {
        self.backward_into(cache, dq, grads, &mut DsrScratch::default());
    }

    /// [`DsrNet::backward`] with caller-owned buffers: a learner keeps one [`DsrScratch`] so
    /// the large per-step buffers are not allocated (and page-faulted in) again every update.
    ///
    /// Shard 0 adds straight into `grads`; every other shard sums into its own buffer, added
    /// to `grads` in shard order afterwards, so the result does not depend on the schedule.
    pub fn backward_into(
        &self,
        cache: &DsrCache,
        dq: &[f32],
        grads: &mut DsrNet,
        scratch: &mut DsrScratch,
    ) {
        assert_eq!(
            cache.input.n_agents(),
            cache.batch,
            "backward needs a cache from forward / forward_into"
        );
        self.backward_shards(&cache.input, cache, dq, grads, scratch);
    }

    /// [`DsrNet::backward_into`] after [`DsrNet::forward_uncopied_into`]: `input` must be the
    /// batch that forward ran on (its shape is checked, its values cannot be).
    pub fn backward_given_input_into(
        &self,
        input: &AgentBatch,
        cache: &DsrCache,
        dq: &[f32],
        grads: &mut DsrNet,
        scratch: &mut DsrScratch,
    ) {
        assert_eq!(
            cache.input_shape,
            Some((input.n_agents(), input.k_pad())),
            "backward_given_input_into needs the batch of forward_uncopied_into"
        );
        self.backward_shards(input, cache, dq, grads, scratch);
    }

    /// The backward of both entry points, over `input`, the forward's batch.
    fn backward_shards(
        &self,
        input: &AgentBatch,
        cache: &DsrCache,
        dq: &[f32],
        grads: &mut DsrNet,
        scratch: &mut DsrScratch,
    ) {
        let n = cache.batch;
        let n_actions = self.n_actions();
        assert_eq!(dq.len(), n * n_actions, "dq shape");
        let n_shards = cache.ranges.len();
        scratch.shards.resize_with(n_shards, ShardScratch::default);
        let mut items = Vec::with_capacity(n_shards);
        let mut first = Some(&mut *grads);
        for (i, ((range, shard), bufs)) in cache
            .ranges
            .iter()
            .zip(&cache.shards)
            .zip(scratch.shards.iter_mut())
            .enumerate()
        {
            let g: &mut DsrNet = if i == 0 {
                first.take().expect("shard 0 comes first")
            } else {
                let g = bufs.grads.get_or_insert_with(|| self.zeros_like());
                g.fill(0.0);
                g
            };
            let dq_s = &dq[range.start * n_actions..range.end * n_actions];
            items.push((range.clone(), shard, &mut bufs.bufs, dq_s, g));
        }
        run_shards(items, |(range, shard, bufs, dq_s, g)| {
            self.backward_shard(
                input,
                &cache.alpha,
                range,
                shard,
                dq_s,
                g,
                bufs,
                cache.chunk_agents,
            );
        });
        for s in &scratch.shards[1..n_shards] {
            let g = s.grads.as_ref().expect("filled above");
            grads
                .add_scaled(1.0, g)
                .expect("shard gradients have the model's layout");
        }
    }

    /// Backward of one shard: the MLP over the shard, then the encoder chunk by chunk
    /// (recomputed from the input, then differentiated while its buffers are hot).
    // The shard's inputs, what forward kept, its slice of dQ, the gradient, the scratch and
    // the chunk size; bundling them would only rename them.
    #[allow(clippy::too_many_arguments)]
    fn backward_shard(
        &self,
        input: &AgentBatch,
        alpha: &[f32],
        range: std::ops::Range<usize>,
        shard: &ShardCache,
        dq: &[f32],
        grads: &mut DsrNet,
        bufs: &mut ShardBufs,
        chunk_agents: usize,
    ) {
        let d = self.cfg.d_model;
        let n = range.len();
        // 4. MLP
        let dz = sized(&mut bufs.dz, n * 2 * d, false);
        let z = View::new(&shard.z, n, 2 * d);
        self.mlp.backward_into(
            z,
            &shard.mlp,
            dq,
            &mut grads.mlp,
            Some(ViewMut::new(&mut *dz, n, 2 * d)),
            &mut bufs.mlp,
        );
        let chunk = chunk_agents.max(1);
        for c0 in (0..n).step_by(chunk) {
            let nb = chunk.min(n - c0);
            let dz_c = &dz[c0 * 2 * d..(c0 + nb) * 2 * d];
            let b0 = range.start + c0;
            let per_agent = self.alpha_per_agent(input.n_tokens());
            let alpha_c = &alpha[b0 * per_agent..(b0 + nb) * per_agent];
            self.backward_chunk(input, b0, nb, alpha_c, dz_c, grads, &mut bufs.chunk);
        }
    }

    /// Encoder backward of agents `b0 .. b0 + nb` given their forward α and dL/dz (nb, 2d).
    // The chunk's rows, its α and dz, the gradient and the scratch.
    #[allow(clippy::too_many_arguments)]
    fn backward_chunk(
        &self,
        input: &AgentBatch,
        b0: usize,
        nb: usize,
        alpha: &[f32],
        dz: &[f32],
        grads: &mut DsrNet,
        s: &mut ChunkScratch,
    ) {
        let d = self.cfg.d_model;
        let k = input.k_pad();
        let n_tok = k + 1;
        // Recompute the chunk's tokens and attention intermediates (bit-identical to forward);
        // α comes from the forward, so scores, softmax and the output layer are not rerun.
        self.embed_chunk(input, b0, nb, &mut s.enc);
        let per_kind = self.cfg.attention == Attention::PerKind;
        if per_kind {
            split_pools(input, b0, nb, d, &mut s.enc);
        }
        let enc = &mut s.enc;
        let (att_tokens, att_mask) = if per_kind {
            (&enc.pool_tokens, &enc.pool_mask)
        } else {
            (&enc.tokens, &enc.token_mask)
        };
        self.attn
            .restore_into(att_tokens, n_tok, att_mask, alpha, &mut enc.attn);
        // 3. attention, then the direct e_0 path of z
        let pools = self.attn.n_pools();
        // Only present tokens' gradients are read (own token, present entities), and attention
        // writes every one of those: no zeroing, except for per-kind attention, whose fold adds
        // both copies of every token, absent ones included.
        let dtokens = sized(&mut s.dtokens, pools * nb * n_tok * d, per_kind);
        let dc = View::new(dz, nb, 2 * d).cols_range(d, d);
        self.attn.backward_into(
            &enc.attn,
            att_tokens,
            att_mask,
            dc,
            &mut grads.attn,
            (dtokens, per_kind),
            &mut s.attn,
        );
        if per_kind {
            // Each token's gradient is the sum over the two copies it was pooled in.
            fold_pools(dtokens, nb, n_tok * d);
        }
        let dtokens = &s.dtokens[..nb * n_tok * d];
        let enc = &s.enc;
        let d_own = sized(&mut s.d_own, nb * d, false);
        for b in 0..nb {
            let t0 = b * n_tok * d;
            let row = &mut d_own[b * d..(b + 1) * d];
            row.copy_from_slice(&dtokens[t0..t0 + d]);
            axpy(row, 1.0, &dz[b * 2 * d..b * 2 * d + d]);
            relu_backward(&enc.tokens[t0..t0 + d], row);
        }
        // 1. own embedding
        let own_in = View::new(&input.own[b0 * D_OWN..(b0 + nb) * D_OWN], nb, D_OWN);
        self.own
            .backward_params(own_in, View::new(d_own, nb, d), &mut grads.own);
        // 2. entity embeddings
        let slot = |m: usize| (m / k) * n_tok + 1 + m % k;
        self.ent
            .backward_gather_into(&enc.emb, dtokens, slot, &mut grads.ent, None, &mut s.emb);
    }
}

/// Per-kind attention's input (see [`Encoder::pool_tokens`]): each agent's tokens copied
/// twice, the first copy masked to e_0 and the UAVs, the second to e_0 and the obstacles.
fn split_pools(batch: &AgentBatch, b0: usize, nb: usize, d: usize, enc: &mut Encoder) {
    let k = batch.k_pad();
    let n_tok = k + 1;
    let kinds = &batch.kinds[b0 * k..(b0 + nb) * k];
    enc.pool_tokens.clear();
    enc.pool_mask.clear();
    for b in 0..nb {
        let toks = &enc.tokens[b * n_tok * d..(b + 1) * n_tok * d];
        let mask = &enc.token_mask[b * n_tok..(b + 1) * n_tok];
        for kind in [EntityKind::Uav, EntityKind::Obstacle] {
            enc.pool_tokens.extend_from_slice(toks);
            enc.pool_mask.push(mask[0]);
            for j in 0..k {
                let ours = usize::from(kinds[b * k + j]) == kind.index();
                enc.pool_mask.push(mask[1 + j] && ours);
            }
        }
    }
}

/// `dt[b] = dt[2b] + dt[2b + 1]` for `nb` agents of `row` values each, in place: per-kind
/// attention's gradients of an agent's two token copies, folded onto its tokens. Row `b` is
/// written after every copy it overlaps (rows `b` and `b + 1`, agent `b / 2`'s) was read.
fn fold_pools(dt: &mut [f32], nb: usize, row: usize) {
    for b in 0..nb {
        for i in 0..row {
            dt[b * row + i] = dt[2 * b * row + i] + dt[(2 * b + 1) * row + i];
        }
    }
}

/// Reusable backward buffers of [`DsrNet::backward_into`], one set per shard.
#[derive(Clone, Debug, Default)]
pub struct DsrScratch {
    shards: Vec<ShardScratch>,
}

/// One shard's backward buffers; `grads` sums the parameter gradient of shards after the first.
#[derive(Clone, Debug, Default)]
struct ShardScratch {
    grads: Option<DsrNet>,
    bufs: ShardBufs,
}

#[derive(Clone, Debug, Default)]
struct ShardBufs {
    dz: Vec<f32>,
    mlp: MlpScratch,
    chunk: ChunkScratch,
}

/// The encoder's recomputed forward and its gradient buffers for one chunk.
#[derive(Clone, Debug, Default)]
struct ChunkScratch {
    enc: Encoder,
    dtokens: Vec<f32>,
    d_own: Vec<f32>,
    attn: AttentionScratch,
    emb: Vec<f32>,
}

impl Parameters for DsrNet {
    fn visit(&self, f: &mut dyn FnMut(&str, &[f32])) {
        visit_prefixed("own", &self.own, f);
        visit_prefixed("ent", &self.ent, f);
        visit_prefixed("attn", &self.attn, f);
        let last = self.mlp.layers().len() - 1;
        for (i, l) in self.mlp.layers().iter().enumerate() {
            let name = if i == last {
                "head".to_owned()
            } else {
                format!("mlp.{i}")
            };
            visit_prefixed(&name, l, f);
        }
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&str, &mut [f32])) {
        visit_prefixed_mut("own", &mut self.own, f);
        visit_prefixed_mut("ent", &mut self.ent, f);
        visit_prefixed_mut("attn", &mut self.attn, f);
        let last = self.mlp.layers().len() - 1;
        for (i, l) in self.mlp.layers_mut().iter_mut().enumerate() {
            let name = if i == last {
                "head".to_owned()
            } else {
                format!("mlp.{i}")
            };
            visit_prefixed_mut(&name, l, f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_param_grads, rand_vec, random_features};
    use crate::nn::params::ParametersExt;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn reference_sizes_have_the_documented_parameter_counts_and_names() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let teacher = DsrNet::init(&DsrNetConfig::teacher(), &mut rng).unwrap();
        let student = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
        assert_eq!(teacher.n_params(), 53_065);
        assert_eq!(student.n_params(), 4_057);
        let names: Vec<String> = student
            .tensor_shapes()
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        let expected = [
            "own.w",
            "own.b",
            "ent.uav.w",
            "ent.uav.b",
            "ent.obstacle.w",
            "ent.obstacle.b",
            "attn.q.w",
            "attn.q.b",
            "attn.k.w",
            "attn.v.w",
            "attn.v.b",
            "attn.o.w",
            "attn.o.b",
            "mlp.0.w",
            "mlp.0.b",
            "mlp.1.w",
            "mlp.1.b",
            "head.w",
            "head.b",
        ];
        assert_eq!(names, expected);
        let bad = DsrNetConfig {
            d_model: 10,
            n_heads: 3,
            mlp_hidden: vec![4],
            attention: Attention::Shared,
            action_set: ActionSet::V1,
        };
        assert!(matches!(
            DsrNet::init(&bad, &mut rng),
            Err(ConfigError::HeadsDoNotDivide { .. })
        ));
    }

    /// `n` agents with 0..=12 random entities each.
    fn random_batch(rng: &mut ChaCha8Rng, n: usize) -> AgentBatch {
        use rand::Rng;
        let feats: Vec<_> = (0..n)
            .map(|_| {
                let k = rng.random_range(0..=12);
                random_features(k, rng)
            })
            .collect();
        AgentBatch::from_features(&feats)
    }

    #[test]
    fn the_uncopied_forward_and_its_backward_give_the_copying_pairs_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(41);
        let net = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
        // Over 2 × 128 agents: two shards, several encoder chunks each.
        let batch = random_batch(&mut rng, 2_300);
        let dq = rand_vec(batch.n_agents() * net.n_actions(), 1.0, &mut rng);
        let (mut copied, mut uncopied) = (DsrCache::new(), DsrCache::new());
        let q1 = net.forward_into(&batch, &mut copied).to_vec();
        let q2 = net.forward_uncopied_into(&batch, &mut uncopied).to_vec();
        assert_eq!(q1, q2);
        let (mut g1, mut g2) = (net.zeros_like(), net.zeros_like());
        net.backward_into(&copied, &dq, &mut g1, &mut DsrScratch::default());
        let mut scratch = DsrScratch::default();
        net.backward_given_input_into(&batch, &uncopied, &dq, &mut g2, &mut scratch);
        assert_eq!(g1.flatten(), g2.flatten());
        // Another batch than forward's is refused where its shape tells.
        let other = random_batch(&mut rng, 10);
        let refused = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut g = net.zeros_like();
            net.backward_given_input_into(&other, &uncopied, &dq, &mut g, &mut scratch);
        }));
        assert!(refused.is_err());
    }

    #[test]
    fn an_agents_q_values_do_not_depend_on_the_rest_of_the_batch() {
        // The learner runs the target network on only the rows it reads, so each row's
        // Q-values must not depend on which other rows share the batch, where the row sits in
        // a shard or an encoder chunk, or how many rows the GEMMs see — at the teacher's size,
        // for batches of 4 rows or more.
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let net = DsrNet::init(&DsrNetConfig::teacher(), &mut rng).unwrap();
        let batch = random_batch(&mut rng, 2_500);
        let a = net.n_actions();
        let all = net.q_values(&batch);
        // Two shards of the forward-only plan give the one-shard forward's bits.
        let (mut cache, mut small) = (DsrCache::new(), AgentBatch::with_k_pad(batch.k_pad(), 0));
        small.extend_rows(&batch, 0..200);
        assert_eq!(Plan::FORWARD_ONLY.shards(200).len(), 2);
        assert_eq!(Plan::DEFAULT.shards(200).len(), 1);
        assert_eq!(net.q_values(&small), net.forward_into(&small, &mut cache));
        // Below 4 rows faer multiplies with other kernels (1..=3 rows differ in the last bit).
        for (r0, n) in [(3, 4), (5, 17), (1, 130), (777, 1_100), (1_300, 1_200)] {
            let mut part = AgentBatch::with_k_pad(batch.k_pad(), n);
            part.extend_rows(&batch, r0..r0 + n);
            assert_eq!(
                net.q_values(&part),
                all[r0 * a..(r0 + n) * a],
                "rows {r0}..{}",
                r0 + n
            );
        }
    }

    #[test]
    fn given_layers_of_the_wrong_size_are_named_in_the_error() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let cfg = DsrNetConfig::student();
        let d = cfg.d_model;
        let own = Linear::init(D_OWN, d, &mut rng);
        let ent = KindEmbedding::init(D_ENT, d, &mut rng);
        let attn = AttentionPool::init(d, cfg.n_heads, &mut rng);
        let mlp = Mlp::init(2 * d, &cfg.mlp_hidden, cfg.action_set.len(), &mut rng);
        let wide_own = Linear::init(D_OWN, d + 1, &mut rng);
        let err = DsrNet::new(cfg.clone(), wide_own, ent.clone(), attn.clone(), mlp).unwrap_err();
        assert_eq!(
            err,
            ConfigError::LayerShape {
                layer: "own".into(),
                expected: (D_OWN, d),
                found: (D_OWN, d + 1),
            }
        );
        assert!(err.to_string().contains("`own`"), "{err}");
        let shallow = Mlp::init(2 * d, &[32], cfg.action_set.len(), &mut rng);
        assert_eq!(
            DsrNet::new(cfg.clone(), own.clone(), ent.clone(), attn.clone(), shallow).unwrap_err(),
            ConfigError::MlpDepth {
                expected: 3,
                found: 2
            }
        );
        // A set-1 head (9 outputs) in a set-2 network is a named size error.
        let v1_mlp = Mlp::init(2 * d, &cfg.mlp_hidden, 9, &mut rng);
        let v2 = DsrNetConfig {
            action_set: ActionSet::V2,
            ..cfg
        };
        assert_eq!(
            DsrNet::new(v2, own, ent, attn, v1_mlp).unwrap_err(),
            ConfigError::LayerShape {
                layer: "mlp.2".into(),
                expected: (32, 17),
                found: (32, 9),
            }
        );
    }

    #[test]
    fn batched_forward_equals_one_agent_at_a_time() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let net = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
        let feats: Vec<_> = [0, 3, 16, 7, 1]
            .iter()
            .map(|&n| random_features(n, &mut rng))
            .collect();
        let (q_all, _) = net.forward(&AgentBatch::from_features(&feats));
        for (b, f) in feats.iter().enumerate() {
            let (q_one, _) = net.forward(&AgentBatch::from_features(std::slice::from_ref(f)));
            let a = net.n_actions();
            for (a, o) in q_all[b * a..(b + 1) * a].iter().zip(&q_one) {
                assert!((a - o).abs() < 1e-5, "agent {b}: {a} vs {o}");
            }
        }
    }

    #[test]
    fn empty_batches_and_entity_free_batches_run() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let net = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
        let (q, cache) = net.forward(&AgentBatch::from_features(&[]));
        assert!(q.is_empty());
        net.backward(&cache, &[], &mut net.zeros_like());
        let feats = [random_features(0, &mut rng), random_features(0, &mut rng)];
        let (q, cache) = net.forward(&AgentBatch::from_features(&feats));
        assert!(q.len() == 2 * net.n_actions() && q.iter().all(|v| v.is_finite()));
        let mut g = net.zeros_like();
        net.backward(&cache, &vec![1.0; 2 * net.n_actions()], &mut g);
        // Without entities the kind tables get no gradient, everything else does.
        let mut ent_norm = 0.0;
        g.visit(&mut |name, v| {
            if name.starts_with("ent.") {
                ent_norm += v.iter().map(|x| x * x).sum::<f32>();
            }
        });
        assert_eq!(ent_norm, 0.0);
        assert!(g.sq_norm() > 0.0);
    }

    #[test]
    fn entity_order_does_not_change_q() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let net = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
        let f = random_features(6, &mut rng);
        let mut g = f.clone();
        g.entities[..6].reverse();
        g.kinds[..6].reverse();
        let qf = net.q_values(&AgentBatch::from_features(&[f]));
        let qg = net.q_values(&AgentBatch::from_features(&[g]));
        for (a, b) in qf.iter().zip(&qg) {
            assert!((a - b).abs() < 1e-5);
        }
    }

    /// The gradient of `Σ c ⊙ Q` under `plan`.
    fn grads_under(
        net: &DsrNet,
        batch: &AgentBatch,
        c: &[f32],
        plan: Plan,
    ) -> (Vec<f32>, Vec<f32>) {
        let mut cache = DsrCache::new();
        net.forward_into_plan(batch, &mut cache, true, plan);
        let mut g = net.zeros_like();
        net.backward_into(&cache, c, &mut g, &mut DsrScratch::default());
        (cache.q().to_vec(), g.flatten())
    }

    #[test]
    fn shards_and_chunks_give_the_one_piece_result_deterministically() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let net = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
        let feats: Vec<_> = (0..23).map(|i| random_features(i % 6, &mut rng)).collect();
        let batch = AgentBatch::from_features(&feats);
        let c = rand_vec(feats.len() * net.n_actions(), 1.0, &mut rng);
        let whole = Plan {
            chunk_agents: usize::MAX,
            n_shards: 1,
            min_shard_agents: 1,
        };
        // 3 shards of 8, 8, 7 agents in chunks of 3 (with a ragged last chunk).
        let cut = Plan {
            chunk_agents: 3,
            n_shards: 3,
            min_shard_agents: 2,
        };
        assert_eq!(cut.shards(23), vec![0..8, 8..16, 16..23]);
        let (q1, g1) = grads_under(&net, &batch, &c, whole);
        let (q2, g2) = grads_under(&net, &batch, &c, cut);
        for (a, b) in q1.iter().zip(&q2) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        let scale = g1.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        for (a, b) in g1.iter().zip(&g2) {
            assert!((a - b).abs() <= 1e-5 * scale.max(1.0), "{a} vs {b}");
        }
        // Same plan, same bits, however the threads were scheduled.
        let (q3, g3) = grads_under(&net, &batch, &c, cut);
        assert_eq!((q2, g2), (q3, g3));
    }

    fn per_kind(cfg: DsrNetConfig) -> DsrNetConfig {
        DsrNetConfig {
            attention: Attention::PerKind,
            ..cfg
        }
    }

    #[test]
    fn per_kind_doubles_only_the_output_projection() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let teacher = DsrNet::init(&per_kind(DsrNetConfig::teacher()), &mut rng).unwrap();
        let student = DsrNet::init(&per_kind(DsrNetConfig::student()), &mut rng).unwrap();
        assert_eq!(teacher.n_params(), 53_065 + 64 * 64);
        assert_eq!(student.n_params(), 4_057 + 16 * 16);
        let shapes = student.tensor_shapes();
        let o = shapes.iter().find(|(n, _)| n == "attn.o.w").unwrap();
        assert_eq!(o.1, 16 * 32);
        // The same tensor names as shared, in the same order: the runtime's table.
        let shared = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
        let names =
            |n: &DsrNet| -> Vec<String> { n.tensor_shapes().into_iter().map(|(n, _)| n).collect() };
        assert_eq!(names(&student), names(&shared));
        // A per-kind attention layer in a shared network is a named size error.
        let attn = AttentionPool::init_with(16, 2, Attention::PerKind, &mut rng);
        let err = DsrNet::new(
            DsrNetConfig::student(),
            shared.own.clone(),
            shared.ent.clone(),
            attn,
            shared.mlp.clone(),
        )
        .unwrap_err();
        assert!(err.to_string().contains("attention pools"), "{err}");
    }

    #[test]
    fn per_kind_batched_forward_equals_one_agent_at_a_time_in_any_entity_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let net = DsrNet::init(&per_kind(DsrNetConfig::student()), &mut rng).unwrap();
        let feats: Vec<_> = [0, 3, 16, 7, 1]
            .iter()
            .map(|&n| random_features(n, &mut rng))
            .collect();
        let (q_all, _) = net.forward(&AgentBatch::from_features(&feats));
        for (b, f) in feats.iter().enumerate() {
            let mut g = f.clone();
            g.entities[..f.n_entities].reverse();
            g.kinds[..f.n_entities].reverse();
            for h in [f, &g] {
                let q_one = net.q_values(&AgentBatch::from_features(std::slice::from_ref(h)));
                let a = net.n_actions();
                for (a, o) in q_all[b * a..(b + 1) * a].iter().zip(&q_one) {
                    assert!((a - o).abs() < 1e-5, "agent {b}: {a} vs {o}");
                }
            }
        }
    }

    #[test]
    fn per_kind_obstacles_do_not_enter_the_uav_pool() {
        // Changing an obstacle changes Q only through the obstacle pool: with that pool's
        // half of W_o zeroed, Q does not move.
        let mut rng = ChaCha8Rng::seed_from_u64(18);
        let mut net = DsrNet::init(&per_kind(DsrNetConfig::student()), &mut rng).unwrap();
        let d = 16;
        net.visit_mut(&mut |name, v| {
            if name == "attn.o.w" {
                v.chunks_exact_mut(2 * d).for_each(|row| row[d..].fill(0.0));
            }
        });
        let mut f = random_features(6, &mut rng);
        f.kinds[..6].copy_from_slice(&[
            dsrnet_runtime::EntityKind::Uav,
            dsrnet_runtime::EntityKind::Obstacle,
            dsrnet_runtime::EntityKind::Uav,
            dsrnet_runtime::EntityKind::Obstacle,
            dsrnet_runtime::EntityKind::Obstacle,
            dsrnet_runtime::EntityKind::Uav,
        ]);
        let mut g = f.clone();
        g.entities[1] = [0.9; D_ENT];
        let qf = net.q_values(&AgentBatch::from_features(&[f.clone()]));
        let qg = net.q_values(&AgentBatch::from_features(&[g]));
        assert_eq!(qf, qg);
        let mut h = f;
        h.entities[0] = [0.9; D_ENT];
        assert_ne!(qf, net.q_values(&AgentBatch::from_features(&[h])));
    }

    #[test]
    fn per_kind_shards_and_chunks_give_the_one_piece_result() {
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        let net = DsrNet::init(&per_kind(DsrNetConfig::student()), &mut rng).unwrap();
        let feats: Vec<_> = (0..23).map(|i| random_features(i % 6, &mut rng)).collect();
        let batch = AgentBatch::from_features(&feats);
        let c = rand_vec(feats.len() * net.n_actions(), 1.0, &mut rng);
        let whole = Plan {
            chunk_agents: usize::MAX,
            n_shards: 1,
            min_shard_agents: 1,
        };
        let cut = Plan {
            chunk_agents: 3,
            n_shards: 3,
            min_shard_agents: 2,
        };
        let (q1, g1) = grads_under(&net, &batch, &c, whole);
        let (q2, g2) = grads_under(&net, &batch, &c, cut);
        for (a, b) in q1.iter().zip(&q2) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        let scale = g1.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        for (a, b) in g1.iter().zip(&g2) {
            assert!((a - b).abs() <= 1e-5 * scale.max(1.0), "{a} vs {b}");
        }
        assert_eq!((q2, g2), grads_under(&net, &batch, &c, cut));
    }

    // Checks dL/dθ for every per-kind DSRNet tensor (the shared q/k/v get gradient from both
    // pools, W_o (d, 2d) from both halves) of L = Σ c ⊙ Q(features) on a batch with agents
    // that sense both kinds, one kind only, and nothing.
    #[test]
    fn per_kind_dsrnet_gradients_match_finite_differences() {
        use dsrnet_runtime::EntityKind::{Obstacle, Uav};
        let mut rng = ChaCha8Rng::seed_from_u64(29);
        let cfg = per_kind(DsrNetConfig {
            d_model: 8,
            n_heads: 2,
            mlp_hidden: vec![12, 10],
            attention: Attention::Shared,
            action_set: ActionSet::V1,
        });
        let net = DsrNet::init(&cfg, &mut rng).unwrap();
        let mut feats: Vec<_> = [4, 0, 3, 5]
            .iter()
            .map(|&n| random_features(n, &mut rng))
            .collect();
        feats[0].kinds[..4].copy_from_slice(&[Uav, Obstacle, Obstacle, Uav]);
        feats[2].kinds[..3].copy_from_slice(&[Uav; 3]);
        feats[3].kinds[..5].copy_from_slice(&[Obstacle; 5]);
        let batch = AgentBatch::from_features(&feats);
        let c = rand_vec(feats.len() * net.n_actions(), 1.0, &mut rng);
        let loss = |m: &DsrNet| -> f64 {
            m.q_values(&batch)
                .iter()
                .zip(&c)
                .map(|(&a, &b)| f64::from(a * b))
                .sum()
        };
        let (_, cache) = net.forward(&batch);
        assert_eq!(cache.attention().len(), 4 * 2 * 2 * 6);
        let mut g = net.zeros_like();
        net.backward(&cache, &c, &mut g);
        check_param_grads(&net, &g, loss, 1e-3, 0.02);
    }

    // Checks dL/dθ for every DSRNet tensor (own, both kind tables, attention, MLP, head) of
    // L = Σ c ⊙ Q(features) on a batch with absent entities and an agent with n = 0, for the
    // 9-row head of action set 1 and the 17-row head of set 2. Each seed keeps every ReLU
    // input farther than the step from its kink: on these d 8 networks about a third of the
    // seeds do not, for either set alike, and the one-sided slope then fails the check.
    #[test]
    fn dsrnet_gradients_match_finite_differences() {
        for (action_set, seed) in [(ActionSet::V1, 9), (ActionSet::V2, 10)] {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let cfg = DsrNetConfig {
                d_model: 8,
                n_heads: 2,
                mlp_hidden: vec![12, 10],
                attention: Attention::Shared,
                action_set,
            };
            let net = DsrNet::init(&cfg, &mut rng).unwrap();
            assert_eq!(net.n_actions(), action_set.len());
            let feats: Vec<_> = [4, 0, 2, 5]
                .iter()
                .map(|&n| random_features(n, &mut rng))
                .collect();
            let batch = AgentBatch::from_features(&feats);
            let c = rand_vec(feats.len() * net.n_actions(), 1.0, &mut rng);
            let loss = |m: &DsrNet| -> f64 {
                m.q_values(&batch)
                    .iter()
                    .zip(&c)
                    .map(|(&a, &b)| f64::from(a * b))
                    .sum()
            };
            let (q, cache) = net.forward(&batch);
            assert_eq!(q.len(), 4 * action_set.len());
            let mut g = net.zeros_like();
            net.backward(&cache, &c, &mut g);
            check_param_grads(&net, &g, loss, 1e-3, 0.02);
        }
    }

    #[test]
    fn set_2_widens_only_the_head() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for (cfg, n_params) in [
            (DsrNetConfig::student(), 4_057),
            (DsrNetConfig::teacher(), 53_065),
        ] {
            let hidden = *cfg.mlp_hidden.last().unwrap();
            let v2 = DsrNetConfig {
                action_set: ActionSet::V2,
                ..cfg.clone()
            };
            let net = DsrNet::init(&v2, &mut rng).unwrap();
            assert_eq!(net.n_actions(), 17);
            assert_eq!(net.n_params(), n_params + 8 * (hidden + 1));
            let shapes = net.tensor_shapes();
            let head = shapes.iter().find(|(n, _)| n == "head.w").unwrap();
            assert_eq!(head.1, 17 * hidden);
            // The runtime's architecture of the config is set 2, and back.
            let arch = v2.architecture().unwrap();
            assert_eq!((arch.action_set(), arch.n_actions), (ActionSet::V2, 17));
            assert_eq!(arch.param_count(), net.n_params());
            assert_eq!(DsrNetConfig::from_architecture(&arch), v2);
            let feats: Vec<_> = (0..5).map(|i| random_features(i, &mut rng)).collect();
            assert_eq!(
                net.q_values(&AgentBatch::from_features(&feats)).len(),
                5 * 17
            );
        }
    }
}
