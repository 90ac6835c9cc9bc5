//! The attention softmax, with its own `exp` in plain `f32` arithmetic.
//!
//! `libm::expf` costs about 50 instructions per call with branches, one score at a time.
//! [`exp_nonpositive`] is branch-free over four lanes (packed on SSE2 / NEON); bare-metal
//! targets run the same operations one score at a time ([`exp_nonpositive_one`]). Every
//! operation is an IEEE `f32` add, multiply, compare-and-select or bit move in a fixed order
//! (Rust never contracts to FMA), so every target computes the same bits.

/// Scores per step of [`softmax_scaled`]: one SSE2 / NEON register.
const LANES: usize = 4;
/// Four-lane chunks of the longest score row (`MAX_TOKENS` scores).
const CHUNKS: usize = crate::arch::MAX_TOKENS.div_ceil(LANES);

/// `1.5 · 2²³`: adding it rounds a value of magnitude below 2²² to the nearest integer,
/// which then sits in the low mantissa bits.
const ROUND: f32 = 12_582_912.0;
/// `log₂ e`.
const LOG2_E: f32 = core::f32::consts::LOG2_E;
/// `ln 2` in two parts (Cody–Waite): the high part has 9 significant bits, so `k · LN2_HI` is
/// exact for the `|k| ≤ 127` used here.
const LN2_HI: f32 = 355.0 / 512.0;
/// `ln 2 − LN2_HI`.
const LN2_LO: f32 = -2.121_944_4e-4;
/// Below this `e^x` is under the smallest normal `f32` (`ln 2⁻¹²⁶ ≈ −87.34`); such weights
/// are returned as 0 (beside the maximum's weight of 1 they are below any rounding).
const MIN_X: f32 = -87.33;

/// `f(i)` for each lane.
#[inline(always)]
fn lanes(f: impl Fn(usize) -> f32) -> [f32; LANES] {
    core::array::from_fn(f)
}

/// `e^x` for `x ≤ 0` (the shifted softmax scores), lane by lane: within 2 ulp of the exact
/// value for `x ≥ MIN_X` (tested on a dense grid against `f64::exp`), 0 below (and for
/// `−∞`), NaN for NaN.
///
/// `x = k ln 2 + r` with `k = round(x log₂ e)` and `|r| ≤ ln 2 / 2`; `e^r` is the Cephes
/// `expf` polynomial (degree 7, minimax coefficients); `2^k` is built from its exponent bits.
/// Only `x ≤ 0` is supported: the scale `2^k` is formed for `k ∈ [−126, 0]`.
#[inline(always)]
pub(crate) fn exp_nonpositive(x: [f32; LANES]) -> [f32; LANES] {
    // Clamp so that `k ≥ −126` (NaN passes through the select).
    let xc = lanes(|i| if x[i] < MIN_X { MIN_X } else { x[i] });
    let t = lanes(|i| xc[i] * LOG2_E + ROUND);
    let k = lanes(|i| t[i] - ROUND);
    let r = lanes(|i| (xc[i] - k[i] * LN2_HI) - k[i] * LN2_LO);
    let z = lanes(|i| r[i] * r[i]);
    let p = lanes(|i| {
        let mut p = 1.987_569_1e-4 * r[i] + 1.398_199_9e-3;
        p = p * r[i] + 8.333_452e-3;
        p = p * r[i] + 4.166_579_6e-2;
        p = p * r[i] + 1.666_666_5e-1;
        // Cephes: 5.0000001201e-1, which rounds to 0.5 in f32.
        p = p * r[i] + 0.5;
        p * z[i] + r[i] + 1.0
    });
    lanes(|i| {
        // `t`'s low bits hold `k` (two's complement, |k| ≤ 127); `k + 127` is the biased
        // exponent of `2^k`. Wrapping and masking keep NaN lanes panic-free (their result is
        // NaN through `p` anyway).
        let k_int = t[i].to_bits().wrapping_sub(ROUND.to_bits());
        let scale = f32::from_bits((k_int.wrapping_add(127) & 0xff) << 23);
        let e = p[i] * scale;
        if x[i] < MIN_X {
            0.0
        } else {
            e
        }
    })
}

/// [`exp_nonpositive`] of one value, the same operations in the same order (bit-identical,
/// tested): what bare-metal targets run, where a scalar FPU gains nothing from four lanes and
/// `opt-level = "s"` keeps the lane closures as loops.
#[cfg_attr(not(any(test, target_os = "none")), allow(dead_code))]
#[inline(always)]
fn exp_nonpositive_one(x: f32) -> f32 {
    let xc = if x < MIN_X { MIN_X } else { x };
    let t = xc * LOG2_E + ROUND;
    let k = t - ROUND;
    let r = (xc - k * LN2_HI) - k * LN2_LO;
    let z = r * r;
    let mut p = 1.987_569_1e-4 * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let p = p * z + r + 1.0;
    let k_int = t.to_bits().wrapping_sub(ROUND.to_bits());
    let scale = f32::from_bits((k_int.wrapping_add(127) & 0xff) << 23);
    if x < MIN_X {
        0.0
    } else {
        p * scale
    }
}

