//! The models the NMPC predicts the attitude with (`prediction`;
//! docs/controllers.md, 'NMPC on the rigid-body model'), each a right-hand
//! side with its exact Jacobians, and one RK4 step of either with the
//! Jacobians chained through its stages.
//!
//! Both keep the thesis's interleaved state order, angles in rows 0, 2, 4
//! and their rates beside them, so the cost, the angle rows and the
//! sensitivities do not depend on the model: `[φ, φ̇, θ, θ̇, ψ, ψ̇]` for the
//! thesis's model, `[φ, p, θ, q, ψ, r]` (body rates) for the rigid body.

use crate::mpc::{attitude_state, disturbance_input};
use nalgebra::{Matrix3, Matrix6, Matrix6x3, Vector3, Vector6};
use quadmpc_model::{
    AttitudeCoefficients, RigidBody, attitude_dynamics, attitude_jacobians, body_rate_matrix,
};
use shared_types::scenario::NmpcPrediction;
use shared_types::{StateEstimate, VehicleParams};

/// A prediction model ẋ = f(x, u), u = `[U2, U3, U4]`.
pub trait AttitudeModel {
    /// `(f(x, u), ∂f/∂x, ∂f/∂u)`.
    fn linearise(
        &self,
        x: &Vector6<f64>,
        u: &Vector3<f64>,
    ) -> (Vector6<f64>, Matrix6<f64>, Matrix6x3<f64>);
}

/// The thesis's f1 (eq. 3.38, ωr = 0): Euler rates under Euler's equations.
impl AttitudeModel for AttitudeCoefficients {
    fn linearise(
        &self,
        x: &Vector6<f64>,
        u: &Vector3<f64>,
    ) -> (Vector6<f64>, Matrix6<f64>, Matrix6x3<f64>) {
        let (a, b) = attitude_jacobians(self, x, u);
        (attitude_dynamics(self, x, u), a, b)
    }
}

/// The rigid body the full plant integrates, `[φ, p, θ, q, ψ, r]`:
/// η̇ = T(φ, θ)·ω and ω̇ = I⁻¹(τ − Kr·η̇ − ω × Iω), the rotors' gyroscopic
/// term at ωr = 0 as in the thesis's prediction (Ir = 0 for this vehicle).
#[derive(Debug, Clone, Copy)]
pub struct RigidBodyModel(pub RigidBody);

impl RigidBodyModel {
    /// T (eq. 3.2, [`quadmpc_model::euler_rate_matrix`]) and its partial
    /// derivatives in φ and θ, from one evaluation of the trigonometry.
    fn euler_rate_matrices(roll: f64, pitch: f64) -> [Matrix3<f64>; 3] {
        let (sr, cr) = roll.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (tp, sec) = (sp / cp, 1.0 / cp);
        let t = Matrix3::new(1.0, sr * tp, cr * tp, 0.0, cr, -sr, 0.0, sr * sec, cr * sec);
        let t_roll = Matrix3::new(
            0.0,
            cr * tp,
            -sr * tp,
            0.0,
            -sr,
            -cr,
            0.0,
            cr * sec,
            -sr * sec,
        );
        let sec2 = sec * sec;
        let t_pitch = Matrix3::new(
            0.0,
            sr * sec2,
            cr * sec2,
            0.0,
            0.0,
            0.0,
            0.0,
            sr * tp * sec,
            cr * tp * sec,
        );
        [t, t_roll, t_pitch]
    }
}

