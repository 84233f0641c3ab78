//! The permanent fallback attitude controller: a PD on each axis.
//!
//! It flies whenever no MPC answers (the plant's safety path) and lets the
//! flight core be tested without any MPC. Each axis is treated as the double
//! integrator I·η̈ = U and placed at natural frequency ωn and damping ζ:
//! U = I·(ωn²·e − 2ζωn·η̇), clamped to the torque limits. Coupling terms are
//! ignored on purpose: it must be simple enough to trust.

use crate::{AttitudeController, ControlOutput};
use shared_types::scenario::FallbackSettings;
use shared_types::{AttitudeCommand, ControllerKind, SolveStatus, StateEstimate, VehicleParams};
use std::f64::consts::{PI, TAU};

#[derive(Debug, Clone)]
pub struct FallbackPd {
    inertia: [f64; 3],
    kp: f64,
    kd: f64,
    torque_limits: [f64; 3],
    max_thrust: f64,
}

impl FallbackPd {
    pub fn new(settings: &FallbackSettings, vehicle: &VehicleParams) -> Self {
        let wn = settings.bandwidth_rad_s;
        Self {
            inertia: vehicle.inertia_kg_m2,
            kp: wn * wn,
            kd: 2.0 * settings.damping * wn,
            torque_limits: vehicle.torque_limits_nm(),
            max_thrust: vehicle.max_thrust_n(),
        }
    }
}

/// Angle difference wrapped into [−π, π): the short way round for yaw.
fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

impl AttitudeController for FallbackPd {
    fn kind(&self) -> ControllerKind {
        ControllerKind::FallbackPd
    }

    fn step(&mut self, cmd: &AttitudeCommand, est: &StateEstimate) -> ControlOutput {
        let reference = [cmd.roll, cmd.pitch, cmd.yaw];
        let mut u = [cmd.thrust.clamp(0.0, self.max_thrust), 0.0, 0.0, 0.0];
        for i in 0..3 {
            let e = wrap(reference[i] - est.attitude[i]);
            let torque = self.inertia[i] * (self.kp * e - self.kd * est.euler_rates[i]);
            u[i + 1] = torque.clamp(-self.torque_limits[i], self.torque_limits[i]);
        }
        ControlOutput {
            u,
            status: SolveStatus::Solved,
            iterations: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadmpc_model::Plant;
    use shared_types::VehicleState;
    use shared_types::scenario::PlantModel;

    fn pd() -> FallbackPd {
        FallbackPd::new(&FallbackSettings::default(), &VehicleParams::default())
    }

    fn command(roll: f64, pitch: f64, yaw: f64) -> AttitudeCommand {
        AttitudeCommand {
            thrust: VehicleParams::default().weight_n(),
            roll,
            pitch,
            yaw,
            ..Default::default()
        }
    }

    #[test]
    fn torques_push_towards_the_reference_and_damp_the_rates() {
        let mut c = pd();
        let out = c.step(&command(0.05, -0.05, 0.02), &StateEstimate::default());
        assert!(
            out.u[1] > 0.0 && out.u[2] < 0.0 && out.u[3] > 0.0,
            "{out:?}"
        );
        assert_eq!(out.u[0], VehicleParams::default().weight_n());
        // Known value: Ixx·ωn²·e with ωn = 12.
        assert!((out.u[1] - 2.217e-2 * 144.0 * 0.05).abs() < 1e-12);
        let moving = StateEstimate {
            euler_rates: [1.0, 0.0, 0.0],
            ..Default::default()
        };
        let out = c.step(&command(0.0, 0.0, 0.0), &moving);
        assert!(
            (out.u[1] + 2.217e-2 * 2.0 * 0.9 * 12.0).abs() < 1e-12,
            "{out:?}"
        );
    }

    #[test]
    fn torques_and_thrust_stay_within_the_limits() {
        let v = VehicleParams::default();
        let limits = v.torque_limits_nm();
        let mut c = pd();
        let out = c.step(&command(1.4, -1.4, 2.0), &StateEstimate::default());
        assert_eq!(
            [out.u[1], out.u[2], out.u[3]],
            [limits[0], -limits[1], limits[2]]
        );
        let mut big = command(0.0, 0.0, 0.0);
        big.thrust = 1e3;
        assert_eq!(
            c.step(&big, &StateEstimate::default()).u[0],
            v.max_thrust_n()
        );
    }

    #[test]
    fn yaw_error_takes_the_short_way_round() {
        let est = StateEstimate {
            attitude: [0.0, 0.0, -3.1],
            ..Default::default()
        };
        let out = pd().step(&command(0.0, 0.0, 3.1), &est);
        // 3.1 − (−3.1) = 6.2 rad the long way; the short way is −0.083 rad.
        assert!(out.u[3] < 0.0, "{out:?}");
        assert!((wrap(6.2) - (6.2 - TAU)).abs() < 1e-12);
    }

    #[test]
    fn closed_loop_settles_a_step_on_the_thesis_plant() {
        // 0.3 rad on each axis, well inside the torque limits' linear range for
        // the small-angle design; flown on the nonlinear plant at Ts = 0.01 s.
        let v = VehicleParams::default();
        let mut plant = Plant::new(PlantModel::Thesis, &v, 0.001, true).with_state(&VehicleState {
            rotor_rpm: [v.hover_rpm(); 4],
            ..Default::default()
        });
        let mut c = pd();
        let cmd = command(0.3, -0.3, 0.3);
        let mut peak = [0.0f64; 3];
        for _ in 0..300 {
            let s = plant.state();
            let est = StateEstimate {
                attitude: s.attitude,
                euler_rates: s.euler_rates,
                ..Default::default()
            };
            let out = c.step(&cmd, &est);
            plant.advance(out.u, 0.01);
            for (p, a) in peak.iter_mut().zip(s.attitude) {
                *p = p.max(a.abs());
            }
        }
        let s = plant.state();
        for (i, r) in [0.3, -0.3, 0.3].iter().enumerate() {
            assert!(
                (s.attitude[i] - r).abs() < 0.006,
                "axis {i}: {:?}",
                s.attitude
            );
            // ζ = 0.9 overshoots by 0.15 % in theory; allow for the sampling.
            assert!(peak[i] < 0.3 * 1.05, "axis {i} peak {}", peak[i]);
        }
    }
}
