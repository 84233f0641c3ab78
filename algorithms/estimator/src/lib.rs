//! State estimation from noisy sensor readings (docs/thesis.md, 'Estimator and
//! disturbance'): a steady-state
//! Kalman filter, as the thesis's MPC used, or a pass-through of the
//! measurements.
//!
//! **Kalman mode.** The filter is linear and decoupled per axis, with a gain
//! computed once (the steady-state solution of the Riccati recursion):
//!
//! - attitude, per axis: state `[angle, rate, w]`, measurements the angle
//!   and the Euler rate (body rates mapped through T of eq. 3.2 at the
//!   measured angles). The known input is the angular acceleration the
//!   model gives for the applied torques at the estimated rates
//!   (`AttitudeCoefficients::angular_acceleration`, coupling included), so
//!   the filter stays linear while its prediction is not. w is a slowly
//!   varying angular-acceleration disturbance (unmodelled torques, random
//!   walk `disturbance_walk_sigma_rad_s2` per √s) that keeps the angle and
//!   rate estimates unbiased when the model is wrong; `disturbance_state =
//!   false` pins it at 0. It is deliberately not an *output* disturbance
//!   on the angle: with an angle sensor and a rate gyro, an offset on the
//!   measured angle cannot be told from the angle itself (the angle is an
//!   integrator, so the augmented model fails the detectability condition
//!   rank [I − A, −B_d; C, C_d] = n + n_d of offset-free estimation); an
//!   input disturbance passes it. The estimate of w is published as
//!   `StateEstimate::angular_accel_disturbance`.
//! - position, per axis: state `[position, velocity]`, measurement position,
//!   input the acceleration of the applied thrust along the estimated
//!   attitude, minus gravity on z. The estimator knows the ground (z ≥ 0)
//!   as the plant does. With `accel_disturbance_state` the state is
//!   `[position, velocity, d]`: d is a slowly varying disturbance
//!   acceleration in the world frame (wind, pushes, payload, model error;
//!   random walk `accel_disturbance_walk_sigma_m_s2` per √s), entering like
//!   the known acceleration. It passes the same detectability condition: with
//!   A = [1 Ts; 0 1], B_d = [Ts²/2; Ts], C = [1 0], the matrix
//!   [I − A, −B_d; C, 0] has full rank 3. Published as
//!   `StateEstimate::accel_disturbance`, what an offset-free position loop
//!   subtracts.
//!
//! While the estimated height is within three position-sensor σ of the
//! ground (in either mode) the ground may be carrying the vehicle: the
//! forces it exerts are not a disturbance, so d keeps its value on every
//! axis and does not learn the weight of a vehicle at rest.
//!
//! Process noise is white acceleration held over a sample
//! (`angular_accel_sigma_rad_s2`, `accel_sigma_m_s2`); measurement noise is
//! the sensors' σ, with the flight's angle disturbance σ added in variance
//! (independent Gaussians) and each floored at 1 µ-unit so a noise-free
//! sensor still gives a well-posed filter.
//!
//! **Truth mode.** Measurements straight through; Euler rates from the body
//! rates through T; the velocity is the backward difference of the
//! position corrected by half a sample of the thrust's acceleration,
//! `v(k) = (p(k) − p(k−1))/Ts + a·Ts/2`, exact while the acceleration is
//! constant over the sample (zero on the first reading). With
//! `accel_disturbance_state`, d comes from a low-pass disturbance observer:
//! the measured velocity change less the modelled acceleration,
//! `d_raw(k) = (v(k) − v(k−1))/Ts − a(k)`, which for accelerations constant
//! over each sample is exactly the mean disturbance of the last two samples,
//! filtered with the time constant `accel_disturbance_filter_s`:
//! `d += (d_raw − d)·Ts/(τ + Ts)`; the velocity then gains the half sample
//! of d the difference misses, `v(k) = (p(k) − p(k−1))/Ts + (a + d)·Ts/2`
//! (d_raw is formed from the uncorrected velocities). It differentiates
//! the position twice, so it is meant for the noise-free measurements truth
//! mode stands for: position noise reaches it amplified by √6/Ts² before
//! the filter.

