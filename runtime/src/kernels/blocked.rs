//! Matrix products in plain safe Rust, no dependency, shaped so that LLVM emits vertical
//! SIMD (SSE2 on any x86-64, NEON on aarch64) from portable code: the default backend.
//!
//! - `W x` (row-major `W`, one dot product per output) runs **four rows at a time**, each
//!   with eight accumulator lanes, so one load of `x` feeds four rows and the adds of the
//!   eight chains do not wait on each other. The horizontal sums, which dominate short rows
//!   when done one row at a time, are then one 4×4 transpose-and-add per four outputs.
//! - `Mᵀ x` is four fused axpys per pass over `y` (already vertical).
//! - Several rows through one affine layer (the entity embedding: rows = entities, an
//!   `n × 10` by `10 × d` product) is a small GEMM in column-broadcast form: for each slab of
//!   32 outputs (16 for narrow layers) the slab's weights are transposed onto the stack by
//!   4×4 shuffles, then every row accumulates `Σ_k x[k] · Wᵀ[k]` into the slab's output
//!   lanes: one broadcast per input value, vertical multiply-adds only. The transpose is per
//!   call and on the stack; the file's row-major layout is read as it is.
//! - Bare-metal targets (`target_os = "none"`, no SIMD unit) run the same sums one row at a
//!   time, bit-identical to the four-row and GEMM forms (tested).
//!
//! No intrinsics, no `unsafe`, no target features beyond the baseline: array-typed chunks
//! (`chunks_exact` viewed as arrays) give LLVM fixed trip counts, so the inner loops unroll
//! fully and bounds checks disappear. Results differ from plain loops only by float
//! reassociation.

use super::{relu_in_place, Kernels};

/// Accumulator lanes per row in `W x` (two SSE2 registers).
const LANES: usize = 8;
/// Two accumulator chunks, the step of the four-row loop.
const PAIR: usize = 2 * LANES;
/// Input width of the rows `affine_rows` runs as a GEMM: the entity features.
const GEMM_COLS: usize = crate::featurize::D_ENT;

/// Plain-Rust backend; see the module docs.
#[derive(Clone, Copy, Debug, Default)]
pub struct Blocked;

/// `acc[k] += a[k] * x[k]` for the listed lanes, written out: a loop over the lanes is not
/// unrolled at `opt-level = "s"` (the firmware's), which then keeps the accumulators in
/// memory and costs a load and a store per multiply-add on a Cortex-M7.
macro_rules! mul_add_lanes {
    ($acc:ident, $a:ident, $x:ident; $($k:literal)*) => {
        $( $acc[$k] += $a[$k] * $x[$k]; )*
    };
}

/// `acc += a ⊙ x` over eight lanes. One call per accumulator so that LLVM's SLP vectoriser
/// packs the lanes of one accumulator (vertical adds) rather than the same lane of several
/// accumulators (which needs shuffles on every step).
#[inline(always)]
fn mul_add(acc: &mut [f32; LANES], a: &[f32; LANES], x: &[f32; LANES]) {
    mul_add_lanes!(acc, a, x; 0 1 2 3 4 5 6 7);
}

/// [`mul_add`] over four lanes.
#[inline(always)]
fn mul_add4(acc: &mut [f32; 4], a: &[f32; 4], x: &[f32; 4]) {
    mul_add_lanes!(acc, a, x; 0 1 2 3);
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

/// The two eight-value halves of a sixteen-value chunk.
#[inline(always)]
fn halves(v: &[f32; PAIR]) -> (&[f32; LANES], &[f32; LANES]) {
    (
        v.first_chunk::<LANES>().unwrap_or(&[0.0; LANES]),
        v.last_chunk::<LANES>().unwrap_or(&[0.0; LANES]),
    )
}

/// `[a[0] + a[4], .., a[3] + a[7]]`: eight lanes to four.
#[inline(always)]
fn fold(a: [f32; LANES]) -> [f32; 4] {
    [a[0] + a[4], a[1] + a[5], a[2] + a[6], a[3] + a[7]]
}

/// The whole `N`-value chunks of `s` as arrays (`<[f32]>::as_chunks`, which needs Rust 1.88,
/// above the workspace's MSRV). The conversion cannot fail on `chunks_exact`, so the fallback
/// is dead code the optimiser removes; the chunks left over are [`after_chunks`].
#[inline(always)]
fn chunks<const N: usize>(s: &[f32]) -> impl Iterator<Item = &[f32; N]> + Clone {
    s.chunks_exact(N)
        .map(|c| <&[f32; N]>::try_from(c).unwrap_or(&[0.0; N]))
}

/// What [`chunks`] leaves over: the last `s.len() % N` values.
#[inline(always)]
fn after_chunks<const N: usize>(s: &[f32]) -> &[f32] {
    &s[s.len() - s.len() % N..]
}

/// Lane sums of one row: `W[r] · x` left in four lanes (eight-lane chunks, then at most
/// one four-lane chunk; the last `cols % 4` columns are not included).
#[inline(always)]
fn row_lanes<'x>(
    row: &[f32],
    x8: impl Iterator<Item = &'x [f32; LANES]>,
    x4: Option<&[f32; 4]>,
) -> [f32; 4] {
    let mut acc = [0.0f32; LANES];
    // Two iterators stepped by hand, not `zip`: at the firmware's `opt-level = "s"` the
    // zip's constructor stays an out-of-line call per row.
    let mut w8 = chunks::<LANES>(row);
    for xv in x8 {
        let Some(a) = w8.next() else { break };
        mul_add(&mut acc, a, xv);
    }
    let mut sums = fold(acc);
    if let (Some(xv), Some(a)) = (x4, chunks::<4>(after_chunks::<LANES>(row)).next()) {
        mul_add4(&mut sums, a, xv);
    }
    sums
}

