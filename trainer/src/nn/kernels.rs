//! Row-major strided matrix views over `f32` slices and the few kernels the layers share.
//!
//! Every parameter and activation is a row-major `Vec<f32>`; a [`View`] / [`ViewMut`] names a
//! (rows, cols) block of one with a row stride, so a layer can read or write a column block
//! (one attention head, one half of `z = [e_0 ; c]`) without copying. GEMMs go to faer
//! (`Par::Seq`: the trainer runs one update per core).

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// Parallelism of every GEMM in the layers.
const PAR: Par = Par::Seq;

/// A read-only row-major (rows, cols) block with row stride `stride` (≥ cols).
#[derive(Clone, Copy, Debug)]
pub struct View<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    stride: usize,
}

/// A mutable row-major (rows, cols) block with row stride `stride` (≥ cols).
#[derive(Debug)]
pub struct ViewMut<'a> {
    data: &'a mut [f32],
    rows: usize,
    cols: usize,
    stride: usize,
}

fn check_len(len: usize, rows: usize, cols: usize, stride: usize) {
    assert!(
        cols <= stride || rows <= 1,
        "row stride {stride} < cols {cols}"
    );
    if rows > 0 && cols > 0 {
        assert!(
            (rows - 1) * stride + cols <= len,
            "view ({rows}, {cols}) stride {stride} does not fit in {len} values"
        );
    }
}

impl<'a> View<'a> {
    /// A dense (rows, cols) view: stride = cols.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self::strided(data, rows, cols, cols)
    }

    /// A (rows, cols) view whose rows start `stride` values apart.
    pub fn strided(data: &'a [f32], rows: usize, cols: usize, stride: usize) -> Self {
        check_len(data.len(), rows, cols, stride);
        View {
            data,
            rows,
            cols,
            stride,
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Row `i` as a slice of `cols` values.
    #[inline]
    pub fn row(&self, i: usize) -> &'a [f32] {
        &self.data[i * self.stride..i * self.stride + self.cols]
    }

    /// Columns `c0 .. c0 + n` of every row.
    pub fn cols_range(&self, c0: usize, n: usize) -> View<'a> {
        assert!(c0 + n <= self.cols);
        let data = if self.rows == 0 || n == 0 {
            &self.data[..0]
        } else {
            &self.data[c0..]
        };
        View {
            data,
            rows: self.rows,
            cols: n,
            stride: self.stride,
        }
    }

    /// Rows `r0 .. r0 + n`.
    pub fn rows_range(&self, r0: usize, n: usize) -> View<'a> {
        assert!(r0 + n <= self.rows);
        let data = if n == 0 {
            &self.data[..0]
        } else {
            &self.data[r0 * self.stride..]
        };
        View {
            data,
            rows: n,
            cols: self.cols,
            stride: self.stride,
        }
    }

    /// The faer view of the block.
    pub fn mat(&self) -> MatRef<'a, f32> {
        MatRef::from_row_major_slice_with_stride(self.data, self.rows, self.cols, self.stride)
    }
}

impl<'a> ViewMut<'a> {
    /// A dense (rows, cols) view: stride = cols.
    pub fn new(data: &'a mut [f32], rows: usize, cols: usize) -> Self {
        Self::strided(data, rows, cols, cols)
    }

    /// A (rows, cols) view whose rows start `stride` values apart.
    pub fn strided(data: &'a mut [f32], rows: usize, cols: usize, stride: usize) -> Self {
        check_len(data.len(), rows, cols, stride);
        ViewMut {
            data,
            rows,
            cols,
            stride,
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Row `i` as a mutable slice of `cols` values.
    #[inline]
    pub fn row_mut(&mut self, i: usize) -> &mut [f32] {
        &mut self.data[i * self.stride..i * self.stride + self.cols]
    }

    /// Columns `c0 .. c0 + n` of every row (reborrow first with [`ViewMut::rb`] to keep `self`).
    pub fn into_cols(self, c0: usize, n: usize) -> ViewMut<'a> {
        assert!(c0 + n <= self.cols);
        let data = if self.rows == 0 || n == 0 {
            &mut self.data[..0]
        } else {
            &mut self.data[c0..]
        };
        ViewMut {
            data,
            rows: self.rows,
            cols: n,
            stride: self.stride,
        }
    }

    /// A read-only reborrow.
    pub fn as_view(&self) -> View<'_> {
        View {
            data: self.data,
            rows: self.rows,
            cols: self.cols,
            stride: self.stride,
        }
    }

