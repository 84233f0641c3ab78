//! The simulated vehicle: the thesis plant (eq. 3.42) or the full rigid body,
//! integrated with RK4 at a fixed step under a zero-order-hold command, in
//! the wind, pushes and model mismatch of its flight (docs/robustness.md).
//!
//! Mismatch: the plant flies [`FlightPlan::plant_vehicle`], while commands
//! become rotor speeds through the nominal vehicle's mixer (the vehicle's
//! own allocation knows only `[vehicle]`), and the wrench it reports as
//! applied is that mixer's reading of the actual rotor speeds, what the
//! vehicle's computer can know. With a mismatched Kf, Km or arm the true
//! wrench differs from both.

mod disturbances;
mod rhs;
#[cfg(test)]
mod tests;

use crate::attitude::AttitudeCoefficients;
use crate::integrate::rk4_step;
use crate::kinematics::{body_rate_matrix, euler_rate_matrix};
use crate::mixer::Mixer;
use disturbances::{Disturbances, Forcing};
use nalgebra::{SVector, Vector3};
use rhs::{full_rhs, ground_contact, thesis_rhs};
use shared_types::scenario::{FlightPlan, PlantModel, StartState};
use shared_types::{AttitudeTrace, VehicleParams, VehicleState};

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
    /// The vehicle the plant flies (payloads on board included).
    params: VehicleParams,
    coeffs: AttitudeCoefficients,
    /// The rotors of `params`: what the rotor speeds produce.
    mixer: Mixer,
    /// The nominal vehicle's mixer: commands to rotor speeds, and the
    /// applied wrench as the vehicle reports it.
    command_mixer: Mixer,
    dynamics: Dynamics,
    /// `None` when the flight has no wind, drag, push or payload.
    disturbances: Option<Box<Disturbances>>,
    /// Boarding times passed ([`Disturbances::vehicle`]).
    payloads_on_board: usize,
    /// Wind over the last plant step, world frame, m/s.
    wind_m_s: [f64; 3],
    /// Rotor speeds the mixer asks for (equal to the actual ones without lag).
    rotor_cmd_rpm: [f64; 4],
    step_s: f64,
    attitude_only: bool,
    time_s: f64,
    /// The attitude over the last [`Plant::advance`].
    trace: AttitudeTrace,
}

impl Plant {
    /// The plant of one flight, at rest: its plant vehicle, commanded
    /// through the nominal one, with its disturbances.
    pub fn for_flight(plan: &FlightPlan) -> Self {
        let mut plant = Self::new(
            plan.plant.model,
            &plan.plant_vehicle(),
            plan.plant.step_s,
            plan.is_attitude_only(),
        );
        plant.command_mixer = Mixer::new(&plan.vehicle);
        plant.disturbances = Disturbances::for_flight(plan).map(Box::new);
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
            command_mixer: Mixer::new(params),
            dynamics: match model {
                PlantModel::Thesis => Dynamics::Thesis(ThesisState::zeros()),
                PlantModel::Full => Dynamics::Full(FullState::zeros()),
            },
            disturbances: None,
            payloads_on_board: 0,
            wind_m_s: [0.0; 3],
            rotor_cmd_rpm: [0.0; 4],
            step_s,
            attitude_only,
            time_s: 0.0,
            trace: AttitudeTrace::default(),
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

    /// Wind over the last plant step, world frame, m/s.
    pub fn wind_m_s(&self) -> [f64; 3] {
        self.wind_m_s
    }

    /// Holds `u_cmd = [U1..U4]` for `duration_s` (rounded to whole plant
    /// steps) and returns what the rotors produced, as [`Plant::applied`]
    /// reports it.
    pub fn advance(&mut self, u_cmd: [f64; 4], duration_s: f64) -> [f64; 4] {
        self.rotor_cmd_rpm = self.command_mixer.rotor_speeds(u_cmd);
        let steps = ((duration_s / self.step_s).round() as usize).max(1);
        let h = self.step_s;
        self.trace = AttitudeTrace::default();
        for _ in 0..steps {
            match self.disturbances.take() {
                None => self.integrate(h, None),
                Some(mut d) => {
                    d.next_step(h);
                    for i in 0..d.pieces().len() {
                        let piece = d.pieces()[i];
                        self.board(&d, piece.payloads);
                        self.wind_m_s = piece.forcing.wind_m_s.into();
                        self.integrate(piece.dt_s, Some(&piece.forcing));
                    }
                    self.disturbances = Some(d);
                }
            }
            self.time_s += h;
            self.trace.sample(self.attitude(), h);
        }
        self.applied()
    }

    /// The attitude over the fine steps of the last [`Plant::advance`].
    pub fn trace(&self) -> AttitudeTrace {
        self.trace
    }

    /// `[roll, pitch, yaw]` now, rad.
    fn attitude(&self) -> [f64; 3] {
        match &self.dynamics {
            Dynamics::Thesis(x) => [x[0], x[2], x[4]],
            Dynamics::Full(x) => [x[6], x[7], x[8]],
        }
    }

    /// Flies the vehicle with the payloads of `n` boarding times on board.
    fn board(&mut self, d: &Disturbances, n: usize) {
        if n != self.payloads_on_board {
            self.payloads_on_board = n;
            self.params = d.vehicle(n).clone();
            self.coeffs = AttitudeCoefficients::new(&self.params);
        }
    }

    /// One RK4 step of `h` under the held rotor command.
    fn integrate(&mut self, h: f64, forcing: Option<&Forcing>) {
        let only = self.attitude_only;
        match &mut self.dynamics {
            Dynamics::Thesis(x) => {
                let u = self.mixer.wrench(self.rotor_cmd_rpm);
                let wr = Mixer::relative_speed_rad_s(self.rotor_cmd_rpm);
                let (c, p) = (&self.coeffs, &self.params);
                *x = rk4_step(|x| thesis_rhs(c, p, x, u, wr, only, forcing), x, h);
                ground_contact(x, 10, 11, [7, 9]);
            }
            Dynamics::Full(x) => {
                let cmd = self.rotor_cmd_rpm;
                let (p, m) = (&self.params, &self.mixer);
                *x = rk4_step(|x| full_rhs(p, m, x, cmd, only, forcing), x, h);
                ground_contact(x, 2, 5, [3, 4]);
            }
        }
    }

    /// The wrench the rotors produce right now, as the nominal mixer reads
    /// their speeds (the true one without Kf, Km or arm mismatch).
    pub fn applied(&self) -> [f64; 4] {
        self.command_mixer.wrench(self.rotor_rpm())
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
                let attitude = self.attitude();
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
                    attitude: self.attitude(),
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
