//! The position loop (thesis §4.3; docs/thesis.md, 'Position loop'): the
//! outer loop shared by every attitude controller.
//!
//! Each axis is a cascade of two PIDs. The outer PID (the thesis's PID-1)
//! turns the position error into a speed reference, clamped to
//! `speed_limit_m_s`; the inner PID (PID-2) turns the speed error into
//!
//! - for x and y: a tilt demand in rad, as in the thesis (so its gain tables
//!   keep their meaning), i.e. a horizontal acceleration demand of g·output;
//! - for z: a thrust correction in N on top of the m·g feed-forward.
//!
//! x and y run in the world frame, where the velocities and the feed-forward
//! live; only the resulting acceleration demand is rotated into the yaw frame
//! with the plain yaw rotation [cψ sψ; −sψ cψ] (corrected eq. 4.54),
//! so a change of heading does not spin the integrators' memory. The demand
//! becomes angles by inverting the translational model at hover thrust:
//! a_xψ = g·tan θ, a_yψ = −g·tan φ / cos θ, i.e. positive pitch accelerates
//! towards +x and positive roll towards −y in the yaw frame (docs/conventions.md, 'Frames').
//!
//! D terms act on the measurement (−kd·v for the outer loops, −kd·(filtered
//! acceleration) for the inner ones), so the reference's 0.1 s steps do not
//! kick them. Anti-windup: each integrator is clamped to `integral_limit` and
//! stops integrating while its loop's output is saturated (speed clamp, tilt
//! clamp, thrust limits) in the direction its error pushes.
//!
//! Offset-free (`offset_free`): the estimate's disturbance acceleration d̂
//! (world frame) is what the air or a load adds to the thrust's
//! acceleration, so the loop asks the thrust for the demand minus d̂:
//! a_world − d̂ on x and y before the angles are formed, m·(g + a_ff − d̂_z)
//! on z. The integrators then only hold what d̂ misses. Saturation is judged
//! on the whole demand, so anti-windup stays as it is.
//!
//! The estimator models the thrust's acceleration with the nominal mass, so
//! with a mass estimate m̂ (`set_mass`) its d̂ also holds the thrust error of
//! the wrong mass, U1·R e3·(1/m − 1/m_nominal), which the thrust computed
//! for m̂ already corrects. That part is taken out of d̂ (at the applied U1
//! and the estimated attitude) so the two do not correct the same error twice.

use crate::ControlError;
use nalgebra::Vector3;
use quadmpc_model::rotation;
use shared_types::scenario::{FlightPlan, Pid, PositionGains, PositionSettings};
use shared_types::{AttitudeCommand, Setpoint, Stamp, StateEstimate, VehicleParams};

/// One PID's memory: integral of the error, and a filtered derivative of its
/// measurement where the loop has no measured derivative at hand.
#[derive(Debug, Clone, Copy, Default)]
struct PidState {
    integral: f64,
    last_measurement: Option<f64>,
    rate: f64,
}

impl PidState {
    /// Low-pass filtered backward difference of `measurement`.
    fn differentiate(&mut self, measurement: f64, dt: f64, filter_s: f64) -> f64 {
        if let Some(last) = self.last_measurement {
            let raw = (measurement - last) / dt;
            self.rate += (raw - self.rate) * dt / (filter_s + dt);
        }
        self.last_measurement = Some(measurement);
        self.rate
    }

    /// Conditional integration: integrate unless the output was cut by
    /// `excess` (unclamped − clamped) in the direction the error pushes.
    fn integrate(&mut self, error: f64, excess: f64, dt: f64, limit: f64) {
        if excess * error > 0.0 {
            return;
        }
        self.integral = (self.integral + error * dt).clamp(-limit, limit);
    }
}

fn pid(g: &Pid, error: f64, integral: f64, measurement_rate: f64) -> f64 {
    g.kp * error + g.ki * integral - g.kd * measurement_rate
}

