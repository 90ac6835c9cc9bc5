//! The textbook forward pass in plain loops: the yardstick every fast path is tested against.
//!
//! Unlike [`crate::Model::q_values`] it does *not* reassociate attention: it projects every
//! token to a key `W_k t_j` and a value `W_v t_j + b_v`, exactly as `docs/NETWORK.md` derives
//! the reassociated form from. Agreement therefore also checks the reassociation. Slow, and
//! about 30 KiB of stack; meant for tests and parity checks, not for flight.

use crate::action::MAX_ACTIONS;
use crate::arch::{MAX_D_MODEL, MAX_TOKENS};
use crate::featurize::{Features, MAX_ENTITIES};
use crate::Model;

/// `out = W x (+ b)`, `W` row-major `out.len() × x.len()`.
fn affine(w: &[f32], b: Option<&[f32]>, x: &[f32], out: &mut [f32]) {
    let cols = x.len();
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = b.map_or(0.0, |b| b[i]);
        for (j, xj) in x.iter().enumerate() {
            acc += w[i * cols + j] * xj;
        }
        *o = acc;
    }
}

/// relu that keeps NaN, as the kernels do.
fn relu(v: &mut [f32]) {
    for x in v {
        if *x < 0.0 {
            *x = 0.0;
        }
    }
}

/// Q-values of `model` for `features`, computed the slow, obvious way: the first
/// `model.action_set().len()` entries, the rest zero (as [`Model::q_values`]).
pub fn q_values(model: &Model<'_>, features: &Features) -> [f32; MAX_ACTIONS] {
    let w = model.weights();
    let dims = model.dims();
    let (d, n_heads, d_head) = (dims.d_model, dims.n_heads, dims.d_head);
    let n = features.n_entities.min(MAX_ENTITIES);

    let mut tokens = [[0.0f32; MAX_D_MODEL]; MAX_TOKENS];
    affine(w.own_w, Some(w.own_b), &features.own, &mut tokens[0][..d]);
    relu(&mut tokens[0][..d]);
    for j in 0..n {
        let k = features.kinds[j].index();
        affine(
            w.ent_w[k],
            Some(w.ent_b[k]),
            &features.entities[j],
            &mut tokens[j + 1][..d],
        );
        relu(&mut tokens[j + 1][..d]);
    }

    let mut q = [0.0f32; MAX_D_MODEL];
    affine(w.q_w, Some(w.q_b), &tokens[0][..d], &mut q[..d]);
    let mut keys = [[0.0f32; MAX_D_MODEL]; MAX_TOKENS];
    let mut values = [[0.0f32; MAX_D_MODEL]; MAX_TOKENS];
    for j in 0..=n {
        affine(w.k_w, None, &tokens[j][..d], &mut keys[j][..d]);
        affine(w.v_w, Some(w.v_b), &tokens[j][..d], &mut values[j][..d]);
    }

    // One pool of every token (shared), or one per kind, UAVs first, each with e_0 (per-kind).
    let n_pools = dims.n_pools;
    let mut attended = [0.0f32; 2 * MAX_D_MODEL];
    for pool in 0..n_pools {
        let in_pool = |j: usize| j == 0 || n_pools == 1 || features.kinds[j - 1].index() == pool;
        for h in 0..n_heads {
            let rows = h * d_head..(h + 1) * d_head;
            let mut scores = [0.0f32; MAX_TOKENS];
            for j in (0..=n).filter(|&j| in_pool(j)) {
                let dot: f32 = rows.clone().map(|i| q[i] * keys[j][i]).sum();
                scores[j] = dot / libm::sqrtf(d_head as f32);
            }
            let max = (0..=n)
                .filter(|&j| in_pool(j))
                .fold(f32::NEG_INFINITY, |m, j| m.max(scores[j]));
            let mut sum = 0.0;
            for j in (0..=n).filter(|&j| in_pool(j)) {
                scores[j] = libm::expf(scores[j] - max);
                sum += scores[j];
            }
            for i in rows {
                attended[pool * d + i] = (0..=n)
                    .filter(|&j| in_pool(j))
                    .map(|j| scores[j] / sum * values[j][i])
                    .sum();
            }
        }
    }

    let mut z = [0.0f32; 2 * MAX_D_MODEL];
    z[..d].copy_from_slice(&tokens[0][..d]);
    affine(
        w.o_w,
        Some(w.o_b),
        &attended[..n_pools * d],
        &mut z[d..2 * d],
    );

    let mut x = [0.0f32; 2 * MAX_D_MODEL + crate::arch::MAX_HIDDEN];
    let mut width = 2 * d;
    x[..width].copy_from_slice(&z[..width]);
    for i in 0..dims.n_mlp {
        let mut y = [0.0f32; crate::arch::MAX_HIDDEN];
        let out = dims.mlp[i];
        affine(w.mlp_w[i], Some(w.mlp_b[i]), &x[..width], &mut y[..out]);
        relu(&mut y[..out]);
        x[..out].copy_from_slice(&y[..out]);
        width = out;
    }
    let mut out = [0.0f32; MAX_ACTIONS];
    affine(
        w.head_w,
        Some(w.head_b),
        &x[..width],
        &mut out[..dims.n_actions],
    );
    out
}
