//! The simulated vehicle: the thesis plant (eq. 3.42) or the full rigid body,
//! integrated with RK4 at a fixed step under a zero-order-hold command.

use crate::attitude::AttitudeCoefficients;
use crate::integrate::rk4_step;
use crate::kinematics::{body_rate_matrix, euler_rate_matrix, rotation};
use crate::mixer::Mixer;
use nalgebra::{SVector, Vector3};
use shared_types::scenario::{FlightPlan, PlantModel, StartState};
use shared_types::{VehicleParams, VehicleState};

/// Thesis state, eq. 3.30: `[φ, φ̇, θ, θ̇, ψ, ψ̇, x, ẋ, y, ẏ, z, ż]`.
type ThesisState = SVector<f64, 12>;
/// Full state: position, velocity, Euler angles, body rates, rotor speeds (rpm).
type FullState = SVector<f64, 16>;

#[derive(Debug, Clone)]
enum Dynamics {
    Thesis(ThesisState),
    Full(FullState),
}

#[derive(Debug, Clone)]
pub struct Plant {
    params: VehicleParams,
    coeffs: AttitudeCoefficients,
    mixer: Mixer,
    dynamics: Dynamics,
    /// Rotor speeds the mixer asks for (equal to the actual ones without lag).
    rotor_cmd_rpm: [f64; 4],
    step_s: f64,
    attitude_only: bool,
    time_s: f64,
}

impl Plant {
    /// The plant of one flight, at rest.
    pub fn for_flight(plan: &FlightPlan) -> Self {
        let plant = Self::new(
            plan.plant.model,
            &plan.vehicle,
            plan.plant.step_s,
            plan.is_attitude_only(),
        );
        match &plan.start {
            Some(start) => {
                let state = in_the_air(start, &plant.params);
                plant.with_state(&state)
            }
            None => plant,
        }
    }

    /// At rest on the ground at the origin, rotors stopped. With
    /// `attitude_only` the translational states stay frozen (the thesis's
    /// attitude-subsystem tests).
    pub fn new(
        model: PlantModel,
        params: &VehicleParams,
        step_s: f64,
        attitude_only: bool,
    ) -> Self {
        assert!(step_s > 0.0, "plant step must be > 0");
        Self {
            params: params.clone(),
            coeffs: AttitudeCoefficients::new(params),
            mixer: Mixer::new(params),
            dynamics: match model {
                PlantModel::Thesis => Dynamics::Thesis(ThesisState::zeros()),
                PlantModel::Full => Dynamics::Full(FullState::zeros()),
            },
            rotor_cmd_rpm: [0.0; 4],
            step_s,
            attitude_only,
            time_s: 0.0,
        }
    }

    /// Starts from a given state (rotor speeds included for the full plant).
    pub fn with_state(mut self, s: &VehicleState) -> Self {
        self.rotor_cmd_rpm = s.rotor_rpm;
        self.dynamics = match self.dynamics {
            Dynamics::Thesis(_) => {
                let [r, p, y] = s.attitude;
                let [rr, pr, yr] = s.euler_rates;
                let [x, yy, z] = s.position;
                let [vx, vy, vz] = s.velocity;
                Dynamics::Thesis(ThesisState::from_column_slice(&[
                    r, rr, p, pr, y, yr, x, vx, yy, vy, z, vz,
                ]))
            }
            Dynamics::Full(_) => {
                let mut f = FullState::zeros();
                f.fixed_rows_mut::<3>(0).copy_from_slice(&s.position);
                f.fixed_rows_mut::<3>(3).copy_from_slice(&s.velocity);
                f.fixed_rows_mut::<3>(6).copy_from_slice(&s.attitude);
                let w =
                    body_rate_matrix(s.attitude[0], s.attitude[1]) * Vector3::from(s.euler_rates);
                f.fixed_rows_mut::<3>(9).copy_from(&w);
                f.fixed_rows_mut::<4>(12).copy_from_slice(&s.rotor_rpm);
                Dynamics::Full(f)
            }
        };
        self
    }

