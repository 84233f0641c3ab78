//! The attitude subsystem (eq. 3.37/3.38 with the input gain 1/I of docs/thesis.md,
//! 'Corrections').
//! State order follows eq. 3.30: `[φ, φ̇, θ, θ̇, ψ, ψ̇]`.

use nalgebra::{Matrix6, Matrix6x3, Vector3, Vector6};
use shared_types::VehicleParams;

/// Coefficients of the attitude equations: a1..a5 couple the axes, b1..b3
/// are the input gains 1/Ixx, 1/Iyy, 1/Izz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeCoefficients {
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub a4: f64,
    pub a5: f64,
    pub b1: f64,
    pub b2: f64,
    pub b3: f64,
}

impl AttitudeCoefficients {
    pub fn new(v: &VehicleParams) -> Self {
        let [ixx, iyy, izz] = v.inertia_kg_m2;
        let ir = v.rotor_inertia_kg_m2;
        Self {
            a1: (iyy - izz) / ixx,
            a2: ir / ixx,
            a3: (izz - ixx) / iyy,
            a4: ir / iyy,
            a5: (ixx - iyy) / izz,
            b1: 1.0 / ixx,
            b2: 1.0 / iyy,
            b3: 1.0 / izz,
        }
    }

    /// `[φ̈, θ̈, ψ̈]` from the Euler rates, the torques `[U2, U3, U4]` and the
    /// rotors' relative speed ωr = −ω1 + ω2 − ω3 + ω4 (rad/s).
    pub fn angular_acceleration(
        &self,
        euler_rates: [f64; 3],
        torques: [f64; 3],
        rotor_omega_r_rad_s: f64,
    ) -> [f64; 3] {
        let [roll_rate, pitch_rate, yaw_rate] = euler_rates;
        let wr = rotor_omega_r_rad_s;
        [
            self.a1 * pitch_rate * yaw_rate - self.a2 * pitch_rate * wr + self.b1 * torques[0],
            self.a3 * roll_rate * yaw_rate + self.a4 * roll_rate * wr + self.b2 * torques[1],
            self.a5 * roll_rate * pitch_rate + self.b3 * torques[2],
        ]
    }
}

/// f1 of eq. 3.38 with ωr = 0 (Ir ≈ 0): the controllers' prediction model.
pub fn attitude_dynamics(
    c: &AttitudeCoefficients,
    x: &Vector6<f64>,
    torques: &Vector3<f64>,
) -> Vector6<f64> {
    let acc = c.angular_acceleration(
        [x[1], x[3], x[5]],
        [torques[0], torques[1], torques[2]],
        0.0,
    );
    Vector6::new(x[1], acc[0], x[3], acc[1], x[5], acc[2])
}

/// Exact Jacobians `(∂f1/∂x, ∂f1/∂u)` of [`attitude_dynamics`].
pub fn attitude_jacobians(
    c: &AttitudeCoefficients,
    x: &Vector6<f64>,
    _torques: &Vector3<f64>,
) -> (Matrix6<f64>, Matrix6x3<f64>) {
    let (roll_rate, pitch_rate, yaw_rate) = (x[1], x[3], x[5]);
    let mut a = Matrix6::zeros();
    a[(0, 1)] = 1.0;
    a[(2, 3)] = 1.0;
    a[(4, 5)] = 1.0;
    // φ̈ = a1 θ̇ ψ̇ + b1 U2
    a[(1, 3)] = c.a1 * yaw_rate;
    a[(1, 5)] = c.a1 * pitch_rate;
    // θ̈ = a3 φ̇ ψ̇ + b2 U3
    a[(3, 1)] = c.a3 * yaw_rate;
    a[(3, 5)] = c.a3 * roll_rate;
    // ψ̈ = a5 φ̇ θ̇ + b3 U4
    a[(5, 1)] = c.a5 * pitch_rate;
    a[(5, 3)] = c.a5 * roll_rate;
    let mut b = Matrix6x3::zeros();
    b[(1, 0)] = c.b1;
    b[(3, 1)] = c.b2;
    b[(5, 2)] = c.b3;
    (a, b)
}

/// `(A, B)` of the attitude model linearised at rest (all rates zero): three
/// decoupled double integrators with gains 1/I.
pub fn hover_linearisation(c: &AttitudeCoefficients) -> (Matrix6<f64>, Matrix6x3<f64>) {
    attitude_jacobians(c, &Vector6::zeros(), &Vector3::zeros())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobians_match_finite_differences() {
        let c = AttitudeCoefficients::new(&VehicleParams {
            inertia_kg_m2: [0.02, 0.03, 0.05],
            ..Default::default()
        });
        let x = Vector6::new(0.1, 0.5, -0.2, -0.7, 0.3, 1.1);
        let u = Vector3::new(0.2, -0.1, 0.05);
        let (a, b) = attitude_jacobians(&c, &x, &u);
        let h = 1e-6;
        for j in 0..6 {
            let mut xp = x;
            xp[j] += h;
            let mut xm = x;
            xm[j] -= h;
            let col = (attitude_dynamics(&c, &xp, &u) - attitude_dynamics(&c, &xm, &u)) / (2.0 * h);
            assert!((col - a.column(j)).norm() < 1e-7, "column {j}");
        }
        for j in 0..3 {
            let mut up = u;
            up[j] += h;
            let mut um = u;
            um[j] -= h;
            let col = (attitude_dynamics(&c, &x, &up) - attitude_dynamics(&c, &x, &um)) / (2.0 * h);
            assert!((col - b.column(j)).norm() < 1e-6, "input column {j}");
        }
    }

    #[test]
    fn input_gain_is_one_over_inertia() {
        // docs/thesis.md, 'Corrections': eq. 3.37 writes l/I, but U2..U4 already contain l.
        let v = VehicleParams::default();
        let c = AttitudeCoefficients::new(&v);
        let acc = c.angular_acceleration([0.0; 3], [1.0, 1.0, 1.0], 0.0);
        assert!((acc[0] - 1.0 / v.inertia_kg_m2[0]).abs() < 1e-12);
        assert!((acc[2] - 1.0 / v.inertia_kg_m2[2]).abs() < 1e-12);
    }
}
