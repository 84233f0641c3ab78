//! Feedback linearisation + LMPC (thesis §4.2.2; docs/thesis.md, 'FBL+LMPC'
//! and 'Corrections').
//!
//! The map of the corrected eq. 4.49,
//! U2 = (v1 − a1·θ̇ψ̇)/b1, U3 = (v2 − a3·φ̇ψ̇)/b2, U4 = (v3 − a5·φ̇θ̇)/b3,
//! turns each axis of the attitude model into a double integrator in the
//! virtual input v (eq. 4.47). The velocity-form LMPC of [`crate::lmpc`]
//! runs on that integrator; its v is mapped back to torques and clipped to
//! the torque limits.
//!
//! Anti-windup: the previous input of the Δv formulation is rebuilt from the
//! torques *really applied* over the last interval, never taken from what
//! the QP asked for: v(k−1) = c(k−1) + b·U_applied(k−1), with c the coupling
//! a·(rate products) at the rates of tick k−1, where U(k−1) was computed.
//! Unclipped, that is exactly the v the QP chose, so the Δv model sees only
//! the cancellation's residual. Rebuilding it with the *current* rates
//! instead would count the coupling's change over the sample as a move of
//! v: the cancellation then drops out of U(k) = U(k−1) + Δv/b and the
//! controller is algebraically the LMPC (the velocity form rejects the
//! coupling as a disturbance, one sample late). The current rates are used
//! only when this controller did not see tick k−1 (first step, after a swap).
//!
//! Torque limits (`input_limits`): with `clip` (the thesis) the QP knows no
//! input limits and the torques are clipped after mapping back. With
//! `state-dependent` the QP bounds v by the torque limits mapped through the
//! coupling at the current rates, so its first move respects the torque
//! limits exactly; later moves keep the same bounds, an approximation (the
//! rates they would meet are not known in a linear QP).
//!
//! Rotor limits (`rotor_limits = "coupled"`): the rows 0 ≤ ωᵢ² ≤ ωmax² on U
//! of the LMPC enter through the same map at the current rates,
//! U = D(v − c − d) with D = diag(1/b): lo + G·D(c + d) ≤ G·D·v ≤
//! hi + G·D(c + d). Exact for the first move, the same approximation as the
//! boxes for later ones. The boxes come with them (as `state-dependent`),
//! whatever `input_limits` says: a QP that knows the rotors knows the torques.
//!
//! Offset-free prediction (`offset_free = true`): the estimate's
//! angular-acceleration disturbance d is cancelled in the map as the
//! coupling is, U = (v − c − d)/b, and counted in
//! v(k−1) = c(k−1) + d(k−1) + b·U_applied(k−1), so the double integrator
//! in v stays the model of what the plant does.
//!
//! Units of R: a weight on Δv is per (rad/s²)², one on Δu per (N·m)², and
//! Δv = b·Δu (b = 1/I). By default (`fbl_r_units = "torque"`) the
//! scenario's r is read as a weight on torque moves and applied to Δv as
//! r/b², so the same numbers mean the same thing for LMPC and FBL+LMPC: at
//! hover the two then minimise the same cost, and what differs is the
//! cancellation of the coupling. `fbl_r_units = "virtual"` applies r to Δv
//! literally, as the thesis did; that is a b² ≈ 2000 (roll, pitch) and
//! ≈ 1260 (yaw) times heavier move penalty in physical terms, and a much
//! slower controller.

use crate::lmpc::{InputBounds, InputRows, VelocityFormMpc};
use crate::mpc::{Limits, applied_torques, attitude_state, disturbance, reference};
use crate::{AttitudeController, ControlError, ControlOutput};
use nalgebra::{Matrix3, Matrix4x3, Matrix6, Matrix6x3, Vector3};
use quadmpc_model::AttitudeCoefficients;
use shared_types::scenario::{FblInputLimits, FblWeightUnits, MpcSettings, RotorLimits};
use shared_types::{AttitudeCommand, ControllerKind, StateEstimate, VehicleParams};