/// `y[r] = W[r] · x (+ b[r])`, then relu if asked; `W` row-major `y.len() × x.len()`.
///
/// Four rows at a time share each load of `x`, each with eight accumulator lanes; their
/// lane sums go through [`core::hint::black_box`] (a store to the stack) before one 4×4
/// transpose-and-add gives the four outputs. Without that barrier LLVM's SLP vectoriser
/// packs the same lane of the four rows into one register, with shuffles on every step.
///
/// Inputs of 16, 32, 64 and 128 values (the reference widths) get their own copies of the
/// loop with the width a constant, so LLVM unrolls the column loop (and for the student's
/// widths keeps `x` in registers).
///
/// Bare-metal targets (`target_os = "none"`: microcontrollers, where flash is scarce and
/// there are no vector registers to keep `x` in) get the one general copy. The copies differ
/// only in what the compiler knows about the width, not in the order of the arithmetic, so
/// every target computes bit-identical results.
#[inline(always)]
fn gemv_rows(w: &[f32], x: &[f32], b: Option<&[f32]>, y: &mut [f32], relu: bool) {
    #[cfg(not(target_os = "none"))]
    {
        if let Ok(x16) = <&[f32; 16]>::try_from(x) {
            return gemv_body::<true>(w, x16, b, y, relu);
        } else if let Ok(x32) = <&[f32; 32]>::try_from(x) {
            return gemv_body::<true>(w, x32, b, y, relu);
        } else if let Ok(x64) = <&[f32; 64]>::try_from(x) {
            return gemv_body::<true>(w, x64, b, y, relu);
        } else if let Ok(x128) = <&[f32; 128]>::try_from(x) {
            return gemv_body::<true>(w, x128, b, y, relu);
        }
    }
    gemv_body::<{ !cfg!(target_os = "none") }>(w, x, b, y, relu)
}

