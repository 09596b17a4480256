//! Rigid transforms and the 3x3 matrix helpers the chain and the solver use (3-vectors are in
//! [`crate::vec3`]).

use crate::vec3::{add, dot, norm, scale};

/// A rigid transform: a frame's origin and axes expressed in its parent frame.
///
/// `rotation` is row-major; its columns are the frame's x, y and z axes in the parent frame, so
/// a point `p` in the frame is `rotation * p + translation` in the parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Origin of the frame in the parent frame (m).
    pub translation: [f64; 3],
    /// Row-major rotation matrix; columns are the frame axes in the parent frame.
    pub rotation: [[f64; 3]; 3],
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose {
        translation: [0.0; 3],
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    /// The transform of a URDF `<origin xyz rpy>`: rotation `Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
        let (sr, cr) = rpy[0].sin_cos();
        let (sp, cp) = rpy[1].sin_cos();
        let (sy, cy) = rpy[2].sin_cos();
        Pose {
            translation: xyz,
            rotation: [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ],
        }
    }

    /// A pure rotation by `angle` about the unit vector `axis`.
    pub fn from_axis_angle(axis: [f64; 3], angle: f64) -> Pose {
        Pose {
            translation: [0.0; 3],
            rotation: axis_angle_matrix(axis, angle),
        }
    }

    /// A pure translation.
    pub fn from_translation(translation: [f64; 3]) -> Pose {
        Pose {
            translation,
            ..Pose::IDENTITY
        }
    }

    /// `self * other`: `other` is expressed in `self`'s frame.
    pub fn compose(&self, other: &Pose) -> Pose {
        let mut translation = mat_vec(&self.rotation, other.translation);
        for (t, s) in translation.iter_mut().zip(self.translation) {
            *t += s;
        }
        Pose {
            translation,
            rotation: mat_mul(&self.rotation, &other.rotation),
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose {
        let rotation = transpose(&self.rotation);
        let t = mat_vec(&rotation, self.translation);
        Pose {
            translation: [-t[0], -t[1], -t[2]],
            rotation,
        }
    }

    /// Maps a point given in this frame into the parent frame.
    pub fn transform_point(&self, point: [f64; 3]) -> [f64; 3] {
        add(mat_vec(&self.rotation, point), self.translation)
    }

    /// Column `index` of the rotation: the frame's x (0), y (1) or z (2) axis in the parent.
    pub fn axis(&self, index: usize) -> [f64; 3] {
        [
            self.rotation[0][index],
            self.rotation[1][index],
            self.rotation[2][index],
        ]
    }
}

impl Default for Pose {
    fn default() -> Self {
        Pose::IDENTITY
    }
}

pub(crate) fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, value) in row.iter_mut().enumerate() {
            *value = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

pub(crate) fn mat_vec(a: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

pub(crate) fn transpose(a: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    [
        [a[0][0], a[1][0], a[2][0]],
        [a[0][1], a[1][1], a[2][1]],
        [a[0][2], a[1][2], a[2][2]],
    ]
}

/// Rodrigues' formula for a unit axis.
pub(crate) fn axis_angle_matrix(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = axis;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

/// The rotation vector (axis times angle, angle in [0, π]) of a rotation matrix.
pub(crate) fn rotation_log(r: &[[f64; 3]; 3]) -> [f64; 3] {
    let trace = r[0][0] + r[1][1] + r[2][2];
    let cos_angle = ((trace - 1.0) * 0.5).clamp(-1.0, 1.0);
    // Twice the sine times the axis, from the skew-symmetric part.
    let skew = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    let sin2 = norm(skew);
    let angle = sin2.atan2(trace - 1.0);
    if angle < 1e-9 {
        // First order: log(R) ≈ vee(R - Rᵀ) / 2.
        return scale(skew, 0.5);
    }
    if cos_angle > -0.99 {
        return scale(skew, angle / sin2);
    }
    // Near π the skew part vanishes: take the axis from the symmetric part R + Rᵀ = 2 a aᵀ (1-cos) + 2 cos I.
    let one_minus_cos = 1.0 - cos_angle;
    let diag = [
        ((r[0][0] - cos_angle) / one_minus_cos).max(0.0).sqrt(),
        ((r[1][1] - cos_angle) / one_minus_cos).max(0.0).sqrt(),
        ((r[2][2] - cos_angle) / one_minus_cos).max(0.0).sqrt(),
    ];
    let largest = (0..3)
        .max_by(|&i, &j| diag[i].total_cmp(&diag[j]))
        .unwrap_or(0);
    let mut axis = [0.0; 3];
    axis[largest] = diag[largest];
    for (k, value) in axis.iter_mut().enumerate() {
        if k != largest {
            *value = (r[largest][k] + r[k][largest]) / (2.0 * one_minus_cos * diag[largest]);
        }
    }
    // Fix the overall sign with the (small but informative) skew part.
    if dot(axis, skew) < 0.0 {
        axis = scale(axis, -1.0);
    }
    let length = norm(axis);
    scale(axis, angle / length)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3], tol: f64) -> bool {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .all(|(x, y)| (x - y).abs() < tol)
    }

    #[test]
    fn rpy_matches_composed_axis_rotations() {
        let rpy = [0.3, -0.7, 1.9];
        let expected = mat_mul(
            &axis_angle_matrix([0.0, 0.0, 1.0], rpy[2]),
            &mat_mul(
                &axis_angle_matrix([0.0, 1.0, 0.0], rpy[1]),
                &axis_angle_matrix([1.0, 0.0, 0.0], rpy[0]),
            ),
        );
        assert!(close(
            &Pose::from_xyz_rpy([0.0; 3], rpy).rotation,
            &expected,
            1e-12
        ));
    }

    #[test]
    fn inverse_composes_to_identity() {
        let pose = Pose::from_xyz_rpy([0.1, -0.2, 0.3], [0.4, 0.5, -0.6]);
        let identity = pose.compose(&pose.inverse());
        assert!(close(&identity.rotation, &Pose::IDENTITY.rotation, 1e-12));
        assert!(identity.translation.iter().all(|t| t.abs() < 1e-12));
    }

    #[test]
    fn rotation_log_inverts_rodrigues_including_near_pi() {
        let axis = {
            let a = [0.3, -0.5, 0.8];
            scale(a, 1.0 / norm(a))
        };
        for angle in [0.0, 1e-6, 0.4, 2.0, 3.0, 3.1, std::f64::consts::PI - 1e-5] {
            let log = rotation_log(&axis_angle_matrix(axis, angle));
            let expected = scale(axis, angle);
            for k in 0..3 {
                assert!(
                    (log[k] - expected[k]).abs() < 1e-6,
                    "angle {angle}: {log:?} vs {expected:?}"
                );
            }
        }
    }
}
