//! The N-invariant monotonic QMIX mixer (`docs/NETWORK.md`, "The mixer").
//!
//! One group is one (episode, timestep): up to N agents with Q-values `q_i`, global-frame
//! states `u_i` (d_state) and an alive mask. With m = d_mix and e = d_embed:
//!
//! ```text
//! p_i   = relu(W_φ u_i + b_φ)                          (m)
//! g     = mean over alive i of p_i                     (m)   0 when nobody is alive
//! w1_i  = |A [p_i ; g] + a|                            (e)   non-negative
//! b1    = B g + b_B                                    (e)
//! h     = elu(Σ_{alive i} q_i w1_i + b1)               (e)   (or the mean: MixerPooling)
//! Q_tot = |C g + c| · h + V(g)                          V: m → m → 1, relu
//! ```
//!
//! Inputs q (G, N), u (G, N, d_state), alive (G, N) → Q_tot (G). Monotone in every q_i
//! (`∂Q_tot/∂q_i = Σ_k |C g + c|_k · elu'_k · w1_ik ≥ 0`) and invariant to agent order and to
//! dead agents, so the same mixer runs at any N. Backward returns dQ_tot/dq (G, N) and adds
//! the parameter gradients.

use rand::Rng;

use super::activation::{elu, elu_backward, relu, relu_backward};
use super::dsrnet::{check_layer, ConfigError};
use super::kernels::{add_col_sums, axpy, gemm_ab, gemm_abt, gemm_atb, View, ViewMut};
use super::linear::Linear;
use super::mlp::{Mlp, MlpCache, MlpScratch};
use super::params::{visit_prefixed, visit_prefixed_mut, Parameters};

/// How the mixing layer pools the agents' weighted Q-values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MixerPooling {
    /// `Σ_i q_i w1_i` (default): the form the shipped teacher learned with.
    #[default]
    Sum,
    /// `mean_i q_i w1_i`: the pre-activation's scale does not grow with N. In the one
    /// seed measured (docs/TRAINING.md) it learned slower at N = 4.
    Mean,
    /// `(N_ref / N) Σ_{alive i} q_i w1_i`, N the team's size (every agent slot of the group,
    /// alive or not), written `pooling = { team-scaled = N_ref }`. At N = N_ref it is the sum,
    /// so a mixer trained with `sum` at N_ref computes the same Q_tot under it; at other N it
    /// keeps the pre-activation on the scale of the team reward, which is a mean over the team
    /// (Σ r_i / N): the sum's grows with N, and a mixer transferred from N_ref = 4 to 32 starts
    /// with its Q_tot off by about N / N_ref. Dead agents count in N because their share of the
    /// team reward (zero) does.
    TeamScaled(u32),
}

/// One pooling of each kind (team-scaled at N_ref = 2), for the tests that must hold under
/// every pooling.
#[cfg(test)]
pub(crate) const EVERY_POOLING: [MixerPooling; 3] = [
    MixerPooling::Sum,
    MixerPooling::Mean,
    MixerPooling::TeamScaled(2),
];

/// Sizes of the mixer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MixerConfig {
    /// Size of one agent's global-frame state u_i (the sim's `GLOBAL_STATE_DIM`).
    pub d_state: usize,
    /// Mixing embedding size e (default 32).
    pub d_embed: usize,
    /// Per-agent hypernetwork feature size m = size of p_i and g (default 32).
    pub d_mix: usize,
    /// Sum or mean over agents in the mixing layer (default sum).
    pub pooling: MixerPooling,
}

impl MixerConfig {
    /// The default sizes (e = 32, m = 32) for a given state size.
    pub fn with_state_dim(d_state: usize) -> Self {
        MixerConfig {
            d_state,
            d_embed: 32,
            d_mix: 32,
            pooling: MixerPooling::Sum,
        }
    }

    /// Checks the sizes.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.d_state == 0 || self.d_embed == 0 || self.d_mix == 0 {
            return Err(ConfigError::EmptyLayer);
        }
        Ok(())
    }
}

/// The mixer's inputs for G groups of N agent slots, row-major.
#[derive(Clone, Copy, Debug)]
pub struct MixerBatch<'a> {
    /// Groups G.
    pub n_groups: usize,
    /// Agent slots per group N.
    pub n_agents: usize,
    /// Chosen-action Q-values, (G, N); dead slots are ignored.
    pub q: &'a [f32],
    /// Agent global-frame states, (G, N, d_state).
    pub states: &'a [f32],
    /// Alive mask, (G, N).
    pub alive: &'a [bool],
    /// Each group's team size (G), where a batch pads smaller teams up to N slots (episodes
    /// of several swarm sizes in one batch); `None`: every team has N agents. Padding slots
    /// are absent, not dead: the alive mask keeps them out of every sum, and only
    /// team-scaled pooling, whose N counts a team's dead agents, reads this.
    pub team_sizes: Option<&'a [usize]>,
}