/// [`gemv_rows`] for any width; four rows at a time when `QUADS`, else one at a time.
///
/// A row's result is the same either way, bit for bit (tested): its eight lanes, their fold
/// to four, the `(l0 + l2) + (l1 + l3)` sum and the tail and bias additions happen in the
/// same order. Bare-metal targets run rows one at a time: on a scalar FPU four rows of eight
/// accumulators would not fit the 32 registers and spill on every step.
#[inline(always)]
fn gemv_body<const QUADS: bool>(
    w: &[f32],
    x: &[f32],
    b: Option<&[f32]>,
    y: &mut [f32],
    relu: bool,
) {
    let cols = x.len();
    if cols == 0 {
        match b {
            Some(b) => y.copy_from_slice(b),
            None => y.fill(0.0),
        }
        if relu {
            relu_in_place(y);
        }
    } else {
        let x8 = chunks::<LANES>(x);
        let x16 = chunks::<PAIR>(x);
        let x8_odd = chunks::<LANES>(after_chunks::<PAIR>(x)).next();
        let x_rest = after_chunks::<LANES>(x);
        // After the eight-lane chunks: at most one four-lane chunk, then up to three columns.
        let x4 = chunks::<4>(x_rest).next();
        let x_tail = after_chunks::<4>(x_rest);
        let head = cols - x_tail.len();
        let tail = |row: &[f32]| -> f32 {
            row[head..]
                .iter()
                .zip(x_tail)
                .map(|(a, c)| a * c)
                .sum::<f32>()
        };
        let quad_rows = if QUADS { y.len() / 4 * 4 } else { 0 };
        let (y_quads, y_rest) = y.split_at_mut(quad_rows);
        let (w_quads, w_rest) = w.split_at(quad_rows * cols);
        // Written under `if QUADS` (not only by `quad_rows` being 0) so that the one-row
        // copy for bare metal provably holds none of the four-row code (flash).
        if QUADS {
            for (q, (quad, yq)) in w_quads
                .chunks_exact(4 * cols)
                .zip(y_quads.chunks_exact_mut(4))
                .enumerate()
            {
                let (r0, rest) = quad.split_at(cols);
                let (r1, rest) = rest.split_at(cols);
                let (r2, r3) = rest.split_at(cols);
                // +0.0, not −0.0 (the additive identity, which lets LLVM drop the first
                // additions here): the one-row copy must start the same way to give the same
                // bits, and on the Cortex-M7 (`opt-level = "s"`) −0.0 costs 11 % more
                // instructions per decision (QEMU, 44.0k → 48.7k mean).
                let mut acc = [[0.0f32; LANES]; 4];
                // Two eight-lane chunks per step (a 128-value row is otherwise a 16-trip loop
                // whose counter and branch are a tenth of its instructions), then the odd chunk
                // if any: each row still takes its chunks in column order.
                let rows = chunks::<PAIR>(r0)
                    .zip(chunks::<PAIR>(r1))
                    .zip(chunks::<PAIR>(r2))
                    .zip(chunks::<PAIR>(r3));
                for (xv, (((a, bw), c), d)) in x16.clone().zip(rows) {
                    let (xl, xh) = halves(xv);
                    let [a, bw, c, d] = [a, bw, c, d].map(halves);
                    mul_add(&mut acc[0], a.0, xl);
                    mul_add(&mut acc[1], bw.0, xl);
                    mul_add(&mut acc[2], c.0, xl);
                    mul_add(&mut acc[3], d.0, xl);
                    mul_add(&mut acc[0], a.1, xh);
                    mul_add(&mut acc[1], bw.1, xh);
                    mul_add(&mut acc[2], c.1, xh);
                    mul_add(&mut acc[3], d.1, xh);
                }
                if let Some(xv) = x8_odd {
                    let at = cols / PAIR * PAIR;
                    let rows = [r0, r1, r2, r3].map(|r| chunks::<LANES>(&r[at..]).next());
                    for (acc_r, row) in acc.iter_mut().zip(rows) {
                        if let Some(a) = row {
                            mul_add(acc_r, a, xv);
                        }
                    }
                }
                let mut lanes = acc.map(fold);
                if let Some(xv) = x4 {
                    for (l, r) in lanes.iter_mut().zip([r0, r1, r2, r3]) {
                        if let Some(a) = chunks::<4>(&r[cols - x_rest.len()..]).next() {
                            mul_add4(l, a, xv);
                        }
                    }
                }
                let mut sums = row_sums4(core::hint::black_box(lanes));
                if !x_tail.is_empty() {
                    for (s, r) in sums.iter_mut().zip([r0, r1, r2, r3]) {
                        *s += tail(r);
                    }
                }
                if let Some(bq) = b.and_then(|b| b.get(4 * q..4 * q + 4)) {
                    for (s, bi) in sums.iter_mut().zip(bq) {
                        *s += bi;
                    }
                }
                // relu on the four outputs while they are in a register, not in a second pass.
                if relu {
                    relu_in_place(&mut sums);
                }
                yq.copy_from_slice(&sums);
            }
        }
        let b_rest = b.map(|b| &b[quad_rows..]);
        for (r, (yo, row)) in y_rest.iter_mut().zip(w_rest.chunks_exact(cols)).enumerate() {
            let l = row_lanes(row, x8.clone(), x4);
            let mut s = (l[0] + l[2]) + (l[1] + l[3]);
            if !x_tail.is_empty() {
                s += tail(row);
            }
            if let Some(bi) = b_rest.and_then(|b| b.get(r)) {
                s += bi;
            }
            *yo = s;
        }
        if relu {
            relu_in_place(y_rest);
        }
    }
}

/// `S` outputs' weights, transposed: `[k][o]`. Aligned so its rows load as whole vectors.
#[repr(align(16))]
struct Slab<const S: usize>([[f32; S]; GEMM_COLS]);