    /// A mutable reborrow.
    pub fn rb(&mut self) -> ViewMut<'_> {
        ViewMut {
            data: self.data,
            rows: self.rows,
            cols: self.cols,
            stride: self.stride,
        }
    }

    /// The faer view of the block.
    pub fn mat(&mut self) -> MatMut<'_, f32> {
        // Not `from_row_major_slice_with_stride_mut`: in faer 0.24.4 it builds a column-major
        // view (row stride 1, column stride `row_stride`). The transposed column-major view
        // is the row-major block we mean.
        MatMut::from_column_major_slice_with_stride_mut(
            self.data,
            self.cols,
            self.rows,
            self.stride,
        )
        .transpose_mut()
    }

    /// Sets every row to `row` (a bias broadcast).
    pub fn fill_rows(&mut self, row: &[f32]) {
        assert_eq!(row.len(), self.cols);
        for i in 0..self.rows {
            self.row_mut(i).copy_from_slice(row);
        }
    }
}

fn accum(add: bool) -> Accum {
    if add {
        Accum::Add
    } else {
        Accum::Replace
    }
}

/// `dst (+)= a · bᵀ`, a: (m, k), b: (n, k), dst: (m, n). `add` accumulates instead of replacing.
pub fn gemm_abt(mut dst: ViewMut<'_>, add: bool, a: View<'_>, b: View<'_>) {
    assert_eq!(
        (a.rows, b.rows, a.cols),
        (dst.rows, dst.cols, b.cols),
        "gemm_abt shapes"
    );
    matmul(
        dst.mat(),
        accum(add),
        a.mat(),
        b.mat().transpose(),
        1.0f32,
        PAR,
    );
}

/// `dst (+)= a · b`, a: (m, k), b: (k, n), dst: (m, n).
pub fn gemm_ab(mut dst: ViewMut<'_>, add: bool, a: View<'_>, b: View<'_>) {
    assert_eq!(
        (a.rows, b.cols, a.cols),
        (dst.rows, dst.cols, b.rows),
        "gemm_ab shapes"
    );
    matmul(dst.mat(), accum(add), a.mat(), b.mat(), 1.0f32, PAR);
}

/// `dst (+)= aᵀ · b`, a: (k, m), b: (k, n), dst: (m, n).
pub fn gemm_atb(mut dst: ViewMut<'_>, add: bool, a: View<'_>, b: View<'_>) {
    assert_eq!(
        (a.cols, b.cols, a.rows),
        (dst.rows, dst.cols, b.rows),
        "gemm_atb shapes"
    );
    matmul(
        dst.mat(),
        accum(add),
        a.mat().transpose(),
        b.mat(),
        1.0f32,
        PAR,
    );
}

/// `acc[c] += Σ_i v.row(i)[c]` (a bias gradient).
pub fn add_col_sums(acc: &mut [f32], v: View<'_>) {
    assert_eq!(acc.len(), v.cols);
    for i in 0..v.rows {
        axpy(acc, 1.0, v.row(i));
    }
}

/// `Σ_l v[l]` as the halving tree a vector register reduces in (high half onto low half,
/// twice, then the last pair), so it compiles to three adds, not lane shuffles in the loop.
#[inline(always)]
fn reduce_lanes(v: &[f32; 8]) -> f32 {
    let h4 = [v[0] + v[4], v[1] + v[5], v[2] + v[6], v[3] + v[7]];
    let h2 = [h4[0] + h4[2], h4[1] + h4[3]];
    h2[0] + h2[1]
}

/// Dot product with eight independent accumulators, so it vectorises without fast-math.
#[inline(always)]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    let mut acc = [0.0f32; 8];
    let (a8, a_rest) = a.split_at(a.len() - a.len() % 8);
    let (b8, b_rest) = b.split_at(a8.len());
    for (x, y) in a8.chunks_exact(8).zip(b8.chunks_exact(8)) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    // The barrier keeps the SLP vectoriser from splitting the accumulator into lane pairs.
    let mut s = reduce_lanes(&core::hint::black_box(acc));
    for (x, y) in a_rest.iter().zip(b_rest) {
        s += x * y;
    }
    s
}