/// `softmax(scale · s)` in place, shifted by the maximum so that every `exp` argument is
/// `≤ 0`.
///
/// Four lanes at a time: the lane maxima, the exponentials and four partial sums are
/// vertical; the padding lanes of the last step are `−∞` (weight 0). Rows longer than
/// `MAX_TOKENS` (never passed) would keep their tail as it was, not panic. The maximum is a
/// compare-and-select rather than `f32::max` (cheaper, and a NaN never becomes the maximum
/// in either; where they could differ, a `−0.0` against a `+0.0`, `v − max` is the same).
/// A NaN score makes the whole row NaN (through the sum), which `decide` reports.
pub(crate) fn softmax_scaled(s: &mut [f32], scale: f32) {
    // Bare metal: one score at a time (same results, see `softmax_one_by_one`).
    #[cfg(target_os = "none")]
    softmax_one_by_one(s, scale);
    #[cfg(not(target_os = "none"))]
    softmax_lanes(s, scale);
}

/// [`softmax_scaled`] four lanes at a time (hosts).
#[cfg_attr(target_os = "none", allow(dead_code))]
fn softmax_lanes(s: &mut [f32], scale: f32) {
    // One score (no entities): the general path gives `e^(x − x) / e^(x − x)`, i.e. exactly 1
    // for a finite `x` and NaN otherwise; here without the `exp` latency on the decision's
    // critical path.
    if let [only] = s {
        *only = if (*only * scale).is_finite() {
            1.0
        } else {
            f32::NAN
        };
        return;
    }
    // Fixed-size four-lane chunks (the scores padded with −∞) so that every step is whole
    // vectors; `s` has at most `MAX_TOKENS` values.
    let mut buf = [[f32::NEG_INFINITY; LANES]; CHUNKS];
    let n_chunks = s.len().div_ceil(LANES).min(CHUNKS);
    for (dst, v) in buf.as_flattened_mut().iter_mut().zip(s.iter()) {
        *dst = *v * scale;
    }
    let chunks = &mut buf[..n_chunks];
    let mut max4 = [f32::NEG_INFINITY; LANES];
    for c in chunks.iter() {
        max4 = lanes(|i| if c[i] > max4[i] { c[i] } else { max4[i] });
    }
    let m01 = if max4[1] > max4[0] { max4[1] } else { max4[0] };
    let m23 = if max4[3] > max4[2] { max4[3] } else { max4[2] };
    let max = if m23 > m01 { m23 } else { m01 };
    let mut sum4 = [0.0f32; LANES];
    for c in chunks.iter_mut() {
        *c = exp_nonpositive(lanes(|i| c[i] - max));
        sum4 = lanes(|i| sum4[i] + c[i]);
    }
    let inv = 1.0 / ((sum4[0] + sum4[2]) + (sum4[1] + sum4[3]));
    for (v, e) in s.iter_mut().zip(buf.as_flattened()) {
        *v = *e * inv;
    }
}