pub mod parameters;

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector2, Vector3};
use quadmpc_model::{AttitudeCoefficients, euler_rate_matrix, rotation};
use shared_types::scenario::{EstimatorMode, EstimatorSettings, FlightPlan, SensorSettings};
use shared_types::{SensorReading, Stamp, StateEstimate, VehicleParams};

/// Smallest measurement σ used (rad, rad/s, m).
const SIGMA_FLOOR: f64 = 1e-6;

#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    #[error("invalid estimator setting {0}: {1}")]
    Settings(&'static str, String),
    #[error("the steady-state Kalman gain did not converge ({0})")]
    NoSteadyState(&'static str),
}

/// A linear Kalman filter with a constant (steady-state) gain:
/// x⁺ = F x + g·input, then x = x⁺ + K (z − H x⁺).
#[derive(Debug, Clone)]
struct SteadyStateFilter<const N: usize, const M: usize> {
    f: SMatrix<f64, N, N>,
    g: SVector<f64, N>,
    h: SMatrix<f64, M, N>,
    k: SMatrix<f64, N, M>,
}

impl<const N: usize, const M: usize> SteadyStateFilter<N, M> {
    fn new(
        f: SMatrix<f64, N, N>,
        g: SVector<f64, N>,
        h: SMatrix<f64, M, N>,
        q: SMatrix<f64, N, N>,
        r: SMatrix<f64, M, M>,
        what: &'static str,
    ) -> Result<Self, EstimatorError> {
        // The predicted covariance X of the filter's Riccati equation
        // X = F X Fᵀ − F X Hᵀ(H X Hᵀ + R)⁻¹ H X Fᵀ + Q, by structure-preserving
        // doubling (Chu, Fan & Lin 2005; the control form with A = Fᵀ,
        // G = Hᵀ R⁻¹ H, `info`): iterate k holds the recursion's X after 2ᵏ steps
        // from X = 0. The recursion itself converges at the filter's
        // slowest pole, close to 1 with a noisy angle and a slow disturbance
        // state (100 000 steps did not settle at σ = 0.02 rad); doubling
        // takes a few dozen. Started from 0, states without process noise
        // or coupling to the others (a disabled disturbance) stay at 0.
        let no_gain = || EstimatorError::NoSteadyState(what);
        let info = h.transpose() * r.try_inverse().ok_or_else(no_gain)? * h;
        let (mut a, mut info, mut x) = (f.transpose(), info, q);
        let identity = SMatrix::<f64, N, N>::identity();
        for _ in 0..100 {
            let w_inv = (identity + info * x).try_inverse().ok_or_else(no_gain)?;
            let x_next = x + a.transpose() * x * w_inv * a;
            (a, info) = (a * w_inv * a, info + a * w_inv * info * a.transpose());
            let change = (x_next - x).norm();
            x = x_next;
            if !x.iter().all(|v| v.is_finite()) {
                break;
            }
            if change <= 1e-14 * x.norm() {
                let s = h * x * h.transpose() + r;
                let k = x * h.transpose() * s.try_inverse().ok_or_else(no_gain)?;
                return Ok(Self { f, g, h, k });
            }
        }
        Err(no_gain())
    }

    fn step(&self, x: &SVector<f64, N>, input: f64, z: &SVector<f64, M>) -> SVector<f64, N> {
        let pred = self.f * x + self.g * input;
        pred + self.k * (z - self.h * pred)
    }
}

/// The position filter of one axis: `[position, velocity]`, or
/// `[position, velocity, d]` with the disturbance state.
#[derive(Debug, Clone)]
enum PositionFilter {
    Plain(SteadyStateFilter<2, 1>),
    Disturbance(SteadyStateFilter<3, 1>),
}

impl PositionFilter {
    /// `x` is `[position, velocity, d]`; the plain filter keeps d.
    fn step(&self, x: &Vector3<f64>, input: f64, z: f64) -> Vector3<f64> {
        let z = SVector::<f64, 1>::new(z);
        match self {
            Self::Plain(f) => {
                let s = f.step(&x.fixed_rows::<2>(0).into_owned(), input, &z);
                Vector3::new(s[0], s[1], x[2])
            }
            Self::Disturbance(f) => f.step(x, input, &z),
        }
    }
}

/// `[angle, rate, w]` driven by a known angular acceleration, held over a
/// sample like w; measured: the angle and the rate.
fn attitude_filter(
    settings: &EstimatorSettings,
    ts: f64,
    sigma_alpha: f64,
    r: Matrix2<f64>,
) -> Result<SteadyStateFilter<3, 2>, EstimatorError> {
    let walk = if settings.disturbance_state {
        let sigma = settings.disturbance_walk_sigma_rad_s2;
        sigma * sigma * ts
    } else {
        0.0
    };
    let g3 = held(ts);
    let mut q3 = g3 * g3.transpose() * sigma_alpha * sigma_alpha;
    q3[(2, 2)] = walk;
    let h = SMatrix::<f64, 2, 3>::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    SteadyStateFilter::new(with_disturbance(ts), g3, h, q3, r, "attitude")
}

/// `[position, velocity]`, or `[position, velocity, d]` with the
/// disturbance state, driven by a known acceleration; measured: the position.
fn position_filter(
    settings: &EstimatorSettings,
    ts: f64,
    sigma_acc: f64,
    sigma_pos: f64,
) -> Result<PositionFilter, EstimatorError> {
    let r = SMatrix::<f64, 1, 1>::new(sigma_pos * sigma_pos);
    let g3 = held(ts);
    if !settings.accel_disturbance_state {
        let held = g3.fixed_rows::<2>(0).into_owned();
        return SteadyStateFilter::new(
            Matrix2::new(1.0, ts, 0.0, 1.0),
            held,
            SMatrix::<f64, 1, 2>::new(1.0, 0.0),
            held * held.transpose() * sigma_acc * sigma_acc,
            r,
            "position",
        )
        .map(PositionFilter::Plain);
    }
    let mut q = g3 * g3.transpose() * sigma_acc * sigma_acc;
    let walk = settings.accel_disturbance_walk_sigma_m_s2;
    q[(2, 2)] = walk * walk * ts;
    let h = SMatrix::<f64, 1, 3>::new(1.0, 0.0, 0.0);
    SteadyStateFilter::new(with_disturbance(ts), g3, h, q, r, "position")
        .map(PositionFilter::Disturbance)
}

/// How an input held over a sample moves `[value, rate, d]`: d is not moved.
fn held(ts: f64) -> Vector3<f64> {
    Vector3::new(ts * ts / 2.0, ts, 0.0)
}

/// `[value, rate, d]` with d acting like the held input.
fn with_disturbance(ts: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, ts, ts * ts / 2.0, 0.0, 1.0, ts, 0.0, 0.0, 1.0)
}