    pub fn time(&self) -> f64 {
        self.time_s
    }

    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// Holds `u_cmd = [U1..U4]` for `duration_s` (rounded to whole plant
    /// steps) and returns the command the rotors actually produced.
    pub fn advance(&mut self, u_cmd: [f64; 4], duration_s: f64) -> [f64; 4] {
        self.rotor_cmd_rpm = self.mixer.rotor_speeds(u_cmd);
        let steps = ((duration_s / self.step_s).round() as usize).max(1);
        let h = self.step_s;
        for _ in 0..steps {
            match &mut self.dynamics {
                Dynamics::Thesis(x) => {
                    let u = self.mixer.wrench(self.rotor_cmd_rpm);
                    let wr = Mixer::relative_speed_rad_s(self.rotor_cmd_rpm);
                    *x = rk4_step(
                        |x| thesis_rhs(&self.coeffs, &self.params, x, u, wr, self.attitude_only),
                        x,
                        h,
                    );
                    ground_contact(x, 10, 11, [7, 9]);
                }
                Dynamics::Full(x) => {
                    let cmd = self.rotor_cmd_rpm;
                    *x = rk4_step(
                        |x| full_rhs(&self.params, &self.mixer, x, cmd, self.attitude_only),
                        x,
                        h,
                    );
                    ground_contact(x, 2, 5, [3, 4]);
                }
            }
            self.time_s += h;
        }
        self.applied()
    }

    /// The wrench the rotors produce right now.
    pub fn applied(&self) -> [f64; 4] {
        self.mixer.wrench(self.rotor_rpm())
    }

    fn rotor_rpm(&self) -> [f64; 4] {
        match &self.dynamics {
            Dynamics::Thesis(_) => self.rotor_cmd_rpm,
            Dynamics::Full(x) if self.params.rotor_time_constant_s > 0.0 => {
                [x[12], x[13], x[14], x[15]]
            }
            Dynamics::Full(_) => self.rotor_cmd_rpm,
        }
    }

    pub fn state(&self) -> VehicleState {
        let rotor_rpm = self.rotor_rpm();
        match &self.dynamics {
            Dynamics::Thesis(x) => {
                let attitude = [x[0], x[2], x[4]];
                let euler_rates = [x[1], x[3], x[5]];
                let body = body_rate_matrix(x[0], x[2]) * Vector3::from(euler_rates);
                VehicleState {
                    position: [x[6], x[8], x[10]],
                    velocity: [x[7], x[9], x[11]],
                    attitude,
                    euler_rates,
                    body_rates: body.into(),
                    rotor_rpm,
                }
            }
            Dynamics::Full(x) => {
                let w = Vector3::new(x[9], x[10], x[11]);
                let eta_dot = euler_rate_matrix(x[6], x[7]) * w;
                VehicleState {
                    position: [x[0], x[1], x[2]],
                    velocity: [x[3], x[4], x[5]],
                    attitude: [x[6], x[7], x[8]],
                    euler_rates: eta_dot.into(),
                    body_rates: w.into(),
                    rotor_rpm,
                }
            }
        }
    }
}

/// A flight's start in the air, rotors at hover speed.
fn in_the_air(start: &StartState, params: &VehicleParams) -> VehicleState {
    let [roll, pitch, _] = start.attitude_rad;
    let body = Vector3::from(start.body_rates_rad_s);
    VehicleState {
        position: start.position_m,
        velocity: start.velocity_m_s,
        attitude: start.attitude_rad,
        euler_rates: (euler_rate_matrix(roll, pitch) * body).into(),
        body_rates: start.body_rates_rad_s,
        rotor_rpm: [params.hover_rpm(); 4],
    }
}

/// The ground (z = 0) carries the vehicle: it cannot sink below it.
fn ground_contact<const N: usize>(
    x: &mut SVector<f64, N>,
    z: usize,
    vz: usize,
    horizontal: [usize; 2],
) {
    if x[z] < 0.0 {
        x[z] = 0.0;
        if x[vz] < 0.0 {
            x[vz] = 0.0;
        }
        for i in horizontal {
            x[i] = 0.0;
        }
    }
}

