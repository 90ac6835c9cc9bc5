//! Matrix products in plain safe Rust, no dependency, shaped so that LLVM emits vertical
//! SIMD (SSE2 on any x86-64, NEON on aarch64) from portable code: the default backend.
//!
//! - `W x` (row-major `W`, one dot product per output) runs **four rows at a time**, each
//!   with eight accumulator lanes, so one load of `x` feeds four rows and the adds of the
//!   eight chains do not wait on each other. The horizontal sums, which dominate short rows
//!   when done one row at a time, are then one 4×4 transpose-and-add per four outputs.
//! - `Mᵀ x` is four fused axpys per pass over `y` (already vertical).
//! - Several rows through one affine layer (the entity embedding: rows = entities, a
//!   `n × 10` by `10 × d` product) is a small GEMM with the **rows in the SIMD lanes**: the
//!   input rows are transposed onto the stack (at most 16 columns × 8 rows), each weight is
//!   broadcast once per eight rows, and a register tile of 4 outputs × 8 rows accumulates
//!   with vertical multiply-adds only. The weights are read in place, in the file's
//!   row-major layout; nothing is transposed per model.
//!
//! No intrinsics, no `unsafe`, no target features beyond the baseline: array-typed chunks
//! (`as_chunks`) give LLVM fixed trip counts, so the inner loops unroll fully and bounds
//! checks disappear. Results differ from plain loops only by float reassociation.

use super::{relu_in_place, Kernels};

/// Accumulator lanes per row in `W x` (two SSE2 registers).
const LANES: usize = 8;
/// Rows per block of `W x` (their lane sums stay on the stack: 256 bytes).
const ROW_BLOCK: usize = 16;
/// Input width of the rows `affine_rows` runs as a GEMM: the entity features.
const GEMM_COLS: usize = crate::featurize::D_ENT;

/// Plain-Rust backend; see the module docs.
#[derive(Clone, Copy, Debug, Default)]
pub struct Blocked;

/// `acc += a ⊙ x`, lane by lane. Kept as its own loop per accumulator so that LLVM's SLP
/// vectoriser packs the lanes of one accumulator (vertical adds) rather than the same lane
/// of several accumulators (which needs shuffles on every step).
#[inline(always)]
fn mul_add<const L: usize>(acc: &mut [f32; L], a: &[f32; L], x: &[f32; L]) {
    for k in 0..L {
        acc[k] += a[k] * x[k];
    }
}

/// `acc += s · x`, lane by lane (a broadcast scalar).
#[inline(always)]
fn scale_add<const L: usize>(acc: &mut [f32; L], s: f32, x: &[f32; L]) {
    for k in 0..L {
        acc[k] += s * x[k];
    }
}

/// Row sums of four 4-lane partial sums: `[Σ a[0], Σ a[1], Σ a[2], Σ a[3]]`, written so that
/// the additions are vertical on a 4×4 transpose (two shuffle-and-add rounds).
#[inline(always)]
fn row_sums4(a: [[f32; 4]; 4]) -> [f32; 4] {
    let s01 = [
        a[0][0] + a[0][2],
        a[1][0] + a[1][2],
        a[0][1] + a[0][3],
        a[1][1] + a[1][3],
    ];
    let s23 = [
        a[2][0] + a[2][2],
        a[3][0] + a[3][2],
        a[2][1] + a[2][3],
        a[3][1] + a[3][3],
    ];
    [
        s01[0] + s01[2],
        s01[1] + s01[3],
        s23[0] + s23[2],
        s23[1] + s23[3],
    ]
}

/// `[a[0] + a[4], .., a[3] + a[7]]`: eight lanes to four.
#[inline(always)]
fn fold(a: [f32; LANES]) -> [f32; 4] {
    [a[0] + a[4], a[1] + a[5], a[2] + a[6], a[3] + a[7]]
}

