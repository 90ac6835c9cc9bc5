//! The DSRNet agent network, batched, exactly as docs/NETWORK.md defines it.
//!
//! ```text
//! e_0 = relu(W_own s + b_own)                     own token            (B, d)
//! e_j = relu(W_kind(j) x_j + b_kind(j))           entity tokens        (B, k_pad, d)
//! c   = attention_pool([e_0, e_1 .. e_n])         query from e_0       (B, d)
//! z   = [e_0 ; c]                                                      (B, 2d)
//! Q   = MLP(z)                                    relu hidden, linear head (B, A)
//! ```
//!
//! All tokens of all agents are embedded with one GEMM per kind, q/r/o/c and the MLP are
//! GEMMs over the batch, and only the scores, softmax and pooling run per agent.

use dsrnet_runtime::{D_ENT, D_OWN, N_ACTIONS};
use rand::Rng;

use super::activation::relu_backward;
use super::attention::{sized, AttentionCache, AttentionPool, AttentionScratch};
use super::batch::AgentBatch;
use super::embedding::{EmbeddingCache, KindEmbedding};
use super::kernels::{axpy, View, ViewMut};
use super::linear::Linear;
use super::mlp::{Mlp, MlpCache, MlpScratch};
use super::params::{visit_prefixed, visit_prefixed_mut, Parameters};

/// Sizes of a DSRNet agent.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DsrNetConfig {
    /// Token size d (default teacher 64).
    pub d_model: usize,
    /// Attention heads H; must divide `d_model` (default teacher 4).
    pub n_heads: usize,
    /// MLP hidden sizes (default teacher [128, 128]).
    pub mlp_hidden: Vec<usize>,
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
        }
    }
}

impl std::error::Error for ConfigError {}

impl DsrNetConfig {
    /// The reference teacher: d 64, 4 heads, MLP 128, 128 (53,065 parameters).
    pub fn teacher() -> Self {
        DsrNetConfig {
            d_model: 64,
            n_heads: 4,
            mlp_hidden: vec![128, 128],
        }
    }

