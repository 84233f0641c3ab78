//! The vehicle parameter set (thesis Table 4.1 and §4.2.1), with the
//! quantities derived from it. Nothing else in quadmpc hard-codes a constant
//! of the vehicle.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    pub mass_kg: f64,
    /// `[Ixx, Iyy, Izz]`, kg·m².
    pub inertia_kg_m2: [f64; 3],
    pub arm_length_m: f64,
    /// Rotor inertia Ir (≈ 0 for this vehicle; the gyroscopic term is kept).
    pub rotor_inertia_kg_m2: f64,
    /// Thrust constant Kf, N/rpm².
    pub kf_n_per_rpm2: f64,
    /// Moment constant Km, N·m/rpm².
    pub km_nm_per_rpm2: f64,
    pub max_rotor_rpm: f64,
    pub gravity_m_s2: f64,
    /// Translational drag Kt (diagonal), N·s/m, on the air-relative
    /// velocity (docs/robustness.md, 'Wind through drag'). The thesis plant
    /// feels it only when some drag or wind is set.
    pub drag_force_n_s_m: [f64; 3],
    /// Quadratic translational drag Kq (diagonal), N·s²/m²: −Kq·|v_a|·v_a.
    pub drag_quadratic_n_s2_m2: [f64; 3],
    /// Rotational drag Kr (diagonal), N·m·s/rad. Full plant only.
    pub drag_moment_nm_s_rad: [f64; 3],
    /// First-order rotor lag time constant, s (0 = instantaneous). Full plant only.
    pub rotor_time_constant_s: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            mass_kg: 1.587,
            inertia_kg_m2: [2.217e-2, 2.217e-2, 2.82e-2],
            arm_length_m: 0.243,
            rotor_inertia_kg_m2: 0.0,
            kf_n_per_rpm2: 4.0687e-7,
            km_nm_per_rpm2: 8.4367e-9,
            max_rotor_rpm: 4720.0,
            gravity_m_s2: 9.81,
            drag_force_n_s_m: [0.0; 3],
            drag_quadratic_n_s2_m2: [0.0; 3],
            drag_moment_nm_s_rad: [0.0; 3],
            rotor_time_constant_s: 0.0,
        }
    }
}

impl VehicleParams {
    /// Whether any translational drag is set (linear or quadratic).
    pub fn has_translational_drag(&self) -> bool {
        self.drag_force_n_s_m != [0.0; 3] || self.drag_quadratic_n_s2_m2 != [0.0; 3]
    }

    pub fn weight_n(&self) -> f64 {
        self.mass_kg * self.gravity_m_s2
    }

    /// Rotor speed at which four equal rotors carry the weight, rpm.
    pub fn hover_rpm(&self) -> f64 {
        (self.weight_n() / (4.0 * self.kf_n_per_rpm2)).sqrt()
    }

    /// Largest collective thrust, N.
    pub fn max_thrust_n(&self) -> f64 {
        4.0 * self.kf_n_per_rpm2 * self.max_rotor_rpm.powi(2)
    }

    /// `[|U2|max, |U3|max, |U4|max]`: the torque one rotor pair can add while
    /// the others stay at hover speed (thesis eq. 4.29–4.31; docs/thesis.md, 'Vehicle'):
    /// l·Kf·(ωmax² − ωhover²) and 2·Km·(ωmax² − ωhover²).
    pub fn torque_limits_nm(&self) -> [f64; 3] {
        let span = self.max_rotor_rpm.powi(2) - self.hover_rpm().powi(2);
        let roll_pitch = self.arm_length_m * self.kf_n_per_rpm2 * span;
        [roll_pitch, roll_pitch, 2.0 * self.km_nm_per_rpm2 * span]
    }

    /// Checks the physics: `Err((field, why))` for the first impossible value.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let positive = [
            ("mass_kg", self.mass_kg),
            ("arm_length_m", self.arm_length_m),
            ("kf_n_per_rpm2", self.kf_n_per_rpm2),
            ("km_nm_per_rpm2", self.km_nm_per_rpm2),
            ("max_rotor_rpm", self.max_rotor_rpm),
            ("gravity_m_s2", self.gravity_m_s2),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((name, format!("must be a finite number > 0, got {v}")));
            }
        }
        if self
            .inertia_kg_m2
            .iter()
            .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err((
                "inertia_kg_m2",
                format!(
                    "each moment of inertia must be > 0, got {:?}",
                    self.inertia_kg_m2
                ),
            ));
        }
        let non_negative = [
            ("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2),
            ("rotor_time_constant_s", self.rotor_time_constant_s),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err((name, format!("must be a finite number >= 0, got {v}")));
            }
        }
        for (name, arr) in [
            ("drag_force_n_s_m", self.drag_force_n_s_m),
            ("drag_quadratic_n_s2_m2", self.drag_quadratic_n_s2_m2),
            ("drag_moment_nm_s_rad", self.drag_moment_nm_s_rad),
        ] {
            if arr.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err((name, format!("drag coefficients must be >= 0, got {arr:?}")));
            }
        }
        if self.max_thrust_n() <= self.weight_n() {
            return Err((
                "max_rotor_rpm",
                format!(
                    "the rotors cannot lift the vehicle: max thrust {:.2} N <= weight {:.2} N",
                    self.max_thrust_n(),
                    self.weight_n()
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_quantities_match_the_thesis() {
        let v = VehicleParams::default();
        assert!(
            (v.hover_rpm() - 3093.0).abs() < 1.0,
            "hover {}",
            v.hover_rpm()
        );
        let [u2, u3, u4] = v.torque_limits_nm();
        assert!((u2 - 1.257).abs() < 1e-3, "U2 limit {u2}");
        assert!((u3 - 1.257).abs() < 1e-3, "U3 limit {u3}");
        assert!((u4 - 0.2145).abs() < 1e-3, "U4 limit {u4}");
        assert!((v.max_thrust_n() - 36.26).abs() < 0.01);
    }

    #[test]
    fn impossible_vehicles_are_rejected() {
        let v = VehicleParams {
            mass_kg: 0.0,
            ..Default::default()
        };
        assert_eq!(v.validate().unwrap_err().0, "mass_kg");
        let v = VehicleParams {
            mass_kg: 10.0,
            ..Default::default()
        };
        assert_eq!(v.validate().unwrap_err().0, "max_rotor_rpm");
        let v = VehicleParams {
            inertia_kg_m2: [1.0, f64::NAN, 1.0],
            ..Default::default()
        };
        assert_eq!(v.validate().unwrap_err().0, "inertia_kg_m2");
        assert!(VehicleParams::default().validate().is_ok());
    }
}