/// Runs `op` compiled for the widest instruction set the CPU offers (AVX2 + FMA through
/// pulp's runtime dispatch, the SSE2 baseline otherwise). Only code inlined into the op's
/// `#[inline(always)]` body gets the wider vectors, so the helpers it calls are
/// `#[inline(always)]` too. Every reduction here fixes its own summation order and the
/// compiler may not reorder float arithmetic, so all paths give the same bits.
#[inline(always)]
pub fn dispatch<Op: pulp::WithSimd>(op: Op) -> Op::Output {
    pulp::Arch::new().dispatch(op)
}

/// `out[h] = x · rows[h]` for the `out.len()` rows of `rows` (each `x.len()` long), each
/// bit-identical to [`dot`]. Four rows at a time share each load of `x`; their lane sums
/// pass through [`core::hint::black_box`] before the reduction, because without that barrier
/// LLVM's SLP vectoriser packs the same lane of the four rows into one register and the loop
/// turns into shuffles (the runtime's blocked GEMV met the same problem).
#[inline(always)]
pub fn dots(x: &[f32], rows: &[f32], out: &mut [f32]) {
    let d = x.len();
    assert_eq!(rows.len(), out.len() * d, "dots shapes");
    let n8 = d - d % 8;
    let mut h = 0;
    while h + 4 <= out.len() {
        let r = &rows[h * d..(h + 4) * d];
        let mut acc = [[0.0f32; 8]; 4];
        for i in (0..n8).step_by(8) {
            let xs = lanes(&x[i..i + 8]);
            for (q, acc) in acc.iter_mut().enumerate() {
                let rq = lanes(&r[q * d + i..q * d + i + 8]);
                for l in 0..8 {
                    acc[l] += xs[l] * rq[l];
                }
            }
        }
        let acc = core::hint::black_box(acc);
        for (q, acc) in acc.iter().enumerate() {
            let mut s = reduce_lanes(acc);
            for (a, b) in x[n8..].iter().zip(&r[q * d + n8..(q + 1) * d]) {
                s += a * b;
            }
            out[h + q] = s;
        }
        h += 4;
    }
    for (q, o) in out.iter_mut().enumerate().skip(h) {
        *o = dot(x, &rows[q * d..(q + 1) * d]);
    }
}

/// An 8-value block of a slice (panics unless `v` has exactly 8 values).
#[inline(always)]
pub fn lanes(v: &[f32]) -> &[f32; 8] {
    v.try_into().expect("an 8-value block")
}

/// `out (+)= Σ_j w[j] · rows[j]` over the rows with `keep[j]`, summed over j in order
/// (starting from `out` when `add`, from zero otherwise); `rows`: (w.len(), out.len()).
/// 64-value blocks give eight independent vector accumulators, so the sum over j is not one
/// long chain of dependent adds.
#[inline(always)]
pub fn combine_rows(out: &mut [f32], add: bool, w: &[f32], rows: &[f32], keep: &[bool]) {
    let d = out.len();
    assert_eq!(
        (rows.len(), keep.len()),
        (w.len() * d, w.len()),
        "combine_rows shapes"
    );
    let mut c = 0;
    while c + 64 <= d {
        let mut acc = [0.0f32; 64];
        if add {
            acc.copy_from_slice(&out[c..c + 64]);
        }
        for (j, (&wj, &kj)) in w.iter().zip(keep).enumerate() {
            if kj {
                let r: &[f32; 64] = rows[j * d + c..j * d + c + 64]
                    .try_into()
                    .expect("64 values");
                for l in 0..64 {
                    acc[l] += wj * r[l];
                }
            }
        }
        out[c..c + 64].copy_from_slice(&acc);
        c += 64;
    }
    while c + 8 <= d {
        let mut acc = [0.0f32; 8];
        if add {
            acc = *lanes(&out[c..c + 8]);
        }
        for (j, (&wj, &kj)) in w.iter().zip(keep).enumerate() {
            if kj {
                let r = lanes(&rows[j * d + c..j * d + c + 8]);
                for l in 0..8 {
                    acc[l] += wj * r[l];
                }
            }
        }
        out[c..c + 8].copy_from_slice(&acc);
        c += 8;
    }
    for (i, o) in out.iter_mut().enumerate().skip(c) {
        let mut acc = if add { *o } else { 0.0 };
        for (j, (&wj, &kj)) in w.iter().zip(keep).enumerate() {
            if kj {
                acc += wj * rows[j * d + i];
            }
        }
        *o = acc;
    }
}

