//! Operations on 3-vectors stored as `[f64; 3]` (positions, directions, angular velocities).
//!
//! The one definition the workspace uses: herd-kinematics for its frames, herd-sim (which
//! re-exports this module as `herd_sim::vec3`) and herd-demos for their geometry. Each is the
//! plain component-wise formula, evaluated left to right, so results are bit-identical
//! wherever they are called.

/// `a + b`, component-wise.
pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a − b`, component-wise.
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `s · a`.
pub fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// The dot product `a · b`.
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The cross product `a × b` (right-handed).
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The Euclidean length `|a|`.
pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_follows_the_right_hand_rule_and_is_orthogonal() {
        let x = [1.0, 0.0, 0.0];
        let y = [0.0, 1.0, 0.0];
        assert_eq!(cross(x, y), [0.0, 0.0, 1.0]);
        assert_eq!(cross(y, x), [0.0, 0.0, -1.0]);
        let a = [0.3, -1.2, 2.5];
        let b = [-0.7, 0.4, 1.1];
        let c = cross(a, b);
        assert!(dot(c, a).abs() < 1e-12 && dot(c, b).abs() < 1e-12);
    }

    #[test]
    fn add_sub_scale_norm_agree() {
        let a = [3.0, -4.0, 12.0];
        let b = [1.0, 2.0, -2.0];
        assert_eq!(sub(add(a, b), b), a);
        assert_eq!(norm(a), 13.0);
        assert_eq!(scale(a, -2.0), [-6.0, 8.0, -24.0]);
        assert_eq!(norm(scale(b, 0.5)), 1.5);
    }
}
