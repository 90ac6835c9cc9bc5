//! Matrix–vector products in plain safe Rust, no dependency: a reference point for the
//! library backends and a fallback where nalgebra is unwanted.
//!
//! `W x` is one dot product per row with eight independent accumulator lanes (so the
//! compiler vectorises it and the adds do not wait on each other); `Mᵀ x` is four fused
//! axpys per pass over `y`. No intrinsics, no `unsafe`; chunked iteration lets the compiler
//! drop the bounds checks. (Two- and four-rows-at-a-time `W x` variants that share loads
//! of `x` measured 1.2–1.5× slower on x86-64 SSE2: the compiler spilled the accumulators.)

use super::{relu_in_place, Kernels};

/// Accumulator lanes per row.
const LANES: usize = 8;

/// Plain-Rust backend; see the module docs.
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
    for (yo, row) in y.iter_mut().zip(w.chunks_exact(cols)) {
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
