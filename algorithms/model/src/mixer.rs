//! The motor mixer (eq. 3.33/3.34): what four real rotors can give.

use shared_types::VehicleParams;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixer {
    kf: f64,
    km: f64,
    arm: f64,
    max_rpm: f64,
}

impl Mixer {
    pub fn new(v: &VehicleParams) -> Self {
        Self {
            kf: v.kf_n_per_rpm2,
            km: v.km_nm_per_rpm2,
            arm: v.arm_length_m,
            max_rpm: v.max_rotor_rpm,
        }
    }

    /// Rotor speeds (rpm) for `[U1, U2, U3, U4]` by eq. 3.34, each clamped to
    /// `[0, max]`: a rotor cannot spin backwards or beyond its limit.
    pub fn rotor_speeds(&self, u: [f64; 4]) -> [f64; 4] {
        let [u1, u2, u3, u4] = u;
        let t = u1 / (4.0 * self.kf);
        let roll = u2 / (2.0 * self.arm * self.kf);
        let pitch = u3 / (2.0 * self.arm * self.kf);
        let yaw = u4 / (4.0 * self.km);
        let squares = [
            t + pitch + yaw,
            t - roll - yaw,
            t - pitch + yaw,
            t + roll - yaw,
        ];
        let max_sq = self.max_rpm * self.max_rpm;
        squares.map(|w2| {
            if w2.is_finite() {
                w2.clamp(0.0, max_sq).sqrt()
            } else {
                0.0
            }
        })
    }

    /// The linear map of eq. 3.34 before any clamp: row i gives the squared
    /// speed of rotor i (rpm²) as Σⱼ `m[i][j]`·Uⱼ for `[U1, U2, U3, U4]`. At a
    /// given thrust U1 it is affine in the torques, so a controller can bound
    /// 0 ≤ ωᵢ² ≤ ωmax² ([`Self::max_squared_speed`]) in a QP.
    pub fn squared_speed_map(&self) -> [[f64; 4]; 4] {
        let t = 1.0 / (4.0 * self.kf);
        let tilt = 1.0 / (2.0 * self.arm * self.kf);
        let yaw = 1.0 / (4.0 * self.km);
        [
            [t, 0.0, tilt, yaw],
            [t, -tilt, 0.0, -yaw],
            [t, 0.0, -tilt, yaw],
            [t, tilt, 0.0, -yaw],
        ]
    }

    /// ωmax² (rpm²), the upper bound of every row of [`Self::squared_speed_map`].
    pub fn max_squared_speed(&self) -> f64 {
        self.max_rpm * self.max_rpm
    }

    /// `[U1..U4]` produced by rotor speeds (eq. 3.33).
    pub fn wrench(&self, rpm: [f64; 4]) -> [f64; 4] {
        let w = rpm.map(|r| r * r);
        [
            self.kf * (w[0] + w[1] + w[2] + w[3]),
            self.arm * self.kf * (w[3] - w[1]),
            self.arm * self.kf * (w[0] - w[2]),
            self.km * (w[0] - w[1] + w[2] - w[3]),
        ]
    }

    pub fn saturate(&self, u: [f64; 4]) -> [f64; 4] {
        self.wrench(self.rotor_speeds(u))
    }

    /// Relative rotor speed ωr = −ω1 + ω2 − ω3 + ω4 in rad/s (gyroscopic term).
    pub fn relative_speed_rad_s(rpm: [f64; 4]) -> f64 {
        (-rpm[0] + rpm[1] - rpm[2] + rpm[3]) * crate::RPM_TO_RAD_S
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_needs_3093_rpm_on_each_rotor() {
        let v = VehicleParams::default();
        let rpm = Mixer::new(&v).rotor_speeds([v.weight_n(), 0.0, 0.0, 0.0]);
        for r in rpm {
            assert!((r - 3093.0).abs() < 1.0, "{r}");
        }
    }

    #[test]
    fn feasible_commands_pass_unchanged() {
        let v = VehicleParams::default();
        let m = Mixer::new(&v);
        let u = [16.0, 0.5, -0.7, 0.1];
        let out = m.saturate(u);
        for (a, b) in u.iter().zip(out) {
            assert!((a - b).abs() < 1e-9, "{u:?} -> {out:?}");
        }
    }

    #[test]
    fn the_squared_speed_map_is_the_unclamped_mixer() {
        let m = Mixer::new(&VehicleParams::default());
        let u = [16.0, 0.5, -0.7, 0.1];
        let rpm = m.rotor_speeds(u);
        for (row, r) in m.squared_speed_map().iter().zip(rpm) {
            let w2: f64 = row.iter().zip(u).map(|(a, b)| a * b).sum();
            assert!((w2 - r * r).abs() < 1e-6 * r * r, "{w2} vs {}", r * r);
            assert!(w2 <= m.max_squared_speed());
        }
    }

    #[test]
    fn infeasible_commands_are_limited_by_the_rotors() {
        let v = VehicleParams::default();
        let m = Mixer::new(&v);
        let out = m.saturate([100.0, 5.0, 0.0, 0.0]);
        assert!(out[0] <= v.max_thrust_n() + 1e-9);
        assert!(
            m.rotor_speeds([100.0, 5.0, 0.0, 0.0])
                .iter()
                .all(|r| *r <= 4720.0)
        );
        // Negative thrust cannot be made: rotors stop.
        assert_eq!(m.saturate([-5.0, 0.0, 0.0, 0.0]), [0.0; 4]);
        // At hover the largest roll torque is the thesis's 1.257 N·m.
        let limit = v.torque_limits_nm()[0];
        let rpm = m.rotor_speeds([v.weight_n(), 0.0, 0.0, 0.0]);
        let mut one_side = rpm;
        one_side[3] = v.max_rotor_rpm;
        let half = m.wrench(one_side)[1];
        assert!((half - limit).abs() < 1e-9, "{half} vs {limit}");
    }
}
