//! The fast backend: register-blocked matrix–vector products in plain safe Rust.
//!
//! Written for the shapes DSRNet has (a few dozen to a few hundred columns): `W x` takes
//! four rows at a time with eight-lane accumulators, so every load of `x` serves four rows
//! and the compiler vectorises the lanes (SSE2 by default, AVX with `-C target-cpu`); `Mᵀ x`
//! is four fused axpys per pass over `y`. No intrinsics, no `unsafe`; chunked iteration lets
//! the compiler drop the bounds checks.

use super::{relu_in_place, Kernels};

/// Accumulator lanes per row.
const LANES: usize = 8;

/// Register-blocked backend; see the module docs. The default of [`crate::Model::decide`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Blocked;

fn lane_sum(a: &[f32; LANES]) -> f32 {
    ((a[0] + a[4]) + (a[1] + a[5])) + ((a[2] + a[6]) + (a[3] + a[7]))
}

/// `x · w` for one row.
#[inline(always)]
fn dot(w: &[f32], x: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let (wc, xc) = (w.chunks_exact(LANES), x.chunks_exact(LANES));
    let tail: f32 = wc
        .remainder()
        .iter()
        .zip(xc.remainder())
        .map(|(a, b)| a * b)
        .sum();
    for (wv, xv) in wc.zip(xc) {
        for k in 0..LANES {
            acc[k] += wv[k] * xv[k];
        }
    }
    lane_sum(&acc) + tail
}

/// `[x · w0, x · w1, x · w2, x · w3]`, sharing every load of `x`.
#[inline(always)]
fn dot4(w: [&[f32]; 4], x: &[f32]) -> [f32; 4] {
    let mut acc = [[0.0f32; LANES]; 4];
    let xc = x.chunks_exact(LANES);
    let xt = xc.remainder();
    let [c0, c1, c2, c3] = w.map(|r| r.chunks_exact(LANES));
    let tails = [
        c0.remainder(),
        c1.remainder(),
        c2.remainder(),
        c3.remainder(),
    ];
    for ((((xv, w0), w1), w2), w3) in xc.zip(c0).zip(c1).zip(c2).zip(c3) {
        for k in 0..LANES {
            acc[0][k] += w0[k] * xv[k];
            acc[1][k] += w1[k] * xv[k];
            acc[2][k] += w2[k] * xv[k];
            acc[3][k] += w3[k] * xv[k];
        }
    }
    let mut out = [0.0; 4];
    for ((o, a), t) in out.iter_mut().zip(&acc).zip(tails) {
        *o = lane_sum(a) + t.iter().zip(xt).map(|(a, b)| a * b).sum::<f32>();
    }
    out
}

/// `y[i] = W[i] · x` (+ `y[i]` when `accumulate`), `W` row-major `y.len() × x.len()`.
#[inline(always)]
fn gemv_rows(w: &[f32], x: &[f32], y: &mut [f32], accumulate: bool) {
    let cols = x.len();
    if cols == 0 {
        if !accumulate {
            y.fill(0.0);
        }
        return;
    }
    let mut yb = y.chunks_exact_mut(4);
    let mut wb = w.chunks_exact(4 * cols);
    for (yv, block) in (&mut yb).zip(&mut wb) {
        let (r0, rest) = block.split_at(cols);
        let (r1, rest) = rest.split_at(cols);
        let (r2, r3) = rest.split_at(cols);
        let d = dot4([r0, r1, r2, r3], x);
        for (yo, di) in yv.iter_mut().zip(d) {
            *yo = if accumulate { *yo + di } else { di };
        }
    }
    for (yo, row) in yb
        .into_remainder()
        .iter_mut()
        .zip(wb.remainder().chunks_exact(cols))
    {
        let d = dot(row, x);
        *yo = if accumulate { *yo + d } else { d };
    }
}

impl Kernels for Blocked {
    #[inline]
    fn affine(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
        y.copy_from_slice(b);
        gemv_rows(w, x, y, true);
        if relu {
            relu_in_place(y);
        }
    }

    #[inline]
    fn matvec(m: &[f32], x: &[f32], y: &mut [f32]) {
        gemv_rows(m, x, y, false);
    }

    #[inline]
    fn matvec_t(m: &[f32], x: &[f32], y: &mut [f32]) {
        y.fill(0.0);
        let cols = y.len();
        if cols == 0 {
            return;
        }
        // y += x_i M[i] for four rows per pass over y.
        let mut mb = m.chunks_exact(4 * cols);
        let mut xb = x.chunks_exact(4);
        for (block, xv) in (&mut mb).zip(&mut xb) {
            let (r0, rest) = block.split_at(cols);
            let (r1, rest) = rest.split_at(cols);
            let (r2, r3) = rest.split_at(cols);
            let (x0, x1, x2, x3) = (xv[0], xv[1], xv[2], xv[3]);
            for ((((yo, a), b), c), d) in y.iter_mut().zip(r0).zip(r1).zip(r2).zip(r3) {
                *yo += (x0 * a + x1 * b) + (x2 * c + x3 * d);
            }
        }
        for (row, xi) in mb.remainder().chunks_exact(cols).zip(xb.remainder()) {
            for (yo, a) in y.iter_mut().zip(row) {
                *yo += xi * a;
            }
        }
    }
}