/// Position loop of one flight.
#[derive(Debug, Clone)]
pub struct PositionController {
    gains: PositionGains,
    tilt_limit: f64,
    tilt_compensation: bool,
    feedforward: bool,
    integral_limit: f64,
    speed_limit: f64,
    derivative_filter_s: f64,
    offset_free: bool,
    /// The mass the estimator's model uses, kg.
    nominal_mass: f64,
    mass: f64,
    gravity: f64,
    max_thrust: f64,
    ts: f64,
    /// Outer (position) and inner (speed) PID state per world axis x, y, z.
    outer: [PidState; 3],
    inner: [PidState; 3],
}

impl PositionController {
    /// The position loop of one flight.
    pub fn for_flight(plan: &FlightPlan) -> Result<Self, ControlError> {
        Self::new(
            &plan.position_gains,
            &plan.position,
            plan.position_feedforward,
            &plan.vehicle,
            plan.ts_s(),
        )
    }

    /// `feedforward` is the flight's resolved choice (it overrides
    /// `settings.feedforward`); `ts_s` is the loop's sample time.
    pub fn new(
        gains: &PositionGains,
        settings: &PositionSettings,
        feedforward: bool,
        vehicle: &VehicleParams,
        ts_s: f64,
    ) -> Result<Self, ControlError> {
        if !(ts_s.is_finite() && ts_s > 0.0) {
            return Err(ControlError::Settings(format!(
                "position loop sample time must be > 0, got {ts_s}"
            )));
        }
        if !(settings.tilt_limit_rad > 0.0 && settings.tilt_limit_rad < std::f64::consts::FRAC_PI_2)
        {
            return Err(ControlError::Settings(format!(
                "tilt_limit_rad must be in (0, π/2), got {}",
                settings.tilt_limit_rad
            )));
        }
        Ok(Self {
            gains: *gains,
            tilt_limit: settings.tilt_limit_rad,
            tilt_compensation: settings.tilt_compensation,
            feedforward,
            integral_limit: settings.integral_limit,
            speed_limit: settings.speed_limit_m_s,
            derivative_filter_s: settings.derivative_filter_s,
            offset_free: settings.offset_free,
            nominal_mass: vehicle.mass_kg,
            mass: vehicle.mass_kg,
            gravity: vehicle.gravity_m_s2,
            max_thrust: vehicle.max_thrust_n(),
            ts: ts_s,
            outer: Default::default(),
            inner: Default::default(),
        })
    }

    /// The mass the thrust is computed for from now on, kg (an online
    /// estimate, see [`crate::position_uses_parameter_estimate`]); a
    /// non-positive or non-finite value is ignored.
    pub fn set_mass(&mut self, mass_kg: f64) {
        if mass_kg.is_finite() && mass_kg > 0.0 {
            self.mass = mass_kg;
        }
    }

    /// The estimate's disturbance acceleration less what the mass in use
    /// already corrects (see the module documentation).
    fn disturbance(&self, est: &StateEstimate) -> [f64; 3] {
        let d = est.accel_disturbance;
        if self.mass == self.nominal_mass {
            return d;
        }
        let thrust_axis = rotation(est.attitude) * Vector3::z();
        let excess = est.applied[0] * (1.0 / self.mass - 1.0 / self.nominal_mass);
        std::array::from_fn(|i| d[i] - excess * thrust_axis[i])
    }