/// Eq. 3.42 in the z-up frame.
fn thesis_rhs(
    c: &AttitudeCoefficients,
    p: &VehicleParams,
    x: &ThesisState,
    u: [f64; 4],
    wr: f64,
    attitude_only: bool,
) -> ThesisState {
    let (roll, pitch, yaw) = (x[0], x[2], x[4]);
    let acc = c.angular_acceleration([x[1], x[3], x[5]], [u[1], u[2], u[3]], wr);
    let mut dx = ThesisState::zeros();
    dx[0] = x[1];
    dx[1] = acc[0];
    dx[2] = x[3];
    dx[3] = acc[1];
    dx[4] = x[5];
    dx[5] = acc[2];
    if !attitude_only {
        let (sr, cr) = roll.sin_cos();
        let (sp, cp) = pitch.sin_cos();
        let (sy, cy) = yaw.sin_cos();
        let a = u[0] / p.mass_kg;
        dx[6] = x[7];
        dx[7] = a * (cr * sp * cy + sr * sy);
        dx[8] = x[9];
        dx[9] = a * (cr * sp * sy - sr * cy);
        // docs/thesis.md, 'Corrections': the z row integrates ż (x12), not ẋ (x8) as printed.
        dx[10] = x[11];
        dx[11] = a * cr * cp - p.gravity_m_s2;
    }
    dx
}