#[derive(Debug, Clone, Copy)]
struct Previous {
    /// Filter states (Kalman) or the raw reading (truth).
    attitude: [Vector3<f64>; 3],
    /// `[position, velocity, d]` per world axis.
    position: [Vector3<f64>; 3],
    /// False for the first reading, whose velocity is not a difference.
    velocity_known: bool,
}

/// Turns sensor readings into state estimates; see the crate documentation.
#[derive(Debug, Clone)]
pub struct Estimator {
    mode: EstimatorMode,
    ts: f64,
    coeffs: AttitudeCoefficients,
    mass: f64,
    gravity: f64,
    /// Attitude and position filters; truth mode has none.
    filters: Option<(SteadyStateFilter<3, 2>, PositionFilter)>,
    /// Truth mode with the disturbance state: the observer's time constant, s.
    observer_s: Option<f64>,
    /// Below this estimated height the ground may be carrying the vehicle
    /// (three position σ), and d is held, m.
    ground_band_m: f64,
    prev: Option<Previous>,
}

impl Estimator {
    /// The estimator of one flight.
    pub fn for_flight(plan: &FlightPlan) -> Result<Self, EstimatorError> {
        Self::with_settings(plan, &plan.estimator)
    }

    /// A pass-through of the true state with the flight's timing: what the
    /// plant's fallback flies on, independent of the estimator service.
    pub fn truth_for_flight(plan: &FlightPlan) -> Result<Self, EstimatorError> {
        let truth = EstimatorSettings {
            mode: EstimatorMode::Truth,
            ..plan.estimator.clone()
        };
        Self::with_settings(plan, &truth)
    }

