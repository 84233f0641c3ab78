//! Rotation and Euler-rate kinematics (ZYX, world z up).

use nalgebra::Matrix3;

/// Body → world rotation R = Rz(ψ) Ry(θ) Rx(φ) ([`shared_types::frames::rotation`]).
pub fn rotation(euler: [f64; 3]) -> Matrix3<f64> {
    let r = shared_types::frames::rotation(euler);
    Matrix3::from_fn(|i, j| r[i][j])
}

/// T of eq. 3.2: Euler rates from body rates, η̇ = T ω. Singular at θ = ±π/2.
pub fn euler_rate_matrix(roll: f64, pitch: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (tp, cp) = (pitch.tan(), pitch.cos());
    Matrix3::new(1.0, sr * tp, cr * tp, 0.0, cr, -sr, 0.0, sr / cp, cr / cp)
}

/// T⁻¹: body rates from Euler rates, ω = T⁻¹ η̇ (thesis appendix eq. 6).
pub fn body_rate_matrix(roll: f64, pitch: f64) -> Matrix3<f64> {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    Matrix3::new(1.0, 0.0, -sp, 0.0, cr, cp * sr, 0.0, -sr, cp * cr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_orthonormal_and_matches_elementary_rotations() {
        let e = [0.3, -0.4, 1.2];
        let r = rotation(e);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        let rx = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), e[0]);
        let ry = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), e[1]);
        let rz = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), e[2]);
        let expected = (rz * ry * rx).into_inner();
        assert!(
            (r - expected).norm() < 1e-12,
            "R22 typo of eq. 3.1 would show here"
        );
    }

    #[test]
    fn euler_rate_matrices_are_inverse() {
        let t = euler_rate_matrix(0.4, -0.6);
        let tinv = body_rate_matrix(0.4, -0.6);
        assert!((t * tinv - Matrix3::identity()).norm() < 1e-12);
    }
}