/// Torques `[U2, U3, U4]` that give the angular accelerations `v` at the
/// Euler rates `rates` (corrected eq. 4.49, ωr = 0 as in the prediction model).
pub fn fbl_torques(c: &AttitudeCoefficients, v: [f64; 3], rates: [f64; 3]) -> [f64; 3] {
    let coupling = c.angular_acceleration(rates, [0.0; 3], 0.0);
    let b = [c.b1, c.b2, c.b3];
    [0, 1, 2].map(|i| (v[i] - coupling[i]) / b[i])
}

pub struct FblLmpc {
    mpc: VelocityFormMpc,
    settings: MpcSettings,
    coeffs: AttitudeCoefficients,
    gains: Vector3<f64>,
    limits: Limits,
    /// `(tick, Euler rates, d)` of the last step.
    last: Option<(u64, [f64; 3], Vector3<f64>)>,
}

impl FblLmpc {
    pub fn new(settings: &MpcSettings, vehicle: &VehicleParams) -> Result<Self, ControlError> {
        Self::with_coefficients(settings, vehicle, AttitudeCoefficients::new(vehicle))
    }

    /// The controller on coefficients `coeffs` (b1..b3 and a1..a5 of
    /// another inertia than `vehicle`'s, e.g. an estimate of it); the
    /// torque and rotor limits stay `vehicle`'s.
    pub fn with_coefficients(
        settings: &MpcSettings,
        vehicle: &VehicleParams,
        coeffs: AttitudeCoefficients,
    ) -> Result<Self, ControlError> {
        let limits = Limits::new(vehicle);
        Ok(Self {
            mpc: Self::qp(settings, &coeffs, &limits)?,
            settings: settings.clone(),
            gains: Vector3::new(coeffs.b1, coeffs.b2, coeffs.b3),
            coeffs,
            limits,
            last: None,
        })
    }

    /// Replaces the coefficients: the map from then on, and in the QP
    /// what depends on b, in place (its weights on Δv with `fbl_r_units =
    /// "torque"`, its rotor rows): the P and A [`Self::with_coefficients`]
    /// would build. The model in v (double integrators) does not depend on
    /// the coefficients, so the memory of the last step (x(k−1), the rates
    /// and d of tick k−1) stays valid and is kept: the next step is the one
    /// of a controller that had these coefficients all along. Gains that
    /// are not finite and non-zero are refused, the coefficients unchanged.
    pub fn set_coefficients(&mut self, coeffs: AttitudeCoefficients) -> Result<(), ControlError> {
        let gains = Vector3::new(coeffs.b1, coeffs.b2, coeffs.b3);
        if !gains.iter().all(|g| g.is_finite() && *g != 0.0) {
            return Err(ControlError::Settings(format!(
                "input gains {gains:?} are not finite and non-zero"
            )));
        }
        let r = (self.settings.fbl_r_units == FblWeightUnits::Torque)
            .then(|| move_weights(&self.settings, &gains));
        let coupled = coupled_rows(&self.settings, &self.limits, &gains);
        self.mpc.set_weights_and_rows(r, coupled);
        self.gains = gains;
        self.coeffs = coeffs;
        Ok(())
    }

    /// The coefficients the map uses.
    pub fn coefficients(&self) -> &AttitudeCoefficients {
        &self.coeffs
    }

    /// The velocity-form LMPC on the double integrators in v (eq. 4.47).
    fn qp(
        settings: &MpcSettings,
        coeffs: &AttitudeCoefficients,
        limits: &Limits,
    ) -> Result<VelocityFormMpc, ControlError> {
        let gains = Vector3::new(coeffs.b1, coeffs.b2, coeffs.b3);
        let mut a = Matrix6::zeros();
        let mut b = Matrix6x3::zeros();
        for axis in 0..3 {
            a[(2 * axis, 2 * axis + 1)] = 1.0;
            b[(2 * axis + 1, axis)] = 1.0;
        }
        let coupled = coupled_rows(settings, limits, &gains);
        let rows = InputRows {
            boxes: coupled.is_some() || settings.input_limits == FblInputLimits::StateDependent,
            coupled,
        };
        VelocityFormMpc::new(
            (&a, &b, None),
            settings,
            move_weights(settings, &gains),
            rows,
        )
    }