    fn with_settings(
        plan: &FlightPlan,
        settings: &EstimatorSettings,
    ) -> Result<Self, EstimatorError> {
        let (sensors, vehicle) = (&plan.sensors, &plan.vehicle);
        Self::new(
            settings,
            sensors,
            vehicle,
            plan.ts_s(),
            plan.disturbance_sigma_rad,
        )
    }

    /// `ts_s` is the interval between readings; `disturbance_sigma_rad` the
    /// flight's Gaussian output disturbance on the measured angles.
    pub fn new(
        settings: &EstimatorSettings,
        sensors: &SensorSettings,
        vehicle: &VehicleParams,
        ts_s: f64,
        disturbance_sigma_rad: f64,
    ) -> Result<Self, EstimatorError> {
        let check = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(EstimatorError::Settings(
                    name,
                    format!("must be finite and >= 0, got {v}"),
                ))
            }
        };
        if !(ts_s.is_finite() && ts_s > 0.0) {
            return Err(EstimatorError::Settings(
                "ts_s",
                format!("must be > 0, got {ts_s}"),
            ));
        }
        let sigma_alpha = check(
            "angular_accel_sigma_rad_s2",
            settings.angular_accel_sigma_rad_s2,
        )?;
        let sigma_acc = check("accel_sigma_m_s2", settings.accel_sigma_m_s2)?;
        check(
            "disturbance_walk_sigma_rad_s2",
            settings.disturbance_walk_sigma_rad_s2,
        )?;
        check(
            "accel_disturbance_walk_sigma_m_s2",
            settings.accel_disturbance_walk_sigma_m_s2,
        )?;
        let tau = check(
            "accel_disturbance_filter_s",
            settings.accel_disturbance_filter_s,
        )?;
        let sigma_angle = check("attitude_sigma_rad", sensors.attitude_sigma_rad)?
            .hypot(check("disturbance_sigma_rad", disturbance_sigma_rad)?)
            .max(SIGMA_FLOOR);
        let sigma_rate =
            check("body_rate_sigma_rad_s", sensors.body_rate_sigma_rad_s)?.max(SIGMA_FLOOR);
        let sigma_pos = check("position_sigma_m", sensors.position_sigma_m)?.max(SIGMA_FLOOR);

        let ts = ts_s;
        let r2 = Matrix2::new(sigma_angle * sigma_angle, 0.0, 0.0, sigma_rate * sigma_rate);
        // Truth mode never uses the filters: building them could only fail.
        let kalman = settings.mode == EstimatorMode::Kalman;
        let filters = if kalman {
            Some((
                attitude_filter(settings, ts, sigma_alpha, r2)?,
                position_filter(settings, ts, sigma_acc, sigma_pos)?,
            ))
        } else {
            None
        };
        Ok(Self {
            mode: settings.mode,
            ts,
            coeffs: AttitudeCoefficients::new(vehicle),
            mass: vehicle.mass_kg,
            gravity: vehicle.gravity_m_s2,
            filters,
            observer_s: (!kalman && settings.accel_disturbance_state).then_some(tau),
            ground_band_m: 3.0 * sigma_pos,
            prev: None,
        })
    }

    /// The estimated angular-acceleration disturbance `[roll, pitch, yaw]`,
    /// rad/s² (0 in truth mode or with `disturbance_state = false`).
    pub fn angular_accel_disturbance(&self) -> [f64; 3] {
        match (self.mode, &self.prev) {
            (EstimatorMode::Kalman, Some(p)) => [0, 1, 2].map(|i| p.attitude[i][2]),
            _ => [0.0; 3],
        }
    }

    /// The estimated disturbance acceleration, world frame, m/s² (0 with
    /// `accel_disturbance_state = false`).
    pub fn accel_disturbance(&self) -> [f64; 3] {
        self.prev
            .map_or([0.0; 3], |p| [0, 1, 2].map(|i| p.position[i][2]))
    }

    /// World-frame acceleration of thrust `u1` at attitude `euler`.
    fn acceleration(&self, euler: [f64; 3], u1: f64) -> Vector3<f64> {
        rotation(euler) * Vector3::new(0.0, 0.0, u1 / self.mass)
            - Vector3::new(0.0, 0.0, self.gravity)
    }

    pub fn step(&mut self, reading: &SensorReading) -> StateEstimate {
        let [roll, pitch, _] = reading.attitude;
        let rates = euler_rate_matrix(roll, pitch) * Vector3::from(reading.body_rates);
        let mut out = StateEstimate {
            stamp: Stamp::new(reading.stamp.tick, reading.stamp.sim_time_s),
            applied: reading.applied,
            ..Default::default()
        };
        let measured = Previous {
            attitude: [0, 1, 2].map(|i| Vector3::new(reading.attitude[i], rates[i], 0.0)),
            position: [0, 1, 2].map(|i| Vector3::new(reading.position[i], 0.0, 0.0)),
            velocity_known: false,
        };
        let state = match (self.mode, self.prev) {
            (_, None) => measured,
            (EstimatorMode::Truth, Some(prev)) => self.pass_through(&prev, measured, reading),
            (EstimatorMode::Kalman, Some(prev)) => self.filter(&prev, &measured, reading),
        };
        for i in 0..3 {
            out.attitude[i] = state.attitude[i][0];
            out.euler_rates[i] = state.attitude[i][1];
            out.position[i] = state.position[i][0];
            out.velocity[i] = state.position[i][1];
            out.angular_accel_disturbance[i] = state.attitude[i][2];
            out.accel_disturbance[i] = state.position[i][2];
        }
        self.prev = Some(state);
        out
    }

    /// Truth mode: the measurements, the velocity from the positions, and
    /// the observer's disturbance.
    fn pass_through(&self, prev: &Previous, mut s: Previous, reading: &SensorReading) -> Previous {
        let mid = [0, 1, 2].map(|i| 0.5 * (prev.attitude[i][0] + reading.attitude[i]));
        let acc = self.acceleration(mid, reading.applied[0]);
        for i in 0..3 {
            let dp = reading.position[i] - prev.position[i][0];
            s.position[i][1] = dp / self.ts + 0.5 * acc[i] * self.ts;
        }
        if let Some(tau) = self.observer_s {
            self.observe(prev, &mut s, &acc, tau);
        }
        on_ground(&mut s.position[2]);
        s.velocity_known = true;
        s
    }

    /// Truth mode's disturbance observer: d from the velocity change less
    /// the modelled acceleration `acc`, and the velocity given the half
    /// sample of d the backward difference misses, `v + d·Ts/2`.
    fn observe(&self, prev: &Previous, s: &mut Previous, acc: &Vector3<f64>, tau: f64) {
        let ts = self.ts;
        let observing = prev.velocity_known && s.position[2][0] > self.ground_band_m;
        for i in 0..3 {
            let (v, d) = (s.position[i][1], prev.position[i][2]);
            // The previous velocity as the difference gave it, uncorrected.
            let v_prev = prev.position[i][1] - 0.5 * d * ts;
            let d_now = if observing {
                let raw = (v - v_prev) / ts - acc[i];
                d + (raw - d) * ts / (tau + ts)
            } else {
                d
            };
            s.position[i][2] = d_now;
            s.position[i][1] = v + 0.5 * d_now * ts;
        }
    }

    fn filter(&self, prev: &Previous, measured: &Previous, reading: &SensorReading) -> Previous {
        let (attitude_filter, position_filter) = self
            .filters
            .as_ref()
            .expect("Kalman mode builds its filters");
        let rates = [0, 1, 2].map(|i| prev.attitude[i][1]);
        let torques = [reading.applied[1], reading.applied[2], reading.applied[3]];
        let alpha = self.coeffs.angular_acceleration(rates, torques, 0.0);
        let attitude = [0, 1, 2].map(|i| {
            let z = Vector2::new(measured.attitude[i][0], measured.attitude[i][1]);
            attitude_filter.step(&prev.attitude[i], alpha[i], &z)
        });
        let euler = [0, 1, 2].map(|i| prev.attitude[i][0]);
        let acc = self.acceleration(euler, reading.applied[0]);
        let mut position = [0, 1, 2]
            .map(|i| position_filter.step(&prev.position[i], acc[i], measured.position[i][0]));
        on_ground(&mut position[2]);
        if position[2][0] <= self.ground_band_m {
            for (now, before) in position.iter_mut().zip(&prev.position) {
                now[2] = before[2];
            }
        }
        Previous {
            attitude,
            position,
            velocity_known: true,
        }
    }
}

