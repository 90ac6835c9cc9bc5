//! Element-wise activations and their backward, in place on row-major buffers.
//!
//! `relu(x) = max(x, 0)`, `relu'(x) = [x > 0]`;
//! `elu(x) = x` for `x > 0`, `eˣ − 1` otherwise, `elu'(x) = 1` for `x > 0`, `eˣ = elu(x) + 1`
//! otherwise. Both backwards read the *output* `y`, so forward can overwrite its input.
//!
//! ```
//! use dsrnet_trainer::nn::activation::{relu, relu_backward};
//! let mut y = [-1.0, 0.5];
//! relu(&mut y);
//! assert_eq!(y, [0.0, 0.5]);
//! let mut dy = [3.0, 3.0];
//! relu_backward(&y, &mut dy);
//! assert_eq!(dy, [0.0, 3.0]);
//! ```

/// `x ← max(x, 0)`.
#[inline]
pub fn relu(x: &mut [f32]) {
    for v in x {
        *v = v.max(0.0);
    }
}

/// `dy ← dy · [y > 0]`, where `y = relu(x)`.
#[inline]
pub fn relu_backward(y: &[f32], dy: &mut [f32]) {
    assert_eq!(y.len(), dy.len());
    // A select with an unconditional store (not a conditional store), so it vectorises.
    for (d, &v) in dy.iter_mut().zip(y) {
        *d = if v <= 0.0 { 0.0 } else { *d };
    }
}

/// `x ← elu(x)` (α = 1).
#[inline]
pub fn elu(x: &mut [f32]) {
    for v in x {
        if *v <= 0.0 {
            *v = v.exp_m1();
        }
    }
}

/// `dy ← dy · elu'(x)`, computed from `y = elu(x)`: 1 where `y > 0`, `y + 1 = eˣ` elsewhere.
#[inline]
pub fn elu_backward(y: &[f32], dy: &mut [f32]) {
    assert_eq!(y.len(), dy.len());
    for (d, &v) in dy.iter_mut().zip(y) {
        if v <= 0.0 {
            *d *= v + 1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Checks d relu(x)/dx and d elu(x)/dx against central differences at points away from 0.
    #[test]
    fn activation_derivatives_match_finite_differences() {
        let xs = [-2.0f32, -0.7, -0.05, 0.03, 0.4, 1.9];
        let eps = 1e-3f32;
        for (f, fb) in [
            (
                relu as fn(&mut [f32]),
                relu_backward as fn(&[f32], &mut [f32]),
            ),
            (elu, elu_backward),
        ] {
            for &x in &xs {
                let mut y = [x];
                f(&mut y);
                let mut d = [1.0];
                fb(&y, &mut d);
                let (mut hi, mut lo) = ([x + eps], [x - eps]);
                f(&mut hi);
                f(&mut lo);
                let fd = (hi[0] - lo[0]) / (2.0 * eps);
                assert!((fd - d[0]).abs() < 2e-3, "x {x}: analytic {} fd {fd}", d[0]);
            }
        }
    }
}
