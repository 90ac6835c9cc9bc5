//! The DSRNet forward pass of `docs/NETWORK.md`, reassociated, over any [`Kernels`] backend.
//!
//! Single-query attention never projects the tokens: `q_h·(W_{k,h} t_j) = t_j·(W_{k,h}ᵀ q_h)`
//! and `Σ_j α_hj (W_{v,h} t_j + b_{v,h}) = W_{v,h} (Σ_j α_hj t_j) + b_{v,h}` (the weights sum
//! to one), so attention costs `O(d² + n·d·H)` rather than `O(n·d²)`.
//!
//! Per-kind attention ([`Attention::PerKind`]) runs the same per-head pooling twice with the
//! same `r_h`, once over `[e_0, UAV tokens]` and once over `[e_0, obstacle tokens]`.

use crate::action::MAX_ACTIONS;
use crate::arch::{id, Architecture, Attention, MAX_MLP_LAYERS, MAX_TENSORS};
use crate::featurize::{Features, D_ENT, MAX_ENTITIES};
use crate::format::validate::TensorRange;
use crate::kernels::Kernels;
use crate::observation::EntityKind;
use crate::scratch::Buffers;
use crate::softmax::softmax_scaled;

/// Sizes of a validated architecture, as `usize`, precomputed once at load.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Dims {
    pub d_model: usize,
    pub n_heads: usize,
    pub d_head: usize,
    pub mlp: [usize; MAX_MLP_LAYERS],
    pub n_mlp: usize,
    pub inv_sqrt_d_head: f32,
    /// [`Attention::n_pools`]: 1 shared, 2 per-kind. A count, not the enum, for the reason
    /// `Architecture` keeps a code: no niche in `Model`, no extra stack at load.
    pub n_pools: usize,
    /// Q-values the head computes, [`crate::ActionSet::len`] of the model's set (9 or 17);
    /// the rest of the `MAX_ACTIONS` output stays zero.
    pub n_actions: usize,
}

impl Dims {
    /// Sizes of `arch`, which must have passed [`Architecture::validate`].
    pub fn new(arch: &Architecture) -> Self {
        let d_model = usize::from(arch.d_model);
        let n_heads = usize::from(arch.n_heads).max(1);
        let d_head = d_model / n_heads;
        let mut mlp = [0; MAX_MLP_LAYERS];
        for (m, &h) in mlp.iter_mut().zip(&arch.mlp_hidden) {
            *m = usize::from(h);
        }
        Dims {
            d_model,
            n_heads,
            d_head,
            mlp,
            n_mlp: arch.mlp_hidden.len(),
            inv_sqrt_d_head: 1.0 / libm::sqrtf(d_head as f32),
            n_pools: arch.attention().n_pools(),
            n_actions: usize::from(arch.n_actions).min(MAX_ACTIONS),
        }
    }

    /// Whether buffers for `d_model <= max_d_model` and MLP widths `<= max_hidden` hold this
    /// model's activations.
    pub fn fits(&self, max_d_model: usize, max_hidden: usize) -> bool {
        self.d_model <= max_d_model && self.mlp[..self.n_mlp].iter().all(|&h| h <= max_hidden)
    }
}

