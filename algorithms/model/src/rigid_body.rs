//! Euler's equations of the rigid body, in body rates: what the full plant
//! integrates for the rotation, and what a controller may predict with.

use nalgebra::Vector3;
use shared_types::VehicleParams;

/// The rotational constants of the rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// `[Ixx, Iyy, Izz]`, kg·m² (diagonal inertia).
    pub inertia_kg_m2: Vector3<f64>,
    /// Rotational drag Kr on the Euler rates, N·m·s/rad.
    pub drag_moment_nm_s_rad: Vector3<f64>,
    /// Rotor inertia Ir, kg·m².
    pub rotor_inertia_kg_m2: f64,
}

impl RigidBody {
    pub fn new(p: &VehicleParams) -> Self {
        Self {
            inertia_kg_m2: Vector3::from(p.inertia_kg_m2),
            drag_moment_nm_s_rad: Vector3::from(p.drag_moment_nm_s_rad),
            rotor_inertia_kg_m2: p.rotor_inertia_kg_m2,
        }
    }

    /// ω̇ = I⁻¹(τ − Kr·η̇ − ω × Iω − ω × (0, 0, Ir·ωr) + τ_ext): the body
    /// rates' derivative from the body rates `w`, the Euler rates `euler_rates`
    /// (η̇ = T(η)·ω, for the drag), the torques `[U2, U3, U4]`, the rotors'
    /// relative speed ωr (rad/s) and an external body torque.
    pub fn body_rate_derivative(
        &self,
        w: &Vector3<f64>,
        euler_rates: &Vector3<f64>,
        torques: &Vector3<f64>,
        rotor_omega_r_rad_s: f64,
        external_nm: Option<&Vector3<f64>>,
    ) -> Vector3<f64> {
        let iw = self.inertia_kg_m2.component_mul(w);
        let gyro = w.cross(&Vector3::new(
            0.0,
            0.0,
            self.rotor_inertia_kg_m2 * rotor_omega_r_rad_s,
        ));
        let drag_moment = self.drag_moment_nm_s_rad.component_mul(euler_rates);
        let mut torque = torques - drag_moment - w.cross(&iw) - gyro;
        if let Some(t) = external_nm {
            torque += t;
        }
        torque.component_div(&self.inertia_kg_m2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::AttitudeCoefficients;

    #[test]
    fn with_euler_rates_equal_to_body_rates_it_is_the_thesis_model() {
        // Level (T = I) and Kr = 0, Euler's equations are eq. 3.37.
        let v = VehicleParams {
            inertia_kg_m2: [0.02, 0.03, 0.05],
            rotor_inertia_kg_m2: 1e-4,
            ..Default::default()
        };
        let (w, u, wr) = (
            Vector3::new(0.7, -1.1, 2.3),
            Vector3::new(0.2, -0.1, 0.3),
            40.0,
        );
        let got = RigidBody::new(&v).body_rate_derivative(&w, &w, &u, wr, None);
        let thesis = AttitudeCoefficients::new(&v).angular_acceleration(w.into(), u.into(), wr);
        assert!(
            (got - Vector3::from(thesis)).norm() < 1e-12,
            "{got} vs {thesis:?}"
        );
    }
}