/// The ground carries the vehicle: `[z, vz, ..]` cannot go below it.
fn on_ground(z: &mut Vector3<f64>) {
    if z[0] <= 0.0 {
        z[0] = 0.0;
        z[1] = z[1].max(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gain of `steps` steps of the plain Riccati recursion from X = 0.
    fn recursion_gain(
        f: &Matrix3<f64>,
        h: &SMatrix<f64, 2, 3>,
        q: &Matrix3<f64>,
        r: &Matrix2<f64>,
        steps: usize,
    ) -> SMatrix<f64, 3, 2> {
        let mut x = Matrix3::zeros();
        let gain = |x: &Matrix3<f64>| {
            x * h.transpose() * (h * x * h.transpose() + r).try_inverse().unwrap()
        };
        for _ in 0..steps {
            let k = gain(&x);
            x = f * (x - k * h * x) * f.transpose() + q;
        }
        gain(&x)
    }

    #[test]
    fn the_doubling_gain_is_the_fixed_point_of_the_riccati_recursion() {
        let ts: f64 = 0.01;
        let held = Vector2::new(ts * ts / 2.0, ts);
        let f = Matrix3::new(1.0, ts, held[0], 0.0, 1.0, held[1], 0.0, 0.0, 1.0);
        let g3 = Vector3::new(held[0], held[1], 0.0);
        let h = SMatrix::<f64, 2, 3>::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let mut q = g3 * g3.transpose() * 25.0;
        q[(2, 2)] = 0.25 * ts;
        // A noise-free angle (the σ floor) and the thesis's σ = 0.02 rad, whose
        // slow pole the plain recursion needs millions of steps for.
        for sigma_angle in [SIGMA_FLOOR, 0.02] {
            let r = Matrix2::new(sigma_angle * sigma_angle, 0.0, 0.0, 1e-4);
            let filter = SteadyStateFilter::new(f, g3, h, q, r, "attitude").unwrap();
            let reference = recursion_gain(&f, &h, &q, &r, 3_000_000);
            let err = (filter.k - reference).norm() / reference.norm();
            assert!(err < 1e-6, "σ {sigma_angle}: relative gain error {err:e}");
        }
        // Without process noise on w the disturbance gain stays 0.
        q[(2, 2)] = 0.0;
        let r = Matrix2::new(4e-4, 0.0, 0.0, 1e-4);
        let filter = SteadyStateFilter::new(f, g3, h, q, r, "attitude").unwrap();
        assert_eq!(filter.k.row(2).amax(), 0.0);
    }
}
