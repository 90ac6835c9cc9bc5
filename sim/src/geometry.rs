//! Small vector helpers and the swept-motion distance used by every collision check.

/// A 3-vector in the world frame.
pub(crate) type V3 = [f32; 3];

#[inline]
pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub(crate) fn scale(a: V3, s: f32) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
pub(crate) fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn norm(a: V3) -> f32 {
    dot(a, a).sqrt()
}

/// `v` shortened to length `max` when longer; non-finite vectors become zero.
#[inline]
pub(crate) fn clamp_norm(v: V3, max: f32) -> V3 {
    if !v.iter().all(|c| c.is_finite()) {
        return [0.0; 3];
    }
    let n2 = dot(v, v);
    if n2 > max * max {
        scale(v, max / n2.sqrt())
    } else {
        v
    }
}

/// Smallest squared length of `p + s·d` over `s ∈ [0, 1]`.
///
/// With `p` the relative position at the start of a step and `d` the relative displacement
/// over the step, this is the squared closest approach of two points moving linearly, so a
/// pass-through between two sample times is not missed.
#[inline]
pub(crate) fn swept_min_dist2(p: V3, d: V3) -> f32 {
    let dd = dot(d, d);
    let s = if dd > 0.0 {
        (-dot(p, d) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = add(p, scale(d, s));
    dot(q, q)
}

/// Horizontal (x–y) version of [`swept_min_dist2`], for vertical cylinders.
#[inline]
pub(crate) fn swept_min_dist2_xy(p: [f32; 2], d: [f32; 2]) -> f32 {
    let dd = d[0] * d[0] + d[1] * d[1];
    let s = if dd > 0.0 {
        (-(p[0] * d[0] + p[1] * d[1]) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [p[0] + d[0] * s, p[1] + d[1] * s];
    q[0] * q[0] + q[1] * q[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn swept_distance_catches_a_crossing_between_end_points() {
        // Starts 1 m left of the origin, ends 1 m right: both ends are 1 m away, the path crosses.
        let p = [-1.0, 0.1, 0.0];
        let d = [2.0, 0.0, 0.0];
        assert!((swept_min_dist2(p, d) - 0.01).abs() < 1e-6);
        assert!((swept_min_dist2_xy([-1.0, 0.1], [2.0, 0.0]) - 0.01).abs() < 1e-6);
        // Moving away: the start is the closest point.
        assert!((swept_min_dist2([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]) - 1.0).abs() < 1e-6);
        // No motion.
        assert!((swept_min_dist2([0.0, 2.0, 0.0], [0.0; 3]) - 4.0).abs() < 1e-6);
    }

    #[test]
    fn clamp_norm_limits_and_sanitises() {
        let v = clamp_norm([3.0, 4.0, 0.0], 2.0);
        assert!((norm(v) - 2.0).abs() < 1e-6);
        assert_eq!(clamp_norm([0.5, 0.0, 0.0], 2.0), [0.5, 0.0, 0.0]);
        assert_eq!(clamp_norm([f32::NAN, 0.0, 0.0], 2.0), [0.0; 3]);
    }
}
