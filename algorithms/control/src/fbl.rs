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
//! Units of R: a weight on Δv is per (rad/s²)², one on Δu per (N·m)², and
//! Δv = b·Δu (b = 1/I). By default (`fbl_r_units = "torque"`) the
//! scenario's r is read as a weight on torque moves and applied to Δv as
//! r/b², so the same numbers mean the same thing for LMPC and FBL+LMPC: at
//! hover the two then minimise the same cost, and what differs is the
//! cancellation of the coupling. `fbl_r_units = "virtual"` applies r to Δv
//! literally, as the thesis did; that is a b² ≈ 2000 (roll, pitch) and
//! ≈ 1260 (yaw) times heavier move penalty in physical terms, and a much
//! slower controller.

use crate::lmpc::{InputBounds, VelocityFormMpc};
use crate::mpc::{Limits, applied_torques, attitude_state, reference};
use crate::{AttitudeController, ControlError, ControlOutput};
use nalgebra::{Matrix6, Matrix6x3, Vector3};
use quadmpc_model::AttitudeCoefficients;
use shared_types::scenario::{FblInputLimits, FblWeightUnits, MpcSettings};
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
    coeffs: AttitudeCoefficients,
    gains: Vector3<f64>,
    limits: Limits,
    input_limits: FblInputLimits,
    /// `(tick, Euler rates)` of the last step.
    last: Option<(u64, [f64; 3])>,
}

impl FblLmpc {
    pub fn new(settings: &MpcSettings, vehicle: &VehicleParams) -> Result<Self, ControlError> {
        let coeffs = AttitudeCoefficients::new(vehicle);
        let gains = Vector3::new(coeffs.b1, coeffs.b2, coeffs.b3);
        // Eq. 4.47: three double integrators with unit gain.
        let mut a = Matrix6::zeros();
        let mut b = Matrix6x3::zeros();
        for axis in 0..3 {
            a[(2 * axis, 2 * axis + 1)] = 1.0;
            b[(2 * axis + 1, axis)] = 1.0;
        }
        let r = match settings.fbl_r_units {
            FblWeightUnits::Torque => [0, 1, 2].map(|i| settings.r[i] / (gains[i] * gains[i])),
            FblWeightUnits::Virtual => settings.r,
        };
        let input_rows = settings.input_limits == FblInputLimits::StateDependent;
        Ok(Self {
            mpc: VelocityFormMpc::new(&a, &b, settings, r, input_rows)?,
            coeffs,
            gains,
            limits: Limits::new(vehicle),
            input_limits: settings.input_limits,
            last: None,
        })
    }
}

impl AttitudeController for FblLmpc {
    fn kind(&self) -> ControllerKind {
        ControllerKind::FblLmpc
    }

    fn step(&mut self, cmd: &AttitudeCommand, est: &StateEstimate) -> ControlOutput {
        let rates = est.euler_rates;
        let coupling_at = |r| Vector3::from(self.coeffs.angular_acceleration(r, [0.0; 3], 0.0));
        let coupling = coupling_at(rates);
        let prev_rates = match self.last {
            Some((t, r)) if est.stamp.tick == t.wrapping_add(1) => r,
            _ => rates,
        };
        self.last = rates
            .iter()
            .all(|r| r.is_finite())
            .then_some((est.stamp.tick, rates));
        let v_prev = coupling_at(prev_rates) + self.gains.component_mul(&applied_torques(est));
        let bounds = match self.input_limits {
            FblInputLimits::StateDependent => {
                let reach = self.gains.component_mul(&self.limits.torque);
                InputBounds {
                    lower: coupling - reach,
                    upper: coupling + reach,
                }
            }
            // Unused: the QP has no input rows.
            FblInputLimits::Clip => InputBounds {
                lower: Vector3::zeros(),
                upper: Vector3::zeros(),
            },
        };
        let (v, status, iterations) = self.mpc.step(
            est.stamp.tick,
            &attitude_state(est),
            &v_prev,
            &reference(cmd),
            &bounds,
        );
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
}