/// `y[r] = W[r] · x (+ b[r])`, then relu if asked; `W` row-major `y.len() × x.len()`.
///
/// Rows go in blocks of `ROW_BLOCK`, four rows at a time sharing each load of `x`. Each row
/// leaves four lane sums in `partial` (storing them is what makes LLVM keep the SIMD lanes
/// along the row rather than packing the same lane of several rows), then every four rows
/// are summed with one transpose.
#[inline(always)]
fn gemv_rows(w: &[f32], x: &[f32], b: Option<&[f32]>, y: &mut [f32], relu: bool) {
    let cols = x.len();
    if cols == 0 {
        match b {
            Some(b) => y.copy_from_slice(b),
            None => y.fill(0.0),
        }
    } else {
        let (x8, x_tail) = x.as_chunks::<LANES>();
        let head = cols - x_tail.len();
        for (blk, (wb, yb)) in w
            .chunks(ROW_BLOCK * cols)
            .zip(y.chunks_mut(ROW_BLOCK))
            .enumerate()
        {
            let mut partial = [[0.0f32; 4]; ROW_BLOCK];
            let (p4, _) = partial.as_chunks_mut::<4>();
            let mut quads = wb.chunks_exact(4 * cols);
            for (quad, p) in (&mut quads).zip(p4.iter_mut()) {
                let (r0, rest) = quad.split_at(cols);
                let (r1, rest) = rest.split_at(cols);
                let (r2, r3) = rest.split_at(cols);
                let mut acc = [[0.0f32; LANES]; 4];
                let rows = r0
                    .as_chunks::<LANES>()
                    .0
                    .iter()
                    .zip(r1.as_chunks::<LANES>().0)
                    .zip(r2.as_chunks::<LANES>().0)
                    .zip(r3.as_chunks::<LANES>().0);
                for (xv, (((a, bw), c), d)) in x8.iter().zip(rows) {
                    mul_add(&mut acc[0], a, xv);
                    mul_add(&mut acc[1], bw, xv);
                    mul_add(&mut acc[2], c, xv);
                    mul_add(&mut acc[3], d, xv);
                }
                *p = acc.map(fold);
            }
            let done = wb.len() / cols - quads.remainder().len() / cols;
            for (p, row) in partial[done..]
                .iter_mut()
                .zip(quads.remainder().chunks_exact(cols))
            {
                let mut acc = [0.0f32; LANES];
                for (a, xv) in row.as_chunks::<LANES>().0.iter().zip(x8) {
                    mul_add(&mut acc, a, xv);
                }
                *p = fold(acc);
            }
            let mut sums = [0.0f32; ROW_BLOCK];
            for (s4, p4) in sums
                .as_chunks_mut::<4>()
                .0
                .iter_mut()
                .zip(partial.as_chunks::<4>().0)
            {
                *s4 = row_sums4(*p4);
            }
            // Columns past the last multiple of eight, in a loop of their own: folded into
            // the lane sums above they would stop LLVM from vectorising the rows.
            if !x_tail.is_empty() {
                for (s, row) in sums.iter_mut().zip(wb.chunks_exact(cols)) {
                    *s += row[head..]
                        .iter()
                        .zip(x_tail)
                        .map(|(a, c)| a * c)
                        .sum::<f32>();
                }
            }
            match b {
                Some(b) => {
                    let bb = &b[blk * ROW_BLOCK..blk * ROW_BLOCK + yb.len()];
                    for ((yo, s), bi) in yb.iter_mut().zip(sums).zip(bb) {
                        *yo = s + bi;
                    }
                }
                None => yb.copy_from_slice(&sums[..yb.len()]),
            }
        }
    }
    if relu {
        relu_in_place(y);
    }
}

/// One chunk of at most `L` rows of `C` inputs through `y = W x + b`, `w` row-major
/// `b.len() × C`.
///
/// The rows sit in the SIMD lanes: the chunk is transposed onto the stack (`xt[k][l]`, zero
/// past the last row), and a register tile of 4 outputs × `L` rows accumulates with each
/// weight broadcast once per `L` rows and vertical multiply-adds only; `C` is a constant so
/// the column loop unrolls completely. The tile goes through [`core::hint::black_box`]
/// before its transposed store into `y`: without that barrier LLVM's SLP vectoriser follows
/// the store order and packs four outputs of one row instead, which costs a broadcast per
/// row and a gather of four weights per column (~1.5× the instructions).
#[inline(always)]
fn gemm_chunk<const C: usize, const L: usize>(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
    let out = b.len();
    let (x_rows, _) = x.as_chunks::<C>();
    let n_rows = x_rows.len().min(L);
    let mut xt = [[0.0f32; L]; C];
    for (l, row) in x_rows.iter().enumerate().take(L) {
        for (col, &v) in xt.iter_mut().zip(row) {
            col[l] = v;
        }
    }
    let (w_rows, _) = w.as_chunks::<C>();
    let (w4, w_tail) = w_rows.as_chunks::<4>();
    let (b4, b_tail) = b.as_chunks::<4>();
    for (o, (wb, bb)) in w4.iter().zip(b4).enumerate() {
        let mut acc: [[f32; L]; 4] = bb.map(|bi| [bi; L]);
        for (k, xv) in xt.iter().enumerate() {
            for (a, wr) in acc.iter_mut().zip(wb) {
                scale_add(a, wr[k], xv);
            }
        }
        let tile = core::hint::black_box(acc);
        for (l, yr) in y.chunks_exact_mut(out).enumerate().take(n_rows) {
            for (i, v) in yr[4 * o..4 * o + 4].iter_mut().enumerate() {
                *v = tile[i][l];
            }
        }
    }
    // Outputs past the last multiple of four, one at a time.
    let first = out - b_tail.len();
    for (i, (wr, &bi)) in w_tail.iter().zip(b_tail).enumerate() {
        let mut acc = [bi; L];
        for (xv, &a) in xt.iter().zip(wr) {
            scale_add(&mut acc, a, xv);
        }
        for (l, yr) in y.chunks_exact_mut(out).enumerate().take(n_rows) {
            yr[first + i] = acc[l];
        }
    }
}

impl Kernels for Blocked {
    #[inline]
    fn affine(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
        gemv_rows(w, x, Some(b), y, relu);
    }

    fn affine_rows(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
        let out = b.len();
        if out == 0 || y.is_empty() {
            return;
        }
        // Only the entity width gets the GEMM (a constant width lets its loops unroll); other
        // widths, which the forward pass does not use, go row by row.
        if w.len() != out * GEMM_COLS {
            super::affine_rows_one_by_one::<Self>(w, b, x, y, relu);
            return;
        }
        for (xc, yc) in x.chunks(8 * GEMM_COLS).zip(y.chunks_mut(8 * out)) {
            if yc.len() > 4 * out {
                gemm_chunk::<GEMM_COLS, 8>(w, b, xc, yc);
            } else {
                gemm_chunk::<GEMM_COLS, 4>(w, b, xc, yc);
            }
        }
        if relu {
            relu_in_place(y);
        }
    }

    #[inline]
    fn matvec(m: &[f32], x: &[f32], y: &mut [f32]) {
        gemv_rows(m, x, None, y, false);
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