/// Every tensor of a model as a slice, resolved once per call from the validated ranges.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Weights<'w> {
    pub own_w: &'w [f32],
    pub own_b: &'w [f32],
    /// Indexed by [`crate::EntityKind::index`].
    pub ent_w: [&'w [f32]; 2],
    pub ent_b: [&'w [f32]; 2],
    pub q_w: &'w [f32],
    pub q_b: &'w [f32],
    pub k_w: &'w [f32],
    pub v_w: &'w [f32],
    pub v_b: &'w [f32],
    pub o_w: &'w [f32],
    pub o_b: &'w [f32],
    pub mlp_w: [&'w [f32]; MAX_MLP_LAYERS],
    pub mlp_b: [&'w [f32]; MAX_MLP_LAYERS],
    pub head_w: &'w [f32],
    pub head_b: &'w [f32],
}

impl<'w> Weights<'w> {
    /// Slices of `data` at `ranges` (validated, so always in bounds; empty otherwise).
    pub fn resolve(data: &'w [f32], ranges: &[TensorRange; MAX_TENSORS], n_mlp: usize) -> Self {
        let t = |i: usize| -> &'w [f32] {
            ranges
                .get(i)
                .and_then(|r| data.get(r.start as usize..r.end() as usize))
                .unwrap_or_default()
        };
        let head = id::MLP + 2 * n_mlp;
        Weights {
            own_w: t(id::OWN_W),
            own_b: t(id::OWN_B),
            ent_w: [t(id::ENT_W), t(id::ENT_W + 2)],
            ent_b: [t(id::ENT_B), t(id::ENT_B + 2)],
            q_w: t(id::Q_W),
            q_b: t(id::Q_B),
            k_w: t(id::K_W),
            v_w: t(id::V_W),
            v_b: t(id::V_B),
            o_w: t(id::O_W),
            o_b: t(id::O_B),
            mlp_w: core::array::from_fn(|i| if i < n_mlp { t(id::MLP + 2 * i) } else { &[] }),
            mlp_b: core::array::from_fn(|i| {
                if i < n_mlp {
                    t(id::MLP + 2 * i + 1)
                } else {
                    &[]
                }
            }),
            head_w: t(head),
            head_b: t(head + 1),
        }
    }
}

/// Q-values for `f`. `w` and `dims` come from a validated model, so every slice has the
/// length its kernel expects.
///
/// The buffers must fit the model ([`Dims::fits`]); callers check, as a model that does not
/// fit would index out of bounds.
///
/// On hosts the two reference shapes (student and teacher, [`Architecture::student`] and
/// [`Architecture::teacher`]) run their own copies of [`forward_dims`] with every size a
/// compile-time constant ([`forward_fixed`]), so LLVM unrolls the per-row and per-head loops
/// and drops the length logic of those tiny matrices. The copies run the same operations in
/// the same order as the general one (only what the compiler knows differs), so the results
/// are bit-identical (tested). Per-kind models always take the general copy. Bare-metal
/// targets (`target_os = "none"`) keep the one general copy: their flash is too small for two
/// more, and their decisions are the same anyway.
pub(crate) fn forward<K: Kernels, const D: usize, const H: usize>(
    w: &Weights<'_>,
    dims: &Dims,
    f: &Features,
    b: &mut Buffers<D, H>,
) -> [f32; MAX_ACTIONS] {
    #[cfg(not(target_os = "none"))]
    if dims.n_pools == Attention::Shared.n_pools() {
        let shape = (dims.d_model, dims.n_heads, dims.n_mlp, dims.mlp);
        if shape == (16, 2, 2, [32, 32, 0, 0]) {
            return forward_fixed::<K, D, H, 16, 2, 32, 32>(w, dims, f, b);
        }
        if shape == (64, 4, 2, [128, 128, 0, 0]) {
            return forward_fixed::<K, D, H, 64, 4, 128, 128>(w, dims, f, b);
        }
    }
    forward_dims::<K, D, H>(w, dims, f, b)
}

/// [`forward_dims`] for a model of width `DM`, `NH` heads and two MLP layers of `M0` and `M1`
/// (taking `1 / √d_head`, which is not a constant expression, and the action count from
/// `dims`): the sizes are constants, so the inlined body is specialised to them.
#[cfg(not(target_os = "none"))]
#[inline(never)]
fn forward_fixed<
    K: Kernels,
    const D: usize,
    const H: usize,
    const DM: usize,
    const NH: usize,
    const M0: usize,
    const M1: usize,
>(
    w: &Weights<'_>,
    dims: &Dims,
    f: &Features,
    b: &mut Buffers<D, H>,
) -> [f32; MAX_ACTIONS] {
    let dims = Dims {
        d_model: DM,
        n_heads: NH,
        d_head: DM / NH,
        mlp: [M0, M1, 0, 0],
        n_mlp: 2,
        inv_sqrt_d_head: dims.inv_sqrt_d_head,
        n_pools: Attention::Shared.n_pools(),
        n_actions: dims.n_actions,
    };
    forward_dims::<K, D, H>(w, &dims, f, b)
}

/// The forward pass for any validated `dims` (see [`forward`]).
#[inline(always)]
pub(crate) fn forward_dims<K: Kernels, const D: usize, const H: usize>(
    w: &Weights<'_>,
    dims: &Dims,
    f: &Features,
    b: &mut Buffers<D, H>,
) -> [f32; MAX_ACTIONS] {
    let (d, d_head) = (dims.d_model, dims.d_head);
    let n = f.n_entities.min(MAX_ENTITIES);
    let n_tok = n + 1;
    // Nested arrays read flat, rows of stride `d <= D`.
    let b_tokens = b.tokens.0.as_flattened_mut();

    // 1. Tokens: the own token e_0, then the entities grouped by kind (UAVs, then
    //    obstacles; attention does not depend on token order), each group through its
    //    kind's embedding as one small GEMM rather than one GEMV per entity.
    let (e0, ents) = b_tokens[..n_tok * d].split_at_mut(d);
    K::affine(w.own_w, w.own_b, &f.own, e0, true);
    let uav = EntityKind::Uav.index();
    let n_uav = f.kinds[..n].iter().filter(|k| k.index() == uav).count();
    // The featurizer already emits UAVs first; only other inputs (`q_values` accepts any
    // order) are copied into groups. Either way the rows, and so the tokens, are the same.
    let mut grouped: [[f32; D_ENT]; MAX_ENTITIES];
    let rows = if f.kinds[..n_uav].iter().all(|k| k.index() == uav) {
        &f.entities[..n]
    } else {
        grouped = [[0.0; D_ENT]; MAX_ENTITIES];
        let mut next = [0, n_uav];
        for (x, kind) in f.entities[..n].iter().zip(&f.kinds[..n]) {
            let slot = &mut next[usize::from(kind.index() != uav)];
            grouped[*slot] = *x;
            *slot += 1;
        }
        &grouped[..n]
    };
    let (x_uav, x_obstacle) = rows.as_flattened().split_at(n_uav * D_ENT);
    let (t_uav, t_obstacle) = ents.split_at_mut(n_uav * d);
    let obstacle = EntityKind::Obstacle.index();
    K::affine_rows(w.ent_w[uav], w.ent_b[uav], x_uav, t_uav, true);
    K::affine_rows(
        w.ent_w[obstacle],
        w.ent_b[obstacle],
        x_obstacle,
        t_obstacle,
        true,
    );
    let tokens = &b_tokens[..n_tok * d];
    let e0 = &tokens[..d];

    // 2. Query from the own token.
    let q = &mut b.query.0[..d];
    K::affine(w.q_w, w.q_b, e0, q, false);
    let q = &b.query.0[..d];

    if dims.n_pools == Attention::PerKind.n_pools() {
        // 3.–4. as below, one pool per kind (`attend_per_kind`).
        attend_per_kind::<K, D, H>(w, dims, n_uav, n_tok, b);
    } else {
        let b_keys = b.keys.0.as_flattened_mut();
        let b_pooled = b.pooled.0.as_flattened_mut();
        let b_z = b.z.0.as_flattened_mut();
        // 3. Per head: reassociated key r_h, scores over all tokens, softmax, pooled token p_h,
        //    then the value projection of the pooled token only.
        for h in 0..dims.n_heads {
            let head_rows = h * d_head..(h + 1) * d_head;
            let head_block = h * d_head * d..(h + 1) * d_head * d;
            let r = &mut b_keys[h * d..(h + 1) * d];
            K::matvec_t(&w.k_w[head_block.clone()], &q[head_rows.clone()], r);
            pool_head::<K>(
                tokens,
                r,
                dims.inv_sqrt_d_head,
                (
                    &mut b.scores[h * n_tok..(h + 1) * n_tok],
                    &mut b_pooled[h * d..(h + 1) * d],
                ),
                (&w.v_w[head_block], &w.v_b[head_rows.clone()]),
                &mut b.heads.0[head_rows],
            );
        }

        // 4. z = [e_0; c], c = W_o concat_h(o_h) + b_o.
        let (z_own, z_c) = b_z[..2 * d].split_at_mut(d);
        z_own.copy_from_slice(e0);
        K::affine(w.o_w, w.o_b, &b.heads.0[..d], z_c, false);
    }
    let b_z = b.z.0.as_flattened();

    // 5. MLP (relu), ping-ponging between the two hidden buffers, then the linear head.
    let [h0, h1] = &mut b.hidden.0;
    K::affine(
        w.mlp_w[0],
        w.mlp_b[0],
        &b_z[..2 * d],
        &mut h0[..dims.mlp[0]],
        true,
    );
    for i in 1..dims.n_mlp {
        let (src, dst) = if i % 2 == 1 {
            (&*h0, &mut *h1)
        } else {
            (&*h1, &mut *h0)
        };
        K::affine(
            w.mlp_w[i],
            w.mlp_b[i],
            &src[..dims.mlp[i - 1]],
            &mut dst[..dims.mlp[i]],
            true,
        );
    }
    let last_width = dims.mlp[dims.n_mlp.saturating_sub(1)];
    let last = if dims.n_mlp % 2 == 1 {
        &h0[..]
    } else {
        &h1[..]
    };
    // Only the model's actions: a set-1 head is the 9 rows it always was.
    let mut out = [0.0; MAX_ACTIONS];
    K::affine(
        w.head_w,
        w.head_b,
        &last[..last_width],
        &mut out[..dims.n_actions],
        false,
    );
    out
}

/// Steps 3 and 4 of the forward for [`Attention::PerKind`]: the reassociated keys `r_h` once,
/// then for each kind the per-head pooling of the shared path over `[e_0, that kind's
/// tokens]`, then `z = [e_0; W_o [o_uav; o_obs] + b_o]`.
///
/// The tokens are `[e_0, UAVs, obstacles]` (step 1), so the UAV pool is rows `0 ..= n_uav`.
/// For the obstacle pool, `e_0` is then copied over row `n_uav` (the last UAV token, no
/// longer needed; with no UAV that row is `e_0` already), which makes rows `n_uav .. n_tok`
/// read `[e_0, obstacles]`: no extra token buffer. Likewise `o` (2d) is built in `z` and `c`
/// in the head buffer before `z` is filled, so per-kind needs no more scratch than shared.
#[inline(always)]
fn attend_per_kind<K: Kernels, const D: usize, const H: usize>(
    w: &Weights<'_>,
    dims: &Dims,
    n_uav: usize,
    n_tok: usize,
    b: &mut Buffers<D, H>,
) {
    let (d, d_head) = (dims.d_model, dims.d_head);
    let b_tokens = b.tokens.0.as_flattened_mut();
    let b_keys = b.keys.0.as_flattened_mut();
    let b_pooled = b.pooled.0.as_flattened_mut();
    let b_z = b.z.0.as_flattened_mut();
    let q = &b.query.0[..d];
    for h in 0..dims.n_heads {
        let head_rows = h * d_head..(h + 1) * d_head;
        let head_block = h * d_head * d..(h + 1) * d_head * d;
        K::matvec_t(
            &w.k_w[head_block],
            &q[head_rows],
            &mut b_keys[h * d..(h + 1) * d],
        );
    }
    // UAVs first, then obstacles: `o[k·d + h·d_h + i] = o_{k,h}[i]`.
    let pools = [0..n_uav + 1, n_uav..n_tok];
    for (kind, rows) in pools.into_iter().enumerate() {
        if kind == 1 && n_uav > 0 {
            // A split copy, not `copy_within`: that would link a 1.5 KiB `memmove` into the
            // firmware for one row.
            let (e0, rest) = b_tokens.split_at_mut(n_uav * d);
            rest[..d].copy_from_slice(&e0[..d]);
        }
        let tokens = &b_tokens[rows.start * d..rows.end * d];
        let n_pool = rows.len();
        let o = &mut b_z[kind * d..(kind + 1) * d];
        for h in 0..dims.n_heads {
            let head_rows = h * d_head..(h + 1) * d_head;
            let head_block = h * d_head * d..(h + 1) * d_head * d;
            pool_head::<K>(
                tokens,
                &b_keys[h * d..(h + 1) * d],
                dims.inv_sqrt_d_head,
                (
                    &mut b.scores[h * n_pool..(h + 1) * n_pool],
                    &mut b_pooled[h * d..(h + 1) * d],
                ),
                (&w.v_w[head_block], &w.v_b[head_rows.clone()]),
                &mut o[head_rows],
            );
        }
    }
    let c = &mut b.heads.0[..d];
    K::affine(w.o_w, w.o_b, &b_z[..2 * d], c, false);
    // Row 0 still holds e_0: it was only ever copied from.
    let (z_own, z_c) = b_z[..2 * d].split_at_mut(d);
    z_own.copy_from_slice(&b_tokens[..d]);
    z_c.copy_from_slice(c);
}

/// One head of the attention over `tokens` (rows of width `d`), given its reassociated key
/// `r`: scores, softmax, the pooled token `p` and its value projection `o_h = W_{v,h} p + b_{v,h}`.
/// Both attention kinds run exactly these operations per head and pool.
#[inline(always)]
fn pool_head<K: Kernels>(
    tokens: &[f32],
    r: &[f32],
    inv_sqrt_d_head: f32,
    (alpha, p): (&mut [f32], &mut [f32]),
    (v_w, v_b): (&[f32], &[f32]),
    o_h: &mut [f32],
) {
    K::matvec(tokens, r, alpha);
    softmax_scaled(alpha, inv_sqrt_d_head);
    K::matvec_t(tokens, alpha, p);
    K::affine(v_w, v_b, p, o_h, false);
}

#[cfg(test)]
mod tests {
    //! The compile-time-shape copies of the forward pass against the general one: bit for bit.
    use super::*;
    use crate::kernels::{Blocked, Nalgebra};
    use crate::{random_model_bytes, Model, Scratch, StudentScratch, MAX_D_MODEL, MAX_HIDDEN};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_features(rng: &mut ChaCha8Rng, n: usize) -> Features {
        let mut f = Features::default();
        for v in &mut f.own {
            *v = rng.random_range(-3.0..3.0);
        }
        for j in 0..n {
            for v in &mut f.entities[j] {
                *v = rng.random_range(-3.0..3.0);
            }
            f.kinds[j] = if rng.random_bool(0.5) {
                EntityKind::Uav
            } else {
                EntityKind::Obstacle
            };
        }
        f.n_entities = n;
        f
    }

    /// `forward` (which takes the fixed-shape copy for `model`) and `forward_dims` on the
    /// model's run-time sizes (the general copy) give the same bits.
    fn check<K: Kernels, const D: usize, const H: usize>(
        model: &Model<'_>,
        f: &Features,
        b: &mut Buffers<D, H>,
    ) {
        let (w, dims) = (model.weights(), *model.dims());
        let fixed = forward::<K, D, H>(&w, &dims, f, b);
        let general = forward_dims::<K, D, H>(&w, core::hint::black_box(&dims), f, b);
        assert_eq!(
            fixed.map(f32::to_bits),
            general.map(f32::to_bits),
            "{dims:?} n={}",
            f.n_entities
        );
    }

    #[test]
    fn reference_shapes_are_bit_identical_to_the_general_forward() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut big = Scratch::new();
        let mut small = StudentScratch::zeroed();
        for arch in [Architecture::student(), Architecture::teacher()] {
            let shape = Dims::new(&arch);
            for seed in 0..4 {
                let bytes = random_model_bytes(&arch, seed).unwrap();
                let model = Model::from_bytes_owned(&bytes).unwrap();
                assert_eq!(*model.dims(), shape);
                for n in 0..=MAX_ENTITIES {
                    for _ in 0..3 {
                        let f = random_features(&mut rng, n);
                        check::<Blocked, MAX_D_MODEL, MAX_HIDDEN>(&model, &f, &mut big.buffers);
                        check::<Nalgebra, MAX_D_MODEL, MAX_HIDDEN>(&model, &f, &mut big.buffers);
                        if model.fits(16, 32) {
                            check::<Blocked, 16, 32>(&model, &f, &mut small.buffers);
                        }
                    }
                }
            }
        }
    }
}
