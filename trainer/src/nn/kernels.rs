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
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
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

/// `out[h] = x · rows[h]` for the `out.len()` rows of `rows` (each `x.len()` long), with the
/// summation order of [`dot`]; four rows at a time, so one pass over `x` feeds four
/// independent accumulator sets.
#[inline(always)]
pub fn dots(x: &[f32], rows: &[f32], out: &mut [f32]) {
    let d = x.len();
    assert_eq!(rows.len(), out.len() * d, "dots shapes");
    let n8 = d - d % 8;
    let mut h = 0;
    while h + 4 <= out.len() {
        let r = &rows[h * d..(h + 4) * d];
        let (r0, r1, r2, r3) = (&r[..d], &r[d..2 * d], &r[2 * d..3 * d], &r[3 * d..]);
        let mut acc = [[0.0f32; 8]; 4];
        for i in (0..n8).step_by(8) {
            let xs = lanes(&x[i..i + 8]);
            // One row after the other (not lane-interleaved), so each becomes one vector op.
            mul_add_lanes(&mut acc[0], xs, lanes(&r0[i..i + 8]));
            mul_add_lanes(&mut acc[1], xs, lanes(&r1[i..i + 8]));
            mul_add_lanes(&mut acc[2], xs, lanes(&r2[i..i + 8]));
            mul_add_lanes(&mut acc[3], xs, lanes(&r3[i..i + 8]));
        }
        for (q, (row, acc)) in [r0, r1, r2, r3].iter().zip(&acc).enumerate() {
            let mut s =
                ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
            for (a, b) in x[n8..].iter().zip(&row[n8..]) {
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

/// `acc[l] += x[l] · y[l]` on one 8-lane block.
#[inline(always)]
pub fn mul_add_lanes(acc: &mut [f32; 8], x: &[f32; 8], y: &[f32; 8]) {
    for l in 0..8 {
        acc[l] += x[l] * y[l];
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
    e * f32::from_bits(((n as i32 + 127) as u32) << 23)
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