/// `y = X Wᵀ + b` for rows of `GEMM_COLS` inputs; `w` row-major `b.len() × GEMM_COLS`, `x` and
/// `y` row-major; relu on the results when `relu`.
///
/// Column-broadcast (axpy) form: for each slab of outputs (32, or 16 for narrow layers) the
/// weights are transposed onto the stack once (4×4 shuffles, [`transpose4x`]), then every row accumulates
/// `Σ_k x[k] · Wᵀ[k]` into the slab's output lanes (8 or 4 registers): one broadcast per
/// input value and vertical multiply-adds only; no horizontal sums, no padding of the row
/// count.
#[cfg_attr(target_os = "none", allow(dead_code))]
#[inline(always)]
fn gemm(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
    if b.len() > 16 {
        gemm_slabs::<32>(w, b, x, y, relu);
    } else {
        gemm_slabs::<16>(w, b, x, y, relu);
    }
}

/// Four weight rows of `GEMM_COLS` values (`quad`, row-major) as
/// `GEMM_COLS` columns of four: 4×4 transposes (unpack-low/high pairs), the last two columns
/// gathered.
#[inline(always)]
fn transpose4x(quad: &[f32]) -> [[f32; 4]; GEMM_COLS] {
    let row = |r: usize| -> [f32; GEMM_COLS] {
        quad.get(r * GEMM_COLS..(r + 1) * GEMM_COLS)
            .and_then(|v| <[f32; GEMM_COLS]>::try_from(v).ok())
            .unwrap_or([0.0; GEMM_COLS])
    };
    let (a, b, c, d) = (row(0), row(1), row(2), row(3));
    let mut out = [[0.0f32; 4]; GEMM_COLS];
    for k0 in [0, 4] {
        let lo_ab = [a[k0], b[k0], a[k0 + 1], b[k0 + 1]];
        let lo_cd = [c[k0], d[k0], c[k0 + 1], d[k0 + 1]];
        let hi_ab = [a[k0 + 2], b[k0 + 2], a[k0 + 3], b[k0 + 3]];
        let hi_cd = [c[k0 + 2], d[k0 + 2], c[k0 + 3], d[k0 + 3]];
        out[k0] = [lo_ab[0], lo_ab[1], lo_cd[0], lo_cd[1]];
        out[k0 + 1] = [lo_ab[2], lo_ab[3], lo_cd[2], lo_cd[3]];
        out[k0 + 2] = [hi_ab[0], hi_ab[1], hi_cd[0], hi_cd[1]];
        out[k0 + 3] = [hi_ab[2], hi_ab[3], hi_cd[2], hi_cd[3]];
    }
    out[8] = [a[8], b[8], c[8], d[8]];
    out[9] = [a[9], b[9], c[9], d[9]];
    out
}

/// [`gemm`] with slabs of `S` outputs, relu on the accumulators before they are stored when
/// `relu` (the same values as a pass over `y` afterwards).
#[inline(always)]
fn gemm_slabs<const S: usize>(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
    let out = b.len();
    // One slab for every pass (filled in place, never moved: a move is a copy of all of it).
    let mut slab = Slab([[0.0; S]; GEMM_COLS]);
    for (s, (ws, bs)) in w.chunks(S * GEMM_COLS).zip(b.chunks(S)).enumerate() {
        let (o0, width) = (s * S, bs.len());
        // A full bias chunk is a fixed-size copy (a partial one would be a `memcpy` call).
        let mut bias = [0.0f32; S];
        match <&[f32; S]>::try_from(bs) {
            Ok(full) => bias = *full,
            Err(_) => bias[..width].copy_from_slice(bs),
        }
        // A full slab is gathered straight into place; a partial one is zeroed first, so its
        // outputs past the end are zero (and never stored).
        if ws.len() == S * GEMM_COLS {
            for (g, quad) in ws.chunks_exact(4 * GEMM_COLS).enumerate() {
                let block = transpose4x(quad);
                for (col, t) in slab.0.iter_mut().zip(&block) {
                    if let Some(dst) = col.get_mut(4 * g..4 * g + 4) {
                        dst.copy_from_slice(t);
                    }
                }
            }
        } else {
            slab = Slab([[0.0; S]; GEMM_COLS]);
            for (o, wr) in chunks::<GEMM_COLS>(ws).enumerate() {
                for (col, &v) in slab.0.iter_mut().zip(wr) {
                    col[o] = v;
                }
            }
        }
        for (xr, y_row) in chunks::<GEMM_COLS>(x).zip(y.chunks_exact_mut(out)) {
            let mut acc = bias;
            for (&xk, wk) in xr.iter().zip(&slab.0) {
                scale_add(&mut acc, xk, wk);
            }
            if relu {
                relu_in_place(&mut acc);
            }
            // A full slab is a fixed-size copy (vector stores, not a `memcpy` call).
            match y_row.get_mut(o0..o0 + S) {
                Some(dst) if width == S => dst.copy_from_slice(&acc),
                _ => {
                    for (d, a) in y_row[o0..o0 + width].iter_mut().zip(&acc) {
                        *d = *a;
                    }
                }
            }
        }
    }
}