    /// Bounds on v: the torque limits (and the rotor rows) mapped through
    /// U = D(v − shift) at the current rates, shift = c + d.
    fn bounds(&self, shift: &Vector3<f64>, thrust_n: f64) -> InputBounds {
        let reach = self.gains.component_mul(&self.limits.torque);
        let mut bounds = InputBounds::boxes(shift - reach, shift + reach);
        if self.settings.rotor_limits == RotorLimits::Coupled {
            let (lo, hi) = self.limits.rotors.bounds(thrust_n);
            let g_shift = self.limits.rotors.torque * torque_per_v(&self.gains) * shift;
            bounds.coupled_lower = lo + g_shift;
            bounds.coupled_upper = hi + g_shift;
        }
        bounds
    }
}

/// The weights on Δv (docs/thesis.md, 'FBL+LMPC': units of R).
fn move_weights(settings: &MpcSettings, gains: &Vector3<f64>) -> [f64; 3] {
    match settings.fbl_r_units {
        FblWeightUnits::Torque => [0, 1, 2].map(|i| settings.r[i] / (gains[i] * gains[i])),
        FblWeightUnits::Virtual => settings.r,
    }
}

/// G·D of the rotor rows on v, with `rotor_limits = "coupled"`.
fn coupled_rows(
    settings: &MpcSettings,
    limits: &Limits,
    gains: &Vector3<f64>,
) -> Option<Matrix4x3<f64>> {
    (settings.rotor_limits == RotorLimits::Coupled)
        .then(|| limits.rotors.torque * torque_per_v(gains))
}

/// D = diag(1/b): torque per unit of v.
fn torque_per_v(gains: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_diagonal(&gains.map(|g| 1.0 / g))
}

impl AttitudeController for FblLmpc {
    fn kind(&self) -> ControllerKind {
        ControllerKind::FblLmpc
    }

    fn step(&mut self, cmd: &AttitudeCommand, est: &StateEstimate) -> ControlOutput {
        let rates = est.euler_rates;
        let coupling_at = |r| Vector3::from(self.coeffs.angular_acceleration(r, [0.0; 3], 0.0));
        let coupling = coupling_at(rates);
        let offset_free = self.settings.offset_free;
        let d = if offset_free {
            disturbance(est)
        } else {
            Vector3::zeros()
        };
        let (prev_rates, d_prev) = match self.last {
            Some((t, r, dp)) if est.stamp.tick == t.wrapping_add(1) => (r, dp),
            _ => (rates, d),
        };
        self.last = rates
            .iter()
            .all(|r| r.is_finite())
            .then_some((est.stamp.tick, rates, d));
        let mut v_prev = coupling_at(prev_rates) + self.gains.component_mul(&applied_torques(est));
        // The coupling and d are what U must cancel; with offset_free off
        // d is not added at all, so nothing changes by a rounding.
        let mut shift = coupling;
        if offset_free {
            v_prev += d_prev;
            shift += d;
        }
        let bounds = self.bounds(&shift, self.limits.thrust(cmd));
        let (v, status, iterations) = self.mpc.step(
            est.stamp.tick,
            &attitude_state(est),
            (&v_prev, &Vector3::zeros()),
            &reference(cmd),
            &bounds,
        );
        let v = if offset_free { v - d } else { v };
        let u = fbl_torques(&self.coeffs, v.into(), rates);
        self.limits
            .output(cmd, &Vector3::from(u), status, iterations)
    }
    fn qp_solves(&self) -> crate::qp::QpSolves {
        self.mpc.qp_solves()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_qp_on_the_double_integrators_splits_by_axis() {
        for input_limits in [FblInputLimits::Clip, FblInputLimits::StateDependent] {
            let s = MpcSettings {
                input_limits,
                ..MpcSettings::default()
            };
            let fbl = FblLmpc::new(&s, &VehicleParams::default()).unwrap();
            assert_eq!(fbl.mpc.qp_blocks(), 3, "{input_limits:?}");
        }
    }

    #[test]
    fn coupled_rotor_limits_make_one_qp_of_the_three_axes() {
        for input_limits in [FblInputLimits::Clip, FblInputLimits::StateDependent] {
            let s = MpcSettings {
                rotor_limits: RotorLimits::Coupled,
                input_limits,
                ..MpcSettings::default()
            };
            let fbl = FblLmpc::new(&s, &VehicleParams::default()).unwrap();
            assert_eq!(fbl.mpc.qp_blocks(), 1, "{input_limits:?}");
        }
    }
}