impl AttitudeModel for RigidBodyModel {
    fn linearise(
        &self,
        x: &Vector6<f64>,
        u: &Vector3<f64>,
    ) -> (Vector6<f64>, Matrix6<f64>, Matrix6x3<f64>) {
        let body = &self.0;
        let (inertia, kr) = (&body.inertia_kg_m2, &body.drag_moment_nm_s_rad);
        let w = Vector3::new(x[1], x[3], x[5]);
        let [t, t_roll, t_pitch] = Self::euler_rate_matrices(x[0], x[2]);
        let euler_rates = t * w;
        let w_dot = body.body_rate_derivative(&w, &euler_rates, u, 0.0, None);
        // ∂(−ω × Iω)/∂ω: row i is (I_j − I_k)·ω_j·ω_k (i, j, k cyclic)
        // differentiated in each rate.
        let (ix, iy, iz) = (inertia.x, inertia.y, inertia.z);
        let coupling = Matrix3::new(
            0.0,
            w.z * (iy - iz),
            w.y * (iy - iz),
            w.z * (iz - ix),
            0.0,
            w.x * (iz - ix),
            w.y * (ix - iy),
            w.x * (ix - iy),
            0.0,
        );
        let mut f = Vector6::zeros();
        let mut a = Matrix6::zeros();
        let mut b = Matrix6x3::zeros();
        for i in 0..3 {
            f[2 * i] = euler_rates[i];
            f[2 * i + 1] = w_dot[i];
            for j in 0..3 {
                a[(2 * i, 2 * j + 1)] = t[(i, j)];
                a[(2 * i + 1, 2 * j + 1)] = (coupling[(i, j)] - kr[i] * t[(i, j)]) / inertia[i];
            }
            b[(2 * i + 1, i)] = 1.0 / inertia[i];
        }
        // φ and θ enter through T (η̇, and the drag on it); ψ enters neither.
        for (col, t_angle) in [(0, t_roll), (2, t_pitch)] {
            let d_rates = t_angle * w;
            for i in 0..3 {
                a[(2 * i, col)] = d_rates[i];
                a[(2 * i + 1, col)] = -kr[i] * d_rates[i] / inertia[i];
            }
        }
        (f, a, b)
    }
}

/// The model of one NMPC, as its `prediction` setting says.
#[derive(Debug, Clone, Copy)]
pub enum Prediction {
    Thesis(AttitudeCoefficients),
    RigidBody(RigidBodyModel),
}

impl Prediction {
    pub fn new(kind: NmpcPrediction, vehicle: &VehicleParams) -> Self {
        match kind {
            NmpcPrediction::Thesis => Self::Thesis(AttitudeCoefficients::new(vehicle)),
            NmpcPrediction::RigidBody => Self::RigidBody(RigidBodyModel(RigidBody::new(vehicle))),
        }
    }

    /// The model's state at the estimate: the rigid body's rates are body
    /// rates, ω = T⁻¹·η̇.
    pub fn state(&self, est: &StateEstimate) -> Vector6<f64> {
        let mut x = attitude_state(est);
        if let Self::RigidBody(_) = self {
            let w = body_rate_matrix(x[0], x[2]) * Vector3::new(x[1], x[3], x[5]);
            (x[1], x[3], x[5]) = (w.x, w.y, w.z);
        }
        x
    }

    /// E·d of the estimate's Euler-angle acceleration disturbance d, held
    /// over the horizon. In body rates it is T⁻¹·d (ω̇ = T⁻¹η̈ + (d/dt T⁻¹)·η̇),
    /// taken at the current attitude `x0`.
    pub fn disturbance(&self, x0: &Vector6<f64>, d: &Vector3<f64>) -> Vector6<f64> {
        match self {
            Self::Thesis(_) => disturbance_input() * d,
            Self::RigidBody(_) => disturbance_input() * (body_rate_matrix(x0[0], x0[2]) * d),
        }
    }
}

impl AttitudeModel for Prediction {
    fn linearise(
        &self,
        x: &Vector6<f64>,
        u: &Vector3<f64>,
    ) -> (Vector6<f64>, Matrix6<f64>, Matrix6x3<f64>) {
        match self {
            Self::Thesis(c) => c.linearise(x, u),
            Self::RigidBody(m) => m.linearise(x, u),
        }
    }
}

/// One RK4 step of `model` over `h` with the torques held, and its exact
/// Jacobians `(x⁺, ∂x⁺/∂x, ∂x⁺/∂u)`.
pub fn rk4_with_jacobians<M: AttitudeModel>(
    model: &M,
    x: &Vector6<f64>,
    u: &Vector3<f64>,
    h: f64,
) -> (Vector6<f64>, Matrix6<f64>, Matrix6x3<f64>) {
    rk4_disturbed(model, x, u, None, h)
}