/// `out[c] (+)= Σ_i (a[i] · xs[i][c] + b[i] · ys[i][c])`, summed over i in order (starting
/// from `out` when `add`, from zero otherwise: the bits of zeroing `out` first);
/// `xs`, `ys`: (a.len(), out.len()). Blocked like [`combine_rows`].
#[inline(always)]
pub fn pair_combination(out: &mut [f32], add: bool, a: &[f32], xs: &[f32], b: &[f32], ys: &[f32]) {
    if !add {
        out.fill(0.0);
    }
    let d = out.len();
    let n = a.len();
    assert_eq!(
        (b.len(), xs.len(), ys.len()),
        (n, n * d, n * d),
        "pair shapes"
    );
    let mut c = 0;
    while c + 64 <= d {
        let mut acc: [f32; 64] = out[c..c + 64].try_into().expect("64 values");
        for i in 0..n {
            let x: &[f32; 64] = xs[i * d + c..i * d + c + 64].try_into().expect("64 values");
            let y: &[f32; 64] = ys[i * d + c..i * d + c + 64].try_into().expect("64 values");
            for l in 0..64 {
                acc[l] += a[i] * x[l] + b[i] * y[l];
            }
        }
        out[c..c + 64].copy_from_slice(&acc);
        c += 64;
    }
    while c + 8 <= d {
        let mut acc = *lanes(&out[c..c + 8]);
        for i in 0..n {
            let (x, y) = (
                lanes(&xs[i * d + c..i * d + c + 8]),
                lanes(&ys[i * d + c..i * d + c + 8]),
            );
            for l in 0..8 {
                acc[l] += a[i] * x[l] + b[i] * y[l];
            }
        }
        out[c..c + 8].copy_from_slice(&acc);
        c += 8;
    }
    for (k, o) in out.iter_mut().enumerate().skip(c) {
        for i in 0..n {
            *o += a[i] * xs[i * d + k] + b[i] * ys[i * d + k];
        }
    }
}