/// The monotonic, N-invariant QMIX mixer.
#[derive(Clone, Debug, PartialEq)]
pub struct Mixer {
    cfg: MixerConfig,
    phi: Linear,
    /// A: (e, 2m), applied to [p_i ; g].
    a: Linear,
    b: Linear,
    c: Linear,
    v: Mlp,
}

/// What the mixer forward saves for backward. Per-agent tensors hold the alive slots only,
/// in slot order: a dead slot's p_i and w1_i enter nothing, and in a training batch about
/// half the slots are dead (arrived, crashed, or padding of a smaller swarm).
#[derive(Clone, Debug, Default)]
pub struct MixerCache {
    n_groups: usize,
    n_agents: usize,
    /// The slot (group · N + agent) of every alive agent, ascending, (L).
    live: Vec<usize>,
    /// q of the alive slots, (L).
    q: Vec<f32>,
    /// u of the alive slots, (L, d_state).
    states: Vec<f32>,
    n_alive: Vec<usize>,
    /// Team size per group, (G).
    team_size: Vec<usize>,
    /// p, (L, m).
    p: Vec<f32>,
    /// g, (G, m).
    g: Vec<f32>,
    /// A [p_i ; g] + a before |·|, (L, e).
    pre1: Vec<f32>,
    /// h, (G, e).
    h: Vec<f32>,
    /// C g + c before |·|, (G, e).
    wc: Vec<f32>,
    v: MlpCache,
}

fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl Mixer {
    /// A mixer from given layers: φ (d_state → m), A (2m → e), B (m → e), C (m → e), V (m → .. → 1).
    pub fn new(
        cfg: MixerConfig,
        phi: Linear,
        a: Linear,
        b: Linear,
        c: Linear,
        v: Mlp,
    ) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let (m, e) = (cfg.d_mix, cfg.d_embed);
        check_layer("phi", (cfg.d_state, m), (phi.d_in(), phi.d_out()))?;
        check_layer("a", (2 * m, e), (a.d_in(), a.d_out()))?;
        check_layer("b", (m, e), (b.d_in(), b.d_out()))?;
        check_layer("c", (m, e), (c.d_in(), c.d_out()))?;
        check_layer("v", (m, 1), (v.d_in(), v.d_out()))?;
        Ok(Mixer {
            cfg,
            phi,
            a,
            b,
            c,
            v,
        })
    }

    /// A randomly initialised mixer.
    pub fn init<R: Rng + ?Sized>(cfg: &MixerConfig, rng: &mut R) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let (m, e) = (cfg.d_mix, cfg.d_embed);
        let phi = Linear::init(cfg.d_state, m, rng);
        let a = Linear::init(2 * m, e, rng);
        let b = Linear::init(m, e, rng);
        let c = Linear::init(m, e, rng);
        let v = Mlp::init(m, &[m], 1, rng);
        Ok(Mixer {
            cfg: cfg.clone(),
            phi,
            a,
            b,
            c,
            v,
        })
    }

    /// The sizes.
    pub fn config(&self) -> &MixerConfig {
        &self.cfg
    }

    /// Weight of one alive agent in the pooled mixing sum: 1 (sum), 1 / alive (mean) or
    /// N_ref / team size (team-scaled).
    fn pool_scale(&self, n_alive: usize, team_size: usize) -> f32 {
        match self.cfg.pooling {
            MixerPooling::Sum => 1.0,
            MixerPooling::Mean => 1.0 / n_alive.max(1) as f32,
            MixerPooling::TeamScaled(reference) => reference as f32 / team_size.max(1) as f32,
        }
    }

    /// Q_tot (G) only.
    pub fn q_tot(&self, batch: &MixerBatch<'_>) -> Vec<f32> {
        self.forward(batch).0
    }

    /// Q_tot (G) and the cache for backward.
    pub fn forward(&self, batch: &MixerBatch<'_>) -> (Vec<f32>, MixerCache) {
        let (n_g, n_a) = (batch.n_groups, batch.n_agents);
        let (m, e, d_s) = (self.cfg.d_mix, self.cfg.d_embed, self.cfg.d_state);
        let rows = n_g * n_a;
        assert_eq!(batch.q.len(), rows, "q shape");
        assert_eq!(batch.alive.len(), rows, "alive shape");
        assert_eq!(batch.states.len(), rows * d_s, "states shape");
        let team_size = match batch.team_sizes {
            Some(t) => {
                assert_eq!(t.len(), n_g, "team sizes shape");
                t.to_vec()
            }
            None => vec![n_a; n_g],
        };
        let live: Vec<usize> = (0..rows).filter(|&s| batch.alive[s]).collect();
        let n_live = live.len();
        let mut states = Vec::with_capacity(n_live * d_s);
        for &s in &live {
            states.extend_from_slice(&batch.states[s * d_s..(s + 1) * d_s]);
        }
        let mut c = MixerCache {
            n_groups: n_g,
            n_agents: n_a,
            q: live.iter().map(|&s| batch.q[s]).collect(),
            states,
            live,
            team_size,
            ..MixerCache::default()
        };
        // 1. p_i for every alive slot in one GEMM.
        c.p = vec![0.0; n_live * m];
        self.phi.forward_into(
            View::new(&c.states, n_live, d_s),
            ViewMut::new(&mut c.p, n_live, m),
        );
        relu(&mut c.p);
        // 2. g = mean over alive slots (each group's p_i summed in slot order).
        c.g = vec![0.0; n_g * m];
        c.n_alive = vec![0; n_g];
        for (r, &s) in c.live.iter().enumerate() {
            let gi = s / n_a;
            axpy(
                &mut c.g[gi * m..(gi + 1) * m],
                1.0,
                &c.p[r * m..(r + 1) * m],
            );
            c.n_alive[gi] += 1;
        }
        for (g, &n) in c.g.chunks_exact_mut(m).zip(&c.n_alive) {
            if n > 0 {
                let inv = 1.0 / n as f32;
                g.iter_mut().for_each(|x| *x *= inv);
            }
        }
        let g = View::new(&c.g, n_g, m);
        // 3. A [p_i ; g] + a = A_p p_i + (A_g g + a), A_p/A_g the two column halves of A.
        c.pre1 = vec![0.0; n_live * e];
        gemm_abt(
            ViewMut::new(&mut c.pre1, n_live, e),
            false,
            View::new(&c.p, n_live, m),
            self.a.weight().cols_range(0, m),
        );
        let mut ag = vec![0.0; n_g * e];
        ViewMut::new(&mut ag, n_g, e).fill_rows(self.a.bias());
        gemm_abt(
            ViewMut::new(&mut ag, n_g, e),
            true,
            g,
            self.a.weight().cols_range(m, m),
        );
        for (r, &s) in c.live.iter().enumerate() {
            let gi = s / n_a;
            axpy(
                &mut c.pre1[r * e..(r + 1) * e],
                1.0,
                &ag[gi * e..(gi + 1) * e],
            );
        }
        // 4. h = elu(Σ_alive q_i |pre1_i| + B g + b_B), or the mean over alive agents.
        c.h = vec![0.0; n_g * e];
        self.b.forward_into(g, ViewMut::new(&mut c.h, n_g, e));
        for (r, &s) in c.live.iter().enumerate() {
            let gi = s / n_a;
            let qs = c.q[r] * self.pool_scale(c.n_alive[gi], c.team_size[gi]);
            let (h, pre) = (&mut c.h[gi * e..(gi + 1) * e], &c.pre1[r * e..(r + 1) * e]);
            for (hk, &pk) in h.iter_mut().zip(pre) {
                *hk += qs * pk.abs();
            }
        }
        elu(&mut c.h);
        // 5. Q_tot = |C g + c| · h + V(g).
        c.wc = vec![0.0; n_g * e];
        self.c.forward_into(g, ViewMut::new(&mut c.wc, n_g, e));
        self.v.forward_into(g, &mut c.v);
        let v = c.v.output();
        let q_tot = (0..n_g)
            .map(|gi| {
                let (wc, h) = (&c.wc[gi * e..(gi + 1) * e], &c.h[gi * e..(gi + 1) * e]);
                wc.iter().zip(h).map(|(w, h)| w.abs() * h).sum::<f32>() + v[gi]
            })
            .collect();
        (q_tot, c)
    }

    /// Adds dL/dθ into `grads` given `dq_tot` = dL/dQ_tot (G); returns dL/dq (G, N), zero for
    /// dead slots.
    pub fn backward(&self, cache: &MixerCache, dq_tot: &[f32], grads: &mut Mixer) -> Vec<f32> {
        let c = cache;
        let (n_g, n_a) = (c.n_groups, c.n_agents);
        let (m, e, d_s) = (self.cfg.d_mix, self.cfg.d_embed, self.cfg.d_state);
        let rows = n_g * n_a;
        assert_eq!(dq_tot.len(), n_g, "dq_tot shape");
        let g = View::new(&c.g, n_g, m);
        let mut dg = vec![0.0; n_g * m];
        // 5. V(g) and |C g + c| · h
        self.v.backward_into(
            g,
            &c.v,
            dq_tot,
            &mut grads.v,
            Some(ViewMut::new(&mut dg, n_g, m)),
            &mut MlpScratch::default(),
        );
        let mut dwc = vec![0.0; n_g * e];
        let mut dpre_h = vec![0.0; n_g * e];
        for (gi, &dqt) in dq_tot.iter().enumerate() {
            for i in gi * e..(gi + 1) * e {
                dwc[i] = dqt * c.h[i] * sign(c.wc[i]);
                dpre_h[i] = dqt * c.wc[i].abs();
            }
        }
        let dwc = View::new(&dwc, n_g, e);
        self.c.backward_params(g, dwc, &mut grads.c);
        self.c
            .backward_input_into(dwc, ViewMut::new(&mut dg, n_g, m), true);
        // 4. h = elu(Σ or mean of q_i w1_i + b1)
        elu_backward(&c.h, &mut dpre_h);
        let dpre_h_v = View::new(&dpre_h, n_g, e);
        self.b.backward_params(g, dpre_h_v, &mut grads.b);
        self.b
            .backward_input_into(dpre_h_v, ViewMut::new(&mut dg, n_g, m), true);
        let n_live = c.live.len();
        let mut dq = vec![0.0; rows];
        let mut dpre1 = vec![0.0; n_live * e];
        for (r, &s) in c.live.iter().enumerate() {
            let gi = s / n_a;
            let inv = self.pool_scale(c.n_alive[gi], c.team_size[gi]);
            let dh = &dpre_h[gi * e..(gi + 1) * e];
            let pre = &c.pre1[r * e..(r + 1) * e];
            let mut acc = 0.0;
            let qs = c.q[r] * inv;
            for ((d1, &dk), &pk) in dpre1[r * e..(r + 1) * e].iter_mut().zip(dh).zip(pre) {
                acc += dk * pk.abs();
                *d1 = qs * dk * sign(pk);
            }
            dq[s] = acc * inv;
        }
        // 3. pre1_i = A_p p_i + A_g g + a
        let dpre1_v = View::new(&dpre1, n_live, e);
        let p = View::new(&c.p, n_live, m);
        let a_cols = 2 * m;
        gemm_atb(
            ViewMut::new(&mut grads.a.w, e, a_cols).into_cols(0, m),
            true,
            dpre1_v,
            p,
        );
        add_col_sums(&mut grads.a.b, dpre1_v);
        let mut dsum1 = vec![0.0; n_g * e];
        for (r, &s) in c.live.iter().enumerate() {
            let gi = s / n_a;
            axpy(
                &mut dsum1[gi * e..(gi + 1) * e],
                1.0,
                &dpre1[r * e..(r + 1) * e],
            );
        }
        let dsum1 = View::new(&dsum1, n_g, e);
        gemm_atb(
            ViewMut::new(&mut grads.a.w, e, a_cols).into_cols(m, m),
            true,
            dsum1,
            g,
        );
        gemm_ab(
            ViewMut::new(&mut dg, n_g, m),
            true,
            dsum1,
            self.a.weight().cols_range(m, m),
        );
        let mut dp = vec![0.0; n_live * m];
        gemm_ab(
            ViewMut::new(&mut dp, n_live, m),
            false,
            dpre1_v,
            self.a.weight().cols_range(0, m),
        );
        // 2. g = mean over alive p_i
        for (r, &s) in c.live.iter().enumerate() {
            let gi = s / n_a;
            let inv = 1.0 / c.n_alive[gi] as f32;
            axpy(&mut dp[r * m..(r + 1) * m], inv, &dg[gi * m..(gi + 1) * m]);
        }
        // 1. p_i = relu(φ(u_i))
        relu_backward(&c.p, &mut dp);
        self.phi.backward_params(
            View::new(&c.states, n_live, d_s),
            View::new(&dp, n_live, m),
            &mut grads.phi,
        );
        dq
    }
}