/// Rigid body with body rates, T matrix, gyroscopic term, drag and rotor lag.
fn full_rhs(
    p: &VehicleParams,
    mixer: &Mixer,
    x: &FullState,
    rotor_cmd: [f64; 4],
    attitude_only: bool,
) -> FullState {
    let lag = p.rotor_time_constant_s;
    let rpm = if lag > 0.0 {
        [x[12], x[13], x[14], x[15]]
    } else {
        rotor_cmd
    };
    let u = mixer.wrench(rpm);
    let euler = [x[6], x[7], x[8]];
    let w = Vector3::new(x[9], x[10], x[11]);
    let eta_dot = euler_rate_matrix(euler[0], euler[1]) * w;
    let inertia = Vector3::from(p.inertia_kg_m2);
    let iw = inertia.component_mul(&w);
    let gyro = w.cross(&Vector3::new(
        0.0,
        0.0,
        p.rotor_inertia_kg_m2 * Mixer::relative_speed_rad_s(rpm),
    ));
    let drag_moment = Vector3::from(p.drag_moment_nm_s_rad).component_mul(&eta_dot);
    let torque = Vector3::new(u[1], u[2], u[3]) - drag_moment - w.cross(&iw) - gyro;
    let w_dot = torque.component_div(&inertia);

    let mut dx = FullState::zeros();
    if !attitude_only {
        let v = Vector3::new(x[3], x[4], x[5]);
        let thrust = rotation(euler) * Vector3::new(0.0, 0.0, u[0]);
        let drag = Vector3::from(p.drag_force_n_s_m).component_mul(&v);
        let acc = (thrust - drag) / p.mass_kg - Vector3::new(0.0, 0.0, p.gravity_m_s2);
        dx.fixed_rows_mut::<3>(0).copy_from(&v);
        dx.fixed_rows_mut::<3>(3).copy_from(&acc);
    }
    dx.fixed_rows_mut::<3>(6).copy_from(&eta_dot);
    dx.fixed_rows_mut::<3>(9).copy_from(&w_dot);
    if lag > 0.0 {
        for i in 0..4 {
            dx[12 + i] = (rotor_cmd[i] - x[12 + i]) / lag;
        }
    }
    dx
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hover_state(p: &VehicleParams, z: f64) -> VehicleState {
        VehicleState {
            position: [0.0, 0.0, z],
            rotor_rpm: [p.hover_rpm(); 4],
            ..Default::default()
        }
    }

    #[test]
    fn hover_is_an_equilibrium_at_3093_rpm() {
        let p = VehicleParams::default();
        for model in [PlantModel::Thesis, PlantModel::Full] {
            let mut plant = Plant::new(model, &p, 0.001, false).with_state(&hover_state(&p, 2.0));
            for _ in 0..100 {
                plant.advance([p.weight_n(), 0.0, 0.0, 0.0], 0.01);
            }
            let s = plant.state();
            assert!(
                (s.position[2] - 2.0).abs() < 1e-9,
                "{model:?} drifted to {:?}",
                s.position
            );
            assert!(s.velocity.iter().all(|v| v.abs() < 1e-9));
            assert!(s.rotor_rpm.iter().all(|r| (r - 3093.0).abs() < 1.0));
        }
    }

    #[test]
    fn free_fall_with_zero_thrust() {
        let p = VehicleParams::default();
        for model in [PlantModel::Thesis, PlantModel::Full] {
            let mut plant = Plant::new(model, &p, 0.001, false).with_state(&hover_state(&p, 100.0));
            plant.advance([0.0; 4], 2.0);
            let s = plant.state();
            let expected = 100.0 - 0.5 * p.gravity_m_s2 * 4.0;
            assert!(
                (s.position[2] - expected).abs() < 1e-9,
                "{model:?}: z = {}",
                s.position[2]
            );
            assert!((s.velocity[2] + 2.0 * p.gravity_m_s2).abs() < 1e-9);
        }
    }

    #[test]
    fn the_ground_carries_the_vehicle() {
        let p = VehicleParams::default();
        let mut plant = Plant::new(PlantModel::Thesis, &p, 0.001, false);
        plant.advance([0.5 * p.weight_n(), 0.0, 0.0, 0.0], 1.0);
        assert_eq!(plant.state().position[2], 0.0);
    }

    /// Positive pitch accelerates towards +x, positive roll towards −y
    /// (docs/conventions.md, 'Frames').
    #[test]
    fn tilt_signs() {
        let p = VehicleParams::default();
        for model in [PlantModel::Thesis, PlantModel::Full] {
            for (attitude, axis, sign) in [([0.0, 0.1, 0.0], 0, 1.0), ([0.1, 0.0, 0.0], 1, -1.0)] {
                let start = VehicleState {
                    attitude,
                    ..hover_state(&p, 5.0)
                };
                let mut plant = Plant::new(model, &p, 0.001, false).with_state(&start);
                plant.advance([p.weight_n() * 1.2, 0.0, 0.0, 0.0], 0.2);
                let v = plant.state().velocity[axis];
                assert!(v * sign > 0.01, "{model:?} {attitude:?}: velocity {v}");
            }
        }
    }

    /// Positive torques turn the vehicle positively about each body axis.
    #[test]
    fn torque_signs() {
        let p = VehicleParams::default();
        for model in [PlantModel::Thesis, PlantModel::Full] {
            for axis in 0..3 {
                let mut u = [p.weight_n(), 0.0, 0.0, 0.0];
                u[axis + 1] = 0.1;
                let mut plant =
                    Plant::new(model, &p, 0.001, false).with_state(&hover_state(&p, 5.0));
                plant.advance(u, 0.1);
                let s = plant.state();
                assert!(
                    s.attitude[axis] > 0.0,
                    "{model:?} axis {axis}: {:?}",
                    s.attitude
                );
                for other in (0..3).filter(|o| *o != axis) {
                    assert!(s.attitude[other].abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn attitude_only_freezes_translation() {
        let p = VehicleParams::default();
        let mut plant = Plant::new(PlantModel::Thesis, &p, 0.001, true);
        // Torques need spinning rotors: the mixer cannot make them at zero thrust.
        plant.advance([p.weight_n(), 0.2, 0.2, 0.05], 1.0);
        let s = plant.state();
        assert_eq!(s.position, [0.0; 3]);
        assert!(s.attitude.iter().all(|a| *a > 0.0));
    }

    #[test]
    fn rotor_lag_delays_the_thrust() {
        let p = VehicleParams {
            rotor_time_constant_s: 0.05,
            ..Default::default()
        };
        let mut plant =
            Plant::new(PlantModel::Full, &p, 0.001, false).with_state(&hover_state(&p, 5.0));
        let u = plant.advance([1.3 * p.weight_n(), 0.0, 0.0, 0.0], 0.05);
        // After one time constant the rotors have covered ~63 % of the step in speed.
        let target = Mixer::new(&p).rotor_speeds([1.3 * p.weight_n(), 0.0, 0.0, 0.0])[0];
        let frac = (plant.state().rotor_rpm[0] - p.hover_rpm()) / (target - p.hover_rpm());
        assert!((frac - 0.632).abs() < 0.01, "{frac}");
        assert!(u[0] < 1.3 * p.weight_n());
    }

    #[test]
    fn thesis_and_full_plants_agree_for_small_motions() {
        let p = VehicleParams::default();
        let start = hover_state(&p, 3.0);
        let mut a = Plant::new(PlantModel::Thesis, &p, 0.001, false).with_state(&start);
        let mut b = Plant::new(PlantModel::Full, &p, 0.001, false).with_state(&start);
        let u = [p.weight_n(), 0.01, -0.01, 0.002];
        a.advance(u, 0.2);
        b.advance(u, 0.2);
        let (sa, sb) = (a.state(), b.state());
        for i in 0..3 {
            assert!(
                (sa.attitude[i] - sb.attitude[i]).abs() < 1e-4,
                "{sa:?} {sb:?}"
            );
        }
    }
}