    /// The reference student: d 16, 2 heads, MLP 32, 32 (4,057 parameters).
    pub fn student() -> Self {
        DsrNetConfig {
            d_model: 16,
            n_heads: 2,
            mlp_hidden: vec![32, 32],
        }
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

/// Everything the batched forward computed, for backward; reuse it across calls
/// ([`DsrNet::forward_with`]) to keep the big buffers allocated.
#[derive(Clone, Debug, Default)]
pub struct DsrCache {
    batch: usize,
    k_pad: usize,
    own_in: Vec<f32>,
    /// Tokens T, (B, k_pad + 1, d): own token first, absent rows zero.
    tokens: Vec<f32>,
    token_mask: Vec<bool>,
    emb: EmbeddingCache,
    attn: AttentionCache,
    /// z = [e_0 ; c], (B, 2d).
    z: Vec<f32>,
    mlp: MlpCache,
}

impl DsrCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// Q of the last forward, (B, A) row-major.
    pub fn q(&self) -> &[f32] {
        self.mlp.output()
    }

    /// Number of agents of the last forward.
    pub fn n_agents(&self) -> usize {
        self.batch
    }

    /// Attention weights of the last forward, (B, H, k_pad + 1).
    pub fn attention(&self) -> &[f32] {
        self.attn.alpha()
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
        sizes.push(N_ACTIONS);
        let mlp_ok = mlp.layers().len() + 1 == sizes.len()
            && mlp
                .layers()
                .iter()
                .zip(sizes.windows(2))
                .all(|(l, w)| l.d_in() == w[0] && l.d_out() == w[1]);
        let ok = own.d_in() == D_OWN
            && own.d_out() == d
            && ent.d_in() == D_ENT
            && ent.d_out() == d
            && attn.d() == d
            && attn.n_heads() == cfg.n_heads
            && mlp_ok;
        if !ok {
            return Err(ConfigError::EmptyLayer);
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
        let attn = AttentionPool::init(d, cfg.n_heads, rng);
        let mlp = Mlp::init(2 * d, &cfg.mlp_hidden, N_ACTIONS, rng);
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

    /// Q-values (B, A) row-major and the cache for backward.
    pub fn forward(&self, batch: &AgentBatch) -> (Vec<f32>, DsrCache) {
        let mut cache = DsrCache::new();
        self.forward_with(batch, &mut cache);
        (cache.q().to_vec(), cache)
    }

    /// Q-values only (target network, acting).
    pub fn q_values(&self, batch: &AgentBatch) -> Vec<f32> {
        self.forward(batch).0
    }

    /// Forward into a reused cache; returns Q (B, A) row-major.
    pub fn forward_with<'c>(&self, batch: &AgentBatch, cache: &'c mut DsrCache) -> &'c [f32] {
        let d = self.cfg.d_model;
        let (n, k) = (batch.n_agents(), batch.k_pad());
        let n_tok = k + 1;
        cache.batch = n;
        cache.k_pad = k;
        cache.own_in.clear();
        cache.own_in.extend_from_slice(&batch.own);
        cache.tokens.resize(n * n_tok * d, 0.0);

        // 1. Own tokens straight into token slot 0 of every agent (row stride n_tok·d).
        let own_in = View::new(&batch.own, n, D_OWN);
        self.own
            .forward_view_relu(own_in, ViewMut::strided(&mut cache.tokens, n, d, n_tok * d));
        // 2. Entity tokens: one GEMM per kind over all agents, scattered into slots 1..=k.
        let ents = View::new(&batch.entities, n * k, D_ENT);
        let slot = |m: usize| (m / k) * n_tok + 1 + m % k;
        self.ent.forward_scatter(
            ents,
            &batch.kinds,
            &batch.mask,
            &mut cache.tokens,
            slot,
            &mut cache.emb,
        );
        cache.token_mask.clear();
        for b in 0..n {
            cache.token_mask.push(true);
            for j in 0..k {
                let present = batch.mask[b * k + j];
                cache.token_mask.push(present);
                if !present {
                    let o = (b * n_tok + 1 + j) * d;
                    cache.tokens[o..o + d].fill(0.0);
                }
            }
        }
        // 3. z = [e_0 ; c], attention writing straight into the right half.
        cache.z.resize(n * 2 * d, 0.0);
        for b in 0..n {
            cache.z[b * 2 * d..b * 2 * d + d]
                .copy_from_slice(&cache.tokens[b * n_tok * d..b * n_tok * d + d]);
        }
        let c = ViewMut::new(&mut cache.z, n, 2 * d).into_cols(d, d);
        self.attn
            .forward_into(&cache.tokens, n_tok, &cache.token_mask, c, &mut cache.attn);
        // 4. MLP to Q.
        self.mlp
            .forward_view(View::new(&cache.z, n, 2 * d), &mut cache.mlp);
        cache.mlp.output()
    }

    /// Adds dL/dθ into `grads` (same shape as `self`, e.g. from `zeros_like`) given
    /// `dq` = dL/dQ (B, A) row-major.
    pub fn backward(&self, cache: &DsrCache, dq: &[f32], grads: &mut DsrNet) {
        self.backward_with(cache, dq, grads, &mut DsrScratch::default());
    }

    /// [`DsrNet::backward`] with reused buffers: keep one [`DsrScratch`] per learner so the
    /// large per-step buffers are not allocated (and page-faulted in) again every update.
    pub fn backward_with(
        &self,
        cache: &DsrCache,
        dq: &[f32],
        grads: &mut DsrNet,
        scratch: &mut DsrScratch,
    ) {
        let d = self.cfg.d_model;
        let (n, k) = (cache.batch, cache.k_pad);
        let n_tok = k + 1;
        assert_eq!(dq.len(), n * N_ACTIONS, "dq shape");
        let DsrScratch {
            dz,
            dtokens,
            d_own,
            attn,
            mlp,
            emb,
        } = scratch;
        // 4. MLP
        let dz = sized(dz, n * 2 * d, false);
        let z = View::new(&cache.z, n, 2 * d);
        self.mlp.backward_view(
            z,
            &cache.mlp,
            dq,
            &mut grads.mlp,
            Some(ViewMut::new(&mut *dz, n, 2 * d)),
            mlp,
        );
        // 3. attention, then the direct e_0 path of z
        let dtokens = sized(dtokens, n * n_tok * d, true);
        let dc = View::new(dz, n, 2 * d).cols_range(d, d);
        self.attn.backward_into(
            &cache.attn,
            &cache.tokens,
            &cache.token_mask,
            dc,
            &mut grads.attn,
            dtokens,
            attn,
        );
        let d_own = sized(d_own, n * d, false);
        for b in 0..n {
            let t0 = b * n_tok * d;
            let row = &mut d_own[b * d..(b + 1) * d];
            row.copy_from_slice(&dtokens[t0..t0 + d]);
            axpy(row, 1.0, &dz[b * 2 * d..b * 2 * d + d]);
            relu_backward(&cache.tokens[t0..t0 + d], row);
        }
        // 1. own embedding
        let own_in = View::new(&cache.own_in, n, D_OWN);
        self.own
            .backward_params(own_in, View::new(d_own, n, d), &mut grads.own);
        // 2. entity embeddings
        let slot = |m: usize| (m / k) * n_tok + 1 + m % k;
        self.ent
            .backward_gather(&cache.emb, dtokens, slot, &mut grads.ent, None, emb);
    }
}

/// Reusable backward buffers of [`DsrNet::backward_with`].
#[derive(Clone, Debug, Default)]
pub struct DsrScratch {
    dz: Vec<f32>,
    dtokens: Vec<f32>,
    d_own: Vec<f32>,
    attn: AttentionScratch,
    mlp: MlpScratch,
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
        };
        assert!(matches!(
            DsrNet::init(&bad, &mut rng),
            Err(ConfigError::HeadsDoNotDivide { .. })
        ));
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
            for (a, o) in q_all[b * N_ACTIONS..(b + 1) * N_ACTIONS].iter().zip(&q_one) {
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
        assert!(q.len() == 2 * N_ACTIONS && q.iter().all(|v| v.is_finite()));
        let mut g = net.zeros_like();
        net.backward(&cache, &[1.0; 2 * N_ACTIONS], &mut g);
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

    // Checks dL/dθ for every DSRNet tensor (own, both kind tables, attention, MLP, head) of
    // L = Σ c ⊙ Q(features) on a batch with absent entities and an agent with n = 0.
    #[test]
    fn dsrnet_gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let cfg = DsrNetConfig {
            d_model: 8,
            n_heads: 2,
            mlp_hidden: vec![12, 10],
        };
        let net = DsrNet::init(&cfg, &mut rng).unwrap();
        let feats: Vec<_> = [4, 0, 2, 5]
            .iter()
            .map(|&n| random_features(n, &mut rng))
            .collect();
        let batch = AgentBatch::from_features(&feats);
        let c = rand_vec(feats.len() * N_ACTIONS, 1.0, &mut rng);
        let loss = |m: &DsrNet| -> f64 {
            m.q_values(&batch)
                .iter()
                .zip(&c)
                .map(|(&a, &b)| f64::from(a * b))
                .sum()
        };
        let (_, cache) = net.forward(&batch);
        let mut g = net.zeros_like();
        net.backward(&cache, &c, &mut g);
        check_param_grads(&net, &g, loss, 1e-3, 0.02);
    }
}