/// [`rk4_with_jacobians`] with a constant acceleration `e_d` (E·d, state
/// units per s) added to the model; the Jacobians do not depend on it.
pub(super) fn rk4_disturbed<M: AttitudeModel>(
    model: &M,
    x: &Vector6<f64>,
    u: &Vector3<f64>,
    e_d: Option<&Vector6<f64>>,
    h: f64,
) -> (Vector6<f64>, Matrix6<f64>, Matrix6x3<f64>) {
    let stage = |s: &Vector6<f64>| {
        let (f, a, b) = model.linearise(s, u);
        match e_d {
            Some(e_d) => (f + e_d, a, b),
            None => (f, a, b),
        }
    };
    let eye = Matrix6::identity();
    let (k1, a1, b1) = stage(x);
    let (k2, a2, b2) = stage(&(x + k1 * (h / 2.0)));
    let (k3, a3, b3) = stage(&(x + k2 * (h / 2.0)));
    let (k4, a4, b4) = stage(&(x + k3 * h));
    // kᵢ depends on x and u through its stage point: chain rule stage by stage.
    let k2x = a2 * (eye + a1 * (h / 2.0));
    let k2u = a2 * b1 * (h / 2.0) + b2;
    let k3x = a3 * (eye + k2x * (h / 2.0));
    let k3u = a3 * k2u * (h / 2.0) + b3;
    let k4x = a4 * (eye + k3x * h);
    let k4u = a4 * k3u * h + b4;
    let w = h / 6.0;
    (
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * w,
        eye + (a1 + k2x * 2.0 + k3x * 2.0 + k4x) * w,
        (b1 + k2u * 2.0 + k3u * 2.0 + k4u) * w,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadmpc_model::{euler_rate_matrix, rk4_step};

    fn vehicle() -> VehicleParams {
        VehicleParams {
            inertia_kg_m2: [0.02, 0.03, 0.05],
            drag_moment_nm_s_rad: [0.01, 0.02, 0.03],
            ..Default::default()
        }
    }

    /// The RK4 step is the model's own (`rk4_step`) and its Jacobians match
    /// central differences of it.
    fn assert_rk4_jacobians_exact(model: &Prediction) {
        let x = Vector6::new(0.9, 1.5, -0.7, -2.0, 0.4, 3.0);
        let u = Vector3::new(0.3, -0.2, 0.05);
        let h = 0.1;
        let (xn, a, b) = rk4_with_jacobians(model, &x, &u, h);
        let step = |x: &Vector6<f64>, u: &Vector3<f64>| rk4_step(|s| model.linearise(s, u).0, x, h);
        assert!(
            (xn - step(&x, &u)).norm() < 1e-14,
            "{model:?}: not the model's RK4 step"
        );
        let d = 1e-6;
        for j in 0..6 {
            let e = Vector6::from_fn(|i, _| if i == j { d } else { 0.0 });
            let col = (step(&(x + e), &u) - step(&(x - e), &u)) / (2.0 * d);
            assert!(
                (col - a.column(j)).norm() < 1e-8,
                "{model:?}: ∂x⁺/∂x column {j}"
            );
        }
        for j in 0..3 {
            let e = Vector3::from_fn(|i, _| if i == j { d } else { 0.0 });
            let col = (step(&x, &(u + e)) - step(&x, &(u - e))) / (2.0 * d);
            assert!(
                (col - b.column(j)).norm() < 1e-8,
                "{model:?}: ∂x⁺/∂u column {j}"
            );
        }
    }

    #[test]
    fn rk4_jacobians_are_exact_for_both_models() {
        for kind in [NmpcPrediction::Thesis, NmpcPrediction::RigidBody] {
            assert_rk4_jacobians_exact(&Prediction::new(kind, &vehicle()));
        }
    }

    #[test]
    fn the_thesis_prediction_is_the_thesis_model() {
        let c = AttitudeCoefficients::new(&vehicle());
        let (x, u) = (
            Vector6::new(0.9, 1.5, -0.7, -2.0, 0.4, 3.0),
            Vector3::new(0.3, -0.2, 0.05),
        );
        assert_eq!(
            Prediction::Thesis(c).linearise(&x, &u).0,
            attitude_dynamics(&c, &x, &u)
        );
    }

    #[test]
    fn the_rigid_body_uses_the_plants_euler_rate_matrix() {
        let [t, ..] = RigidBodyModel::euler_rate_matrices(0.9, -1.2);
        assert!((t - euler_rate_matrix(0.9, -1.2)).norm() < 1e-14);
    }

    #[test]
    fn the_rigid_body_state_holds_body_rates() {
        let model = Prediction::new(NmpcPrediction::RigidBody, &vehicle());
        let est = StateEstimate {
            attitude: [0.8, -0.6, 2.0],
            euler_rates: [0.5, -1.0, 1.5],
            ..Default::default()
        };
        let x = model.state(&est);
        let rates = euler_rate_matrix(0.8, -0.6) * Vector3::new(x[1], x[3], x[5]);
        assert!((rates - Vector3::from(est.euler_rates)).norm() < 1e-14);
        assert_eq!([x[0], x[2], x[4]], est.attitude);
    }
}