/// `y += alpha · x`.
#[inline(always)]
pub fn axpy(y: &mut [f32], alpha: f32, x: &[f32]) {
    assert_eq!(y.len(), x.len());
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `eˣ` for `x ≤ 88`, relative error below 2e-7 (Cephes `expf` polynomial after
/// `x = n ln 2 + r`). Plain arithmetic, so loops over it vectorise; the libm call it replaces
/// dominated the attention softmax.
#[inline(always)]
pub fn exp_fast(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // 1.5 · 2²³: adding and subtracting it rounds to the nearest integer without a libm call.
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let n = (x * LOG2E + ROUND) - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = ((((1.987_569_1e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 1.666_666_5e-1)
        * r
        + 0.5;
    let e = p * r * r + r + 1.0;
    // 2ⁿ from the bits of `x·log2e + ROUND` (exponent 2²³, mantissa 2²² + n), in wrapping
    // integer arithmetic: the saturating `n as i32` it replaces kept the loop scalar.
    let biased = (x * LOG2E + ROUND)
        .to_bits()
        .wrapping_sub(0x4B40_0000)
        .wrapping_add(127);
    e * f32::from_bits(biased << 23)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_fast_matches_std_exp() {
        let mut worst = 0.0f64;
        for i in 0..=20_000 {
            let x = -87.0 + (i as f32) * (87.0 + 88.0) / 20_000.0;
            let want = f64::from(x).exp();
            let rel = ((f64::from(exp_fast(x)) - want) / want).abs();
            worst = worst.max(rel);
        }
        assert!(worst < 3e-7, "worst relative error {worst:e}");
    }

    #[test]
    fn gemms_match_naive_loops_on_strided_blocks() {
        // a: (2, 3) inside a stride-4 buffer, b: (3, 2) dense.
        let a_buf = [1.0, 2.0, 3.0, 99.0, 4.0, 5.0, 6.0, 99.0];
        let a = View::strided(&a_buf, 2, 3, 4);
        let b_buf = [1.0, -1.0, 0.5, 2.0, -2.0, 0.0];
        let b = View::new(&b_buf, 3, 2);
        let mut out = [0.0f32; 4];
        gemm_ab(ViewMut::new(&mut out, 2, 2), false, a, b);
        // row 0: [1 + 1 - 6, -1 + 4 + 0] ; row 1: [4 + 2.5 - 12, -4 + 10]
        assert_eq!(out, [-4.0, 3.0, -5.5, 6.0]);
        let bt_buf = [1.0, 0.5, -2.0, -1.0, 2.0, 0.0];
        let bt = View::new(&bt_buf, 2, 3);
        let mut out2 = [1.0f32; 4];
        gemm_abt(ViewMut::new(&mut out2, 2, 2), true, a, bt);
        assert_eq!(out2, [-3.0, 4.0, -4.5, 7.0]);
        // aᵀ a: (3, 3)
        let mut ata = [0.0f32; 9];
        gemm_atb(ViewMut::new(&mut ata, 3, 3), false, a, a);
        assert_eq!(ata, [17.0, 22.0, 27.0, 22.0, 29.0, 36.0, 27.0, 36.0, 45.0]);
    }

    #[test]
    fn blocked_combinations_match_plain_loops() {
        // Row length 75 = one 64-block, one 8-block and a 3-value tail.
        let (n, d) = (5, 75);
        let rows: Vec<f32> = (0..n * d).map(|i| (i as f32 * 0.13).sin()).collect();
        let ys: Vec<f32> = (0..n * d).map(|i| (i as f32 * 0.07).cos()).collect();
        let w = [0.5, -1.25, 2.0, 0.75, -0.1];
        let keep = [true, false, true, true, false];
        let start: Vec<f32> = (0..d).map(|i| i as f32 * 0.01).collect();
        for add in [false, true] {
            let mut out = start.clone();
            combine_rows(&mut out, add, &w, &rows, &keep);
            for (c, &o) in out.iter().enumerate() {
                let mut want = if add { start[c] } else { 0.0 };
                for j in (0..n).filter(|&j| keep[j]) {
                    want += w[j] * rows[j * d + c];
                }
                assert_eq!(o, want, "add {add}, column {c}");
            }
        }
        let b = [1.0, 0.25, -0.5, 3.0, 0.0];
        for add in [false, true] {
            let mut out = start.clone();
            pair_combination(&mut out, add, &w, &rows, &b, &ys);
            for (c, &o) in out.iter().enumerate() {
                let mut want = if add { start[c] } else { 0.0 };
                for i in 0..n {
                    want += w[i] * rows[i * d + c] + b[i] * ys[i * d + c];
                }
                assert_eq!(o, want, "add {add}, column {c}");
            }
        }
    }

    #[test]
    fn dots_equal_dot_row_by_row() {
        // 6 rows (a group of four and a tail of two) of length 19 (two 8-blocks and a tail).
        let x: Vec<f32> = (0..19).map(|i| (i as f32 * 0.37).sin()).collect();
        let rows: Vec<f32> = (0..6 * 19).map(|i| (i as f32 * 0.11).cos()).collect();
        let mut out = [0.0f32; 6];
        dots(&x, &rows, &mut out);
        for (h, o) in out.iter().enumerate() {
            assert_eq!(*o, dot(&x, &rows[h * 19..(h + 1) * 19]), "row {h}");
        }
    }

    #[test]
    fn dot_matches_sequential_sum() {
        let a: Vec<f32> = (0..19).map(|i| i as f32 * 0.5).collect();
        let b: Vec<f32> = (0..19).map(|i| 1.0 - i as f32 * 0.1).collect();
        let naive: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((dot(&a, &b) - naive).abs() < 1e-4);
    }
}
