//! The one rotation of the project's frame convention (docs/conventions.md, 'Frames'),
//! as plain arrays so that the wasm dashboard and the model share it.

/// Body → world rotation R = Rz(ψ)·Ry(θ)·Rx(φ) of the ZYX Euler angles
/// `[roll, pitch, yaw]` (thesis eq. 3.1 with R₂₂ = sφsθsψ + cφcψ), row-major.
pub fn rotation(euler: [f64; 3]) -> [[f64; 3]; 3] {
    let [roll, pitch, yaw] = euler;
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    [
        [cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
        [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
        [-sp, sr * cp, cr * cp],
    ]
}

/// The same rotation as a unit quaternion `[x, y, z, w]` (z-y-x: yaw, then
/// pitch, then roll), as 3D viewers take a pose.
pub fn quaternion(euler: [f64; 3]) -> [f64; 4] {
    let [roll, pitch, yaw] = euler.map(|a| a / 2.0);
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quaternion_is_the_rotation_matrix() {
        let euler = [0.3, -0.7, 2.1];
        let [x, y, z, w] = quaternion(euler);
        let from_q = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        let r = rotation(euler);
        for (a, b) in from_q.iter().flatten().zip(r.iter().flatten()) {
            assert!((a - b).abs() < 1e-12, "{from_q:?} vs {r:?}");
        }
    }

    #[test]
    fn rotation_signs_follow_the_conventions() {
        // Positive pitch tilts the thrust axis (body z) towards +x, positive roll towards −y.
        let pitched = rotation([0.0, 0.3, 0.0]);
        assert!(pitched[0][2] > 0.1 && pitched[1][2].abs() < 1e-12);
        let rolled = rotation([0.3, 0.0, 0.0]);
        assert!(rolled[1][2] < -0.1 && rolled[0][2].abs() < 1e-12);
        // Positive yaw turns the nose (body x) from +x towards +y.
        let yawed = rotation([0.0, 0.0, 0.3]);
        assert!(yawed[1][0] > 0.1);
        // Orthonormal for a general attitude.
        let m = rotation([0.4, -0.7, 2.0]);
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| m[k][i] * m[k][j]).sum();
                assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }
}