/// [`gemm`] in plain scalar loops: each output is `b[o] + x[0] w[o][0] + x[1] w[o][1] + ..`
/// summed in column order, exactly the order of every lane of [`gemm`], so the two agree bit
/// for bit (tested). Used where code size matters more than SIMD: bare-metal targets, whose
/// flash the unrolled slab kernel would fill (~7 KiB on a Cortex-M7) for no gain.
#[cfg_attr(not(any(test, target_os = "none")), allow(dead_code))]
fn gemm_plain(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
    let out = b.len();
    for (xr, yr) in x.chunks_exact(GEMM_COLS).zip(y.chunks_exact_mut(out)) {
        for ((yo, wr), &bo) in yr.iter_mut().zip(w.chunks_exact(GEMM_COLS)).zip(b) {
            let mut acc = bo;
            for (&wk, &xk) in wr.iter().zip(xr) {
                acc += xk * wk;
            }
            *yo = acc;
        }
    }
}

impl Kernels for Blocked {
    #[cfg_attr(not(target_os = "none"), inline(always))]
    #[cfg_attr(target_os = "none", inline)]
    fn affine(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32], relu: bool) {
        gemv_rows(w, x, Some(b), y, relu);
    }

    #[cfg_attr(not(target_os = "none"), inline(always))]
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
        #[cfg(not(target_os = "none"))]
        gemm(w, b, x, y, relu);
        #[cfg(target_os = "none")]
        {
            gemm_plain(w, b, x, y);
            if relu {
                relu_in_place(y);
            }
        }
    }

    #[cfg_attr(not(target_os = "none"), inline(always))]
    #[cfg_attr(target_os = "none", inline)]
    fn matvec(m: &[f32], x: &[f32], y: &mut [f32]) {
        gemv_rows(m, x, None, y, false);
    }

    #[cfg_attr(not(target_os = "none"), inline(always))]
    #[cfg_attr(target_os = "none", inline)]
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A seeded xorshift stream of floats uniform in [−2, 2).
    fn uniform(seed: u64) -> impl FnMut() -> f32 {
        let mut state = seed | 1;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32 * 4.0 - 2.0
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Rows one at a time (bare metal) and four at a time (the rest; two chunks per step, relu
        /// on the stored quads) agree bit for bit.
        #[test]
        fn gemv_rows_one_or_four_at_a_time_are_bit_identical(
            rows in 0usize..40,
            cols in 0usize..70,
            bias in any::<bool>(),
            relu in any::<bool>(),
            seed in any::<u64>(),
        ) {
            let mut next = uniform(seed);
            let w: std::vec::Vec<f32> = (0..rows * cols).map(|_| next()).collect();
            let x: std::vec::Vec<f32> = (0..cols).map(|_| next()).collect();
            let b: std::vec::Vec<f32> = (0..rows).map(|_| next()).collect();
            let b = bias.then_some(&b[..]);
            let (mut quads, mut ones) = (std::vec![0.0; rows], std::vec![1.0; rows]);
            gemv_body::<true>(&w, &x, b, &mut quads, relu);
            gemv_body::<false>(&w, &x, b, &mut ones, relu);
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<std::vec::Vec<_>>();
            prop_assert_eq!(bits(&quads), bits(&ones));
        }

        /// The bare-metal entity GEMM and the SIMD one sum in the same order: bit-identical (the
        /// SIMD one's fused relu too).
        #[test]
        fn plain_gemm_is_bit_identical(
            out in 1usize..70,
            rows in 0usize..17,
            relu in any::<bool>(),
            seed in any::<u64>(),
        ) {
            let mut next = uniform(seed);
            let w: std::vec::Vec<f32> = (0..out * GEMM_COLS).map(|_| next()).collect();
            let b: std::vec::Vec<f32> = (0..out).map(|_| next()).collect();
            let x: std::vec::Vec<f32> = (0..rows * GEMM_COLS).map(|_| next()).collect();
            let (mut fast, mut plain) = (std::vec![0.0; rows * out], std::vec![1.0; rows * out]);
            gemm(&w, &b, &x, &mut fast, relu);
            gemm_plain(&w, &b, &x, &mut plain);
            if relu {
                relu_in_place(&mut plain);
            }
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<std::vec::Vec<_>>();
            prop_assert_eq!(bits(&fast), bits(&plain));
        }
    }
}