    /// Thrust and attitude references for one tick. Attitude-only setpoints
    /// pass their attitude through with hover thrust m·g.
    pub fn step(&mut self, sp: &Setpoint, est: &StateEstimate) -> AttitudeCommand {
        let stamp = Stamp::new(sp.stamp.tick, sp.stamp.sim_time_s);
        if sp.attitude_only != 0 {
            let [roll, pitch, yaw] = sp.attitude;
            return AttitudeCommand {
                stamp,
                thrust: self.mass * self.gravity,
                roll,
                pitch,
                yaw,
            };
        }
        let (dt, g) = (self.ts, self.gravity);
        let ff = if self.feedforward { 1.0 } else { 0.0 };
        let axes = [self.gains.x, self.gains.y, self.gains.z];
        // Subtracting +0 changes no bit: without offset_free the demand is as before.
        let d = if self.offset_free {
            self.disturbance(est)
        } else {
            [0.0; 3]
        };

        // Outer loops: position error → speed reference.
        let mut speed_ref = [0.0; 3];
        for i in 0..3 {
            let e = sp.position[i] - est.position[i];
            let raw = pid(&axes[i].outer, e, self.outer[i].integral, est.velocity[i])
                + ff * sp.velocity[i];
            speed_ref[i] = raw.clamp(-self.speed_limit, self.speed_limit);
            self.outer[i].integrate(e, raw - speed_ref[i], dt, self.integral_limit);
        }

        // Inner loops: speed error → tilt demand (x, y, rad) or thrust correction (z, N).
        let mut inner_out = [0.0; 3];
        let mut speed_err = [0.0; 3];
        for i in 0..3 {
            speed_err[i] = speed_ref[i] - est.velocity[i];
            let accel = self.inner[i].differentiate(est.velocity[i], dt, self.derivative_filter_s);
            inner_out[i] = pid(&axes[i].inner, speed_err[i], self.inner[i].integral, accel);
        }

        // x, y: world acceleration demand (less the disturbance's) → yaw
        // frame → angles, clamped.
        let a_world = [
            g * inner_out[0] + ff * sp.acceleration[0] - d[0],
            g * inner_out[1] + ff * sp.acceleration[1] - d[1],
        ];
        let (sy, cy) = est.attitude[2].sin_cos();
        let a_yaw = [
            cy * a_world[0] + sy * a_world[1],
            -sy * a_world[0] + cy * a_world[1],
        ];
        let pitch_raw = (a_yaw[0] / g).atan();
        let pitch = pitch_raw.clamp(-self.tilt_limit, self.tilt_limit);
        let roll_raw = (-a_yaw[1] * pitch.cos() / g).atan();
        let roll = roll_raw.clamp(-self.tilt_limit, self.tilt_limit);
        // What the clamped angles still deliver, back in the world frame.
        let a_yaw_clamped = [g * pitch.tan(), -g * roll.tan() / pitch.cos()];
        let a_world_clamped = [
            cy * a_yaw_clamped[0] - sy * a_yaw_clamped[1],
            sy * a_yaw_clamped[0] + cy * a_yaw_clamped[1],
        ];
        for i in 0..2 {
            let excess = a_world[i] - a_world_clamped[i];
            self.inner[i].integrate(speed_err[i], excess, dt, self.integral_limit);
        }

        // z: m·(g + a_ff − d_z) + correction, tilt-compensated, within the rotors' reach.
        let mut thrust_raw = self.mass * (g + ff * sp.acceleration[2] - d[2]) + inner_out[2];
        if self.tilt_compensation {
            // Floor the divisor at the tilt limit so a large transient tilt
            // cannot ask for unbounded thrust.
            let floor = self.tilt_limit.cos().powi(2);
            thrust_raw /= (est.attitude[0].cos() * est.attitude[1].cos()).max(floor);
        }
        let thrust = thrust_raw.clamp(0.0, self.max_thrust);
        self.inner[2].integrate(speed_err[2], thrust_raw - thrust, dt, self.integral_limit);

        AttitudeCommand {
            stamp,
            thrust,
            roll,
            pitch,
            yaw: sp.yaw,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadmpc_model::rotation;
    use shared_types::scenario::CascadeGains;

    fn gains(ki: f64) -> PositionGains {
        let c = |ko: f64, ki_o: f64, kp: f64, ki: f64| CascadeGains {
            outer: Pid {
                kp: ko,
                ki: ki_o,
                kd: 0.0,
            },
            inner: Pid { kp, ki, kd: 0.0 },
        };
        PositionGains {
            x: c(1.0, ki, 0.3, ki),
            y: c(1.0, ki, 0.3, ki),
            z: c(2.0, ki, 4.0, ki),
        }
    }

    fn controller(ki: f64, settings: &PositionSettings, ff: bool) -> PositionController {
        PositionController::new(&gains(ki), settings, ff, &VehicleParams::default(), 0.01).unwrap()
    }

    fn hover_at(p: [f64; 3], yaw: f64) -> StateEstimate {
        StateEstimate {
            position: p,
            attitude: [0.0, 0.0, yaw],
            ..Default::default()
        }
    }

    fn target(p: [f64; 3]) -> Setpoint {
        Setpoint {
            position: p,
            ..Default::default()
        }
    }

    /// Horizontal direction the thrust points to for a command (body z in the world).
    fn thrust_direction(cmd: &AttitudeCommand) -> [f64; 2] {
        let z = rotation([cmd.roll, cmd.pitch, cmd.yaw])
            .column(2)
            .into_owned();
        [z[0], z[1]]
    }

    #[test]
    fn position_errors_ask_for_the_right_tilt() {
        let s = PositionSettings::default();
        // Yaw 0: +x error → positive pitch; +y error → negative roll.
        let cmd = controller(0.0, &s, false)
            .step(&target([1.0, 0.0, 3.0]), &hover_at([0.0, 0.0, 3.0], 0.0));
        assert!(cmd.pitch > 0.0 && cmd.roll.abs() < 1e-12, "{cmd:?}");
        let cmd = controller(0.0, &s, false)
            .step(&target([0.0, 1.0, 3.0]), &hover_at([0.0, 0.0, 3.0], 0.0));
        assert!(cmd.roll < 0.0 && cmd.pitch.abs() < 1e-12, "{cmd:?}");
        // Yaw 90°: body x points along world +y, so a +x error needs positive
        // roll and a +y error positive pitch.
        let yaw = std::f64::consts::FRAC_PI_2;
        let mut sp = target([1.0, 0.0, 3.0]);
        sp.yaw = yaw;
        let cmd = controller(0.0, &s, false).step(&sp, &hover_at([0.0, 0.0, 3.0], yaw));
        assert!(cmd.roll > 0.0 && cmd.pitch.abs() < 1e-12, "{cmd:?}");
        let mut sp = target([0.0, 1.0, 3.0]);
        sp.yaw = yaw;
        let cmd = controller(0.0, &s, false).step(&sp, &hover_at([0.0, 0.0, 3.0], yaw));
        assert!(cmd.pitch > 0.0 && cmd.roll.abs() < 1e-12, "{cmd:?}");
        // Any heading, any direction: the thrust tilts towards the error.
        for yaw in [-2.5, -0.7, 0.3, 1.9, 3.0] {
            for dir in [[1.0, 0.0], [0.0, 1.0], [-0.6, 0.8], [-0.5, -0.5]] {
                let mut sp = target([dir[0], dir[1], 3.0]);
                sp.yaw = yaw;
                let cmd = controller(0.0, &s, false).step(&sp, &hover_at([0.0, 0.0, 3.0], yaw));
                let h = thrust_direction(&cmd);
                let along = h[0] * dir[0] + h[1] * dir[1];
                let across = h[0] * dir[1] - h[1] * dir[0];
                assert!(
                    along > 0.0 && across.abs() < 1e-9 * along.abs().max(1.0),
                    "yaw {yaw} dir {dir:?}: {h:?}"
                );
            }
        }
    }

    #[test]
    fn hover_needs_exactly_the_weight_and_altitude_errors_move_thrust() {
        let v = VehicleParams::default();
        let s = PositionSettings::default();
        let mut c = controller(0.5, &s, false);
        for _ in 0..100 {
            let cmd = c.step(&target([1.0, -2.0, 3.0]), &hover_at([1.0, -2.0, 3.0], 0.4));
            assert_eq!(cmd.thrust, v.mass_kg * v.gravity_m_s2);
            assert_eq!((cmd.roll, cmd.pitch), (0.0, 0.0));
        }
        let up = controller(0.0, &s, false)
            .step(&target([0.0, 0.0, 3.5]), &hover_at([0.0, 0.0, 3.0], 0.0));
        let down = controller(0.0, &s, false)
            .step(&target([0.0, 0.0, 2.5]), &hover_at([0.0, 0.0, 3.0], 0.0));
        assert!(up.thrust > v.weight_n() && down.thrust < v.weight_n());
        // A climb asked for at rest: the speed loop acts on the speed error.
        let mut rising = hover_at([0.0, 0.0, 3.0], 0.0);
        rising.velocity[2] = 1.0;
        let c2 = controller(0.0, &s, false).step(&target([0.0, 0.0, 3.0]), &rising);
        assert!(
            c2.thrust < v.weight_n(),
            "a rising vehicle at its height is slowed down"
        );
    }

    #[test]
    fn tilt_compensation_divides_by_the_cosines() {
        let v = VehicleParams::default();
        let mut est = hover_at([0.0, 0.0, 3.0], 0.0);
        est.attitude = [0.3, -0.2, 0.0];
        let on = PositionSettings::default();
        let cmd = controller(0.0, &on, false).step(&target([0.0, 0.0, 3.0]), &est);
        assert!((cmd.thrust - v.weight_n() / (0.3f64.cos() * 0.2f64.cos())).abs() < 1e-9);
        let off = PositionSettings {
            tilt_compensation: false,
            ..Default::default()
        };
        let cmd = controller(0.0, &off, false).step(&target([0.0, 0.0, 3.0]), &est);
        assert!((cmd.thrust - v.weight_n()).abs() < 1e-12);
        // Never beyond what the rotors can give.
        let mut falling = hover_at([0.0, 0.0, 3.0], 0.0);
        falling.velocity[2] = -10.0;
        let cmd = controller(0.0, &on, false).step(&target([0.0, 0.0, 10.0]), &falling);
        assert_eq!(cmd.thrust, v.max_thrust_n());
        let cmd = controller(0.0, &on, false)
            .step(&target([0.0, 0.0, 0.0]), &hover_at([0.0, 0.0, 300.0], 0.0));
        assert_eq!(cmd.thrust, 0.0);
    }

    #[test]
    fn tilt_references_are_clamped() {
        let s = PositionSettings {
            tilt_limit_rad: 0.3,
            ..Default::default()
        };
        for yaw in [0.0, 0.7, -2.0] {
            for p in [[100.0, 0.0, 3.0], [-100.0, 100.0, 3.0], [0.0, -100.0, 3.0]] {
                let cmd =
                    controller(0.0, &s, false).step(&target(p), &hover_at([0.0, 0.0, 3.0], yaw));
                assert!(
                    cmd.roll.abs() <= 0.3 + 1e-12 && cmd.pitch.abs() <= 0.3 + 1e-12,
                    "{cmd:?}"
                );
                assert!(
                    cmd.roll.abs().max(cmd.pitch.abs()) > 0.29,
                    "saturated demand reaches the limit: {cmd:?}"
                );
            }
        }
    }

    #[test]
    fn windup_stays_bounded_under_sustained_saturation() {
        let s = PositionSettings::default();
        let mut c = controller(1.0, &s, false);
        // 20 s far from the reference (the test holds the vehicle): speed,
        // tilt and thrust (at zero, asked to descend) saturated all along.
        for _ in 0..2000 {
            let cmd = c.step(
                &target([50.0, -50.0, 0.0]),
                &hover_at([0.0, 0.0, 20.0], 0.0),
            );
            assert!(
                cmd.pitch > 0.0 && cmd.roll > 0.0 && cmd.thrust == 0.0,
                "{cmd:?}"
            );
        }
        for st in c.outer.iter().chain(&c.inner) {
            assert!(st.integral.abs() <= s.integral_limit);
        }
        // Arrived: nothing wound up, so the loop asks for (almost) nothing at once.
        let cmd = c.step(
            &target([50.0, -50.0, 0.0]),
            &hover_at([50.0, -50.0, 0.0], 0.0),
        );
        assert!(
            cmd.pitch.abs() < 1e-9 && cmd.roll.abs() < 1e-9,
            "wound up: {cmd:?}"
        );
        assert!(
            (cmd.thrust - VehicleParams::default().weight_n()).abs() < 1e-9,
            "{cmd:?}"
        );
        // Without conditional integration the clamp alone would leave ki·limit behind.
        let mut wound = controller(1.0, &s, false);
        for st in wound.inner.iter_mut() {
            st.integral = s.integral_limit;
        }
        let cmd = wound.step(&target([0.0, 0.0, 3.0]), &hover_at([0.0, 0.0, 3.0], 0.0));
        assert!(
            cmd.pitch > 0.5 * s.tilt_limit_rad,
            "the test above can tell wind-up apart: {cmd:?}"
        );
    }

    #[test]
    fn feedforward_adds_the_path_velocity_and_acceleration() {
        let s = PositionSettings::default();
        let v = VehicleParams::default();
        let mut sp = target([1.0, 2.0, 3.0]);
        sp.velocity = [0.5, 0.0, 0.0];
        sp.acceleration = [0.0, 1.0, 0.0];
        let mut est = hover_at([1.0, 2.0, 3.0], 0.0);
        est.velocity = [0.5, 0.0, 0.0];
        // On the path with its speed: without feed-forward the loop brakes,
        // with it only the path's acceleration is asked for.
        let off = controller(0.0, &s, false).step(&sp, &est);
        assert!(off.pitch < 0.0 && off.roll.abs() < 1e-12, "{off:?}");
        let on = controller(0.0, &s, true).step(&sp, &est);
        assert!(on.pitch.abs() < 1e-12, "{on:?}");
        let expected = -(1.0 / v.gravity_m_s2).atan();
        assert!((on.roll - expected).abs() < 1e-12, "{on:?}");
    }

    #[test]
    fn offset_free_asks_the_thrust_for_the_demand_less_the_disturbance() {
        let v = VehicleParams::default();
        let g = v.gravity_m_s2;
        let mut est = hover_at([0.0, 0.0, 3.0], 0.0);
        // The air pushes +x at 1 m/s², a load pulls down at 2 m/s².
        est.accel_disturbance = [1.0, 0.0, -2.0];
        let sp = target([0.0, 0.0, 3.0]);
        let on = PositionSettings {
            offset_free: true,
            ..Default::default()
        };
        let cmd = controller(0.0, &on, false).step(&sp, &est);
        assert!((cmd.pitch - (-1.0 / g).atan()).abs() < 1e-12, "{cmd:?}");
        assert!(cmd.roll.abs() < 1e-12, "{cmd:?}");
        // Tilt-compensated: m·(g + 2) along the tilted thrust axis is asked
        // for at the estimate's (level) attitude.
        assert!((cmd.thrust - v.mass_kg * (g + 2.0)).abs() < 1e-9, "{cmd:?}");
        // Off, the disturbance is not looked at.
        let off = controller(0.0, &PositionSettings::default(), false).step(&sp, &est);
        assert_eq!((off.roll, off.pitch), (0.0, 0.0));
        assert_eq!(off.thrust, v.weight_n());
        // A disturbance beyond the tilt limit saturates the angle, and the
        // integrators stop as for any saturated demand.
        est.accel_disturbance = [-50.0, 0.0, 0.0];
        let mut c = controller(1.0, &on, false);
        for _ in 0..500 {
            let cmd = c.step(&target([1.0, 0.0, 3.0]), &est);
            assert_eq!(cmd.pitch, on.tilt_limit_rad, "{cmd:?}");
        }
        assert_eq!(c.inner[0].integral, 0.0, "the x speed integrator wound up");
    }

    #[test]
    fn attitude_only_setpoints_pass_through_with_hover_thrust() {
        let v = VehicleParams::default();
        let sp = Setpoint {
            attitude: [0.1, -0.2, 0.3],
            yaw: 0.3,
            attitude_only: 1,
            ..Default::default()
        };
        let cmd = controller(1.0, &PositionSettings::default(), false)
            .step(&sp, &hover_at([5.0; 3], 0.0));
        assert_eq!((cmd.roll, cmd.pitch, cmd.yaw), (0.1, -0.2, 0.3));
        assert_eq!(cmd.thrust, v.mass_kg * v.gravity_m_s2);
    }

    #[test]
    fn bad_settings_are_rejected() {
        let v = VehicleParams::default();
        let s = PositionSettings::default();
        assert!(PositionController::new(&gains(0.0), &s, false, &v, 0.0).is_err());
        let bad = PositionSettings {
            tilt_limit_rad: 2.0,
            ..Default::default()
        };
        assert!(PositionController::new(&gains(0.0), &bad, false, &v, 0.01).is_err());
    }
}