impl Parameters for Mixer {
    fn visit(&self, f: &mut dyn FnMut(&str, &[f32])) {
        visit_prefixed("phi", &self.phi, f);
        visit_prefixed("a", &self.a, f);
        visit_prefixed("b", &self.b, f);
        visit_prefixed("c", &self.c, f);
        visit_prefixed("v", &self.v, f);
    }

    fn visit_mut(&mut self, f: &mut dyn FnMut(&str, &mut [f32])) {
        visit_prefixed_mut("phi", &mut self.phi, f);
        visit_prefixed_mut("a", &mut self.a, f);
        visit_prefixed_mut("b", &mut self.b, f);
        visit_prefixed_mut("c", &mut self.c, f);
        visit_prefixed_mut("v", &mut self.v, f);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grads, rand_vec};
    use crate::nn::params::ParametersExt;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const D_STATE: usize = 5;

    fn small_cfg() -> MixerConfig {
        MixerConfig {
            d_state: D_STATE,
            d_embed: 6,
            d_mix: 4,
            pooling: MixerPooling::Sum,
        }
    }

    struct Inputs {
        n_groups: usize,
        n_agents: usize,
        q: Vec<f32>,
        states: Vec<f32>,
        alive: Vec<bool>,
    }

    impl Inputs {
        fn random(n_groups: usize, n_agents: usize, rng: &mut ChaCha8Rng) -> Self {
            let q = rand_vec(n_groups * n_agents, 2.0, rng);
            let states = rand_vec(n_groups * n_agents * D_STATE, 1.0, rng);
            let alive = (0..n_groups * n_agents)
                .map(|_| rng.random_bool(0.7))
                .collect();
            Inputs {
                n_groups,
                n_agents,
                q,
                states,
                alive,
            }
        }