/// [`softmax_scaled`] one score at a time (bare metal), bit-identical to [`softmax_lanes`]
/// (tested): the maximum is exact whatever the order (and a `±0.0` maximum gives the same
/// `v − max` either way), score `i` goes into partial sum `i % 4` as it would in lane `i % 4`,
/// and the lanes' `−∞` padding only adds `+0.0` to sums of non-negative values.
#[cfg_attr(not(any(test, target_os = "none")), allow(dead_code))]
fn softmax_one_by_one(s: &mut [f32], scale: f32) {
    if let [only] = s {
        *only = if (*only * scale).is_finite() {
            1.0
        } else {
            f32::NAN
        };
        return;
    }
    let mut max = f32::NEG_INFINITY;
    for v in s.iter_mut() {
        *v *= scale;
        max = if *v > max { *v } else { max };
    }
    let mut sum4 = [0.0f32; LANES];
    for (i, v) in s.iter_mut().enumerate() {
        *v = exp_nonpositive_one(*v - max);
        sum4[i % LANES] += *v;
    }
    let inv = 1.0 / ((sum4[0] + sum4[2]) + (sum4[1] + sum4[3]));
    for v in s {
        *v *= inv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exp1(x: f32) -> f32 {
        exp_nonpositive([x; LANES])[0]
    }

    /// Distance in units in the last place between `a` and the f64 value `exact`
    /// (rounded to f32 first, so 0 means correctly rounded).
    fn ulps(a: f32, exact: f64) -> u32 {
        (a.to_bits() as i64 - (exact as f32).to_bits() as i64).unsigned_abs() as u32
    }

    #[test]
    fn exp_is_within_two_ulp_on_a_dense_grid() {
        let mut worst = (0u32, 0.0f32);
        // Every 2^-12 over [MIN_X, 0], plus every f32 near 0 and near the grid's points.
        let mut x = MIN_X;
        while x <= 0.0 {
            for y in [
                x,
                f32::from_bits(x.to_bits() + 1),
                f32::from_bits(x.to_bits() - 1),
            ] {
                if (MIN_X..=0.0).contains(&y) {
                    let u = ulps(exp1(y), (y as f64).exp());
                    if u > worst.0 {
                        worst = (u, y);
                    }
                }
            }
            x += 1.0 / 4096.0;
        }
        for b in 0..200_000u32 {
            let y = -f32::from_bits(b * 5_000);
            let u = ulps(exp1(y), (y as f64).exp());
            if u > worst.0 {
                worst = (u, y);
            }
        }
        assert!(worst.0 <= 2, "worst {} ulp at {}", worst.0, worst.1);
        assert_eq!(exp1(0.0), 1.0);
        assert_eq!(exp1(-0.0), 1.0);
    }

    #[test]
    fn one_value_and_four_lane_exp_and_softmax_are_bit_identical() {
        let mut x = -90.0f32;
        while x <= 0.0 {
            let xs = [x, x * 0.5, x * 0.25, -0.0];
            let four = exp_nonpositive(xs);
            for (v, e) in xs.iter().zip(four) {
                assert_eq!(exp_nonpositive_one(*v).to_bits(), e.to_bits(), "{v}");
            }
            x += 1.0 / 1024.0;
        }
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for len in 1..=crate::arch::MAX_TOKENS {
            for round in 0..300 {
                let spread = [0.01f32, 1.0, 20.0, 200.0][round % 4];
                let mut a: [f32; crate::arch::MAX_TOKENS] = core::array::from_fn(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    // Coarse values, so that ties and zeros occur.
                    ((state >> 40) % 64) as f32 / 32.0 - 1.0
                });
                a[0] = if round % 3 == 0 { -0.0 } else { a[0] };
                let mut b = a;
                softmax_lanes(&mut a[..len], spread);
                softmax_one_by_one(&mut b[..len], spread);
                assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "len {len}");
            }
        }
    }

    #[test]
    fn exp_of_very_negative_is_zero_and_nan_stays_nan() {
        for x in [-87.34, -88.0, -103.0, -1e30, f32::MIN, f32::NEG_INFINITY] {
            assert_eq!(exp1(x).to_bits(), 0, "{x}");
        }
        assert!(exp1(f32::NAN).is_nan());
        // The four lanes are independent.
        let e = exp_nonpositive([0.0, f32::NEG_INFINITY, -1.0, f32::NAN]);
        assert_eq!(e[0], 1.0);
        assert_eq!(e[1], 0.0);
        assert!(ulps(e[2], (-1.0f64).exp()) <= 2);
        assert!(e[3].is_nan());
    }

    #[test]
    fn softmax_sums_to_one_and_matches_f64() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for len in 1..=17 {
            for round in 0..200 {
                let spread = [0.1f32, 3.0, 30.0, 300.0][round % 4];
                let mut s: [f32; 17] = core::array::from_fn(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    ((state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * spread
                });
                let s = &mut s[..len];
                // The shifted scores as the function forms them (in f32: the subtraction's
                // rounding is the input's, not the exponential's), exponentiated in f64.
                let scaled: std::vec::Vec<f32> = s.iter().map(|&v| v * 0.25).collect();
                let max = scaled.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
                let e: std::vec::Vec<f64> =
                    scaled.iter().map(|&v| f64::from(v - max).exp()).collect();
                let sum: f64 = e.iter().sum();
                softmax_scaled(s, 0.25);
                for (a, ei) in s.iter().zip(&e) {
                    let exact = ei / sum;
                    let err = (f64::from(*a) - exact).abs();
                    // Weights below the smallest normal f32 come out 0.
                    assert!(
                        err <= 1e-6 * exact + f64::from(f32::MIN_POSITIVE),
                        "len {len} spread {spread}: {a} vs {exact}"
                    );
                }
            }
        }
        // The one-score shortcut is the general path's result, bit for bit.
        for x in [
            0.0f32,
            -0.0,
            1.5,
            -3e38,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ] {
            let mut one = [x];
            softmax_scaled(&mut one, 0.5);
            let mut padded = [x * 0.5, f32::NEG_INFINITY];
            softmax_scaled(&mut padded, 1.0);
            // (NaN payloads are the hardware's; a NaN Q-value is a fallback either way.)
            if one[0].is_nan() {
                assert!(padded[0].is_nan(), "{x}");
            } else {
                assert_eq!(one[0].to_bits(), padded[0].to_bits(), "{x}");
            }
        }
        let mut nan = [0.0, f32::NAN, 1.0];
        softmax_scaled(&mut nan, 1.0);
        assert!(nan.iter().all(|v| v.is_nan()));
    }
}