        fn batch(&self) -> MixerBatch<'_> {
            MixerBatch {
                n_groups: self.n_groups,
                n_agents: self.n_agents,
                q: &self.q,
                states: &self.states,
                alive: &self.alive,
                team_sizes: None,
            }
        }
    }

    use rand::Rng;

    // Checks dL/dθ for every mixer tensor (φ, A, B, C, V) and dL/dq of
    // L = Σ_g c_g Q_tot_g, with dead agents and one group where nobody is alive.
    #[test]
    fn mixer_gradients_match_finite_differences() {
        for pooling in EVERY_POOLING {
            mixer_gradients_match_finite_differences_with(pooling);
        }
    }

    fn mixer_gradients_match_finite_differences_with(pooling: MixerPooling) {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let mixer = Mixer::init(
            &MixerConfig {
                pooling,
                ..small_cfg()
            },
            &mut rng,
        )
        .unwrap();
        let mut x = Inputs::random(4, 3, &mut rng);
        x.alive[3..6].fill(false); // group 1: nobody alive
        x.alive[6] = true;
        x.alive[7] = false;
        let c = rand_vec(4, 1.0, &mut rng);
        let (_, cache) = mixer.forward(&x.batch());
        let mut g = mixer.zeros_like();
        let dq = mixer.backward(&cache, &c, &mut g);
        assert!(
            dq[3..6].iter().all(|&v| v == 0.0) && dq[7] == 0.0,
            "dead slots get no gradient"
        );
        let loss = |m: &Mixer, q: &[f32]| -> f64 {
            let b = MixerBatch { q, ..x.batch() };
            m.q_tot(&b)
                .iter()
                .zip(&c)
                .map(|(&a, &b)| f64::from(a * b))
                .sum()
        };
        check_param_grads(&mixer, &g, |m| loss(m, &x.q), 1e-3, 0.02);
        check_input_grad(&x.q, &dq, |q| loss(&mixer, q), 1e-3, 0.02);
    }

    // Monotonicity: ∂Q_tot/∂q_i ≥ 0 for random parameters and inputs, analytically and as a
    // finite increase of q_i.
    #[test]
    fn q_tot_is_monotone_in_every_agent_q() {
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
            let mixer = Mixer::init(&small_cfg(), &mut rng).unwrap();
            let x = Inputs::random(3, 4, &mut rng);
            let (q_tot, cache) = mixer.forward(&x.batch());
            let dq = mixer.backward(&cache, &[1.0; 3], &mut mixer.zeros_like());
            assert!(dq.iter().all(|&v| v >= 0.0), "seed {seed}: {dq:?}");
            for s in 0..x.q.len() {
                let mut q = x.q.clone();
                q[s] += 0.5;
                let bumped = mixer.q_tot(&MixerBatch { q: &q, ..x.batch() });
                assert!(bumped[s / 4] >= q_tot[s / 4] - 1e-6, "seed {seed} slot {s}");
            }
        }
    }

    #[test]
    fn q_tot_ignores_agent_order_and_dead_agents() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mixer = Mixer::init(&small_cfg(), &mut rng).unwrap();
        let mut x = Inputs::random(1, 4, &mut rng);
        x.alive = vec![true; 4];
        let base = mixer.q_tot(&x.batch())[0];
        // Reversed agent order.
        let mut rev = Inputs {
            q: x.q.clone(),
            states: x.states.clone(),
            alive: x.alive.clone(),
            ..x
        };
        rev.q.reverse();
        rev.states = x.states.chunks(D_STATE).rev().flatten().copied().collect();
        assert!((mixer.q_tot(&rev.batch())[0] - base).abs() < 1e-5);
        // Two dead agents with arbitrary values appended.
        let mut more = Inputs {
            n_agents: 6,
            q: x.q.clone(),
            states: x.states.clone(),
            alive: x.alive.clone(),
            ..x
        };
        more.q.extend([50.0, -50.0]);
        more.states.extend(rand_vec(2 * D_STATE, 9.0, &mut rng));
        more.alive.extend([false, false]);
        assert!((mixer.q_tot(&more.batch())[0] - base).abs() < 1e-5);
    }

    #[test]
    fn mean_pooled_q_tot_is_the_same_for_a_swarm_and_its_duplicate() {
        // Mean pooling makes the mixer scale-free in N: every agent present twice (same q,
        // same state) is the same team, so Q_tot must not change. A sum would fail this.
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let cfg = MixerConfig {
            pooling: MixerPooling::Mean,
            ..small_cfg()
        };
        let mixer = Mixer::init(&cfg, &mut rng).unwrap();
        let mut x = Inputs::random(1, 4, &mut rng);
        x.alive = vec![true; 4];
        let base = mixer.q_tot(&x.batch())[0];
        let twice = Inputs {
            n_agents: 8,
            q: [x.q.clone(), x.q.clone()].concat(),
            states: [x.states.clone(), x.states.clone()].concat(),
            alive: vec![true; 8],
            ..x
        };
        let doubled = mixer.q_tot(&twice.batch())[0];
        assert!((doubled - base).abs() < 1e-5, "{doubled} vs {base}");
    }

    #[test]
    fn team_scaled_pooling_is_the_sum_at_its_reference_size_and_scale_free_in_n() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let sum = Mixer::init(&small_cfg(), &mut rng).unwrap();
        let mut scaled = sum.clone();
        scaled.cfg.pooling = MixerPooling::TeamScaled(4);
        let mut x = Inputs::random(3, 4, &mut rng);
        x.alive[5] = false; // a dead agent still counts in the team of 4
        let (a, b) = (sum.q_tot(&x.batch()), scaled.q_tot(&x.batch()));
        assert_eq!(
            a, b,
            "team-scaled at N = N_ref must be the sum, bit for bit"
        );
        // The same team twice over is the same team: Q_tot must not change.
        let twice = Inputs {
            n_agents: 8,
            q: x.q.chunks(4).flat_map(|g| [g, g].concat()).collect(),
            states: x
                .states
                .chunks(4 * D_STATE)
                .flat_map(|g| [g, g].concat())
                .collect(),
            alive: x.alive.chunks(4).flat_map(|g| [g, g].concat()).collect(),
            ..x
        };
        for (d, s) in scaled.q_tot(&twice.batch()).iter().zip(&b) {
            assert!((d - s).abs() < 1e-5, "{d} vs {s}");
        }
    }

    #[test]
    fn a_group_with_nobody_alive_is_finite() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let mixer = Mixer::init(&small_cfg(), &mut rng).unwrap();
        let mut x = Inputs::random(2, 3, &mut rng);
        x.alive = vec![false; 6];
        let (q_tot, cache) = mixer.forward(&x.batch());
        let mut g = mixer.zeros_like();
        let dq = mixer.backward(&cache, &[1.0, -1.0], &mut g);
        assert!(q_tot.iter().all(|v| v.is_finite()));
        assert!(dq.iter().all(|&v| v == 0.0));
        assert!(g.all_finite());
    }
}
