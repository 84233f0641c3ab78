//! Online estimate of the vehicle's mass and principal inertias
//! (`[estimator.parameters]`; docs/thesis.md, 'Adaptive FBL+LMPC').
//!
//! **Regressions.** Each parameter has a scalar regression of its own, in
//! the inverse: the measured acceleration is the nominal model's
//! acceleration φ (known input over the nominal parameter) times the ratio
//! ρ = nominal/true, y = ρ·φ + noise.
//!
//! - mass, from the thrust-axis dynamics m·(a + g·e3) = U1·R·e3: the
//!   specific force along the thrust axis y = (R·e3)ᵀ(a + g·e3), with a the
//!   difference of the estimated velocities over the sample, and
//!   φ = U1/m_nominal. Gravity excites it at hover; it is updated only in
//!   the air (on the ground the ground carries the weight).
//! - inertia per axis, from the attitude model the controllers use
//!   (Euler-rate form, `AttitudeCoefficients`): I_x·φ̈ = U2 + (I_y − I_z)·θ̇ψ̇
//!   and its cyclic permutations, with φ̈ the difference of the measured
//!   Euler rates (gyro through T) and the coupling at the midpoint rates
//!   with the other two axes' current estimates. Updated only when the
//!   nominal angular acceleration |φ| exceeds `excitation_rad_s2`: hover
//!   gives no information about the inertia, and an unexcited sample would
//!   only let unmodelled torques pull the estimate.
//!
//! Why the inverse: the input side (commanded wrench over the nominal
//! parameter) is known exactly and the noise sits in the differenced
//! measurement, so least squares is unbiased; regressing m on a noisy
//! acceleration would shrink the estimate (errors in the regressor). Why
//! one regression per parameter instead of augmenting the Kalman filter's
//! state: the filter stays linear with its constant gain, and each
//! parameter gets its own excitation test.
//!
//! **Recursive least squares** with exponential forgetting,
//! λ = 1 − Ts/`memory_s`, on y and φ normalised by their noise σ: the
//! covariance P is then the variance of ρ. Forgetting only with
//! excitation (no covariance windup while hovering), P capped at the prior
//! `initial_sigma²` and floored at `sigma_floor²` (it keeps listening, so it
//! follows a payload change), ρ bounded so the estimate stays within
//! `bounds` times nominal.

use crate::EstimatorError;
use nalgebra::Vector3;
use quadmpc_model::{euler_rate_matrix, rotation};
use shared_types::scenario::{FlightPlan, ParameterEstimatorSettings};
use shared_types::{ParameterEstimate, SensorReading, Stamp, StateEstimate, VehicleParams};

/// Estimated altitude above which the vehicle is taken to fly, m.
const AIRBORNE_M: f64 = 0.05;

/// Index of the mass in the parameter arrays; the inertias follow.
const MASS: usize = 0;

/// What one sample hands the next.
#[derive(Debug, Clone, Copy)]
struct Sample {
    tick: u64,
    thrust_axis: Vector3<f64>,
    euler_rates: Vector3<f64>,
    velocity: Vector3<f64>,
    altitude_m: f64,
}

/// One scalar recursive least-squares estimate of a ratio ρ.
#[derive(Debug, Clone, Copy)]
struct Ratio {
    value: f64,
    variance: f64,
    updates: u32,
}

/// Recursive least squares of mass and inertia; see the module documentation.
#[derive(Debug, Clone)]
pub struct ParameterEstimator {
    mass_kg: f64,
    inertia_kg_m2: [f64; 3],
    gravity: f64,
    ts: f64,
    forgetting: f64,
    settings: ParameterEstimatorSettings,
    /// `[mass, Ixx, Iyy, Izz]`.
    ratios: [Ratio; 4],
    prev: Option<Sample>,
}

impl ParameterEstimator {
    /// The estimator of one flight: the plan's nominal vehicle as the prior.
    pub fn for_flight(plan: &FlightPlan) -> Result<Self, EstimatorError> {
        Self::new(&plan.estimator.parameters, &plan.vehicle, plan.ts_s())
    }

    /// `ts_s` is the interval between readings.
    pub fn new(
        settings: &ParameterEstimatorSettings,
        nominal: &VehicleParams,
        ts_s: f64,
    ) -> Result<Self, EstimatorError> {
        if !(ts_s.is_finite() && ts_s > 0.0 && settings.memory_s > ts_s) {
            return Err(EstimatorError::Settings(
                "parameters.memory_s",
                format!(
                    "must be longer than the sample time {ts_s} s, got {}",
                    settings.memory_s
                ),
            ));
        }
        let prior = Ratio {
            value: 1.0,
            variance: settings.initial_sigma.powi(2),
            updates: 0,
        };
        Ok(Self {
            mass_kg: nominal.mass_kg,
            inertia_kg_m2: nominal.inertia_kg_m2,
            gravity: nominal.gravity_m_s2,
            ts: ts_s,
            forgetting: 1.0 - ts_s / settings.memory_s,
            settings: settings.clone(),
            ratios: [prior; 4],
            prev: None,
        })
    }

    /// The estimate after this sample's reading and state estimate (the
    /// reading's `applied` is the wrench over the interval that ended at it).
    pub fn step(&mut self, reading: &SensorReading, est: &StateEstimate) -> ParameterEstimate {
        let [roll, pitch, _] = reading.attitude;
        let now = Sample {
            tick: reading.stamp.tick,
            thrust_axis: rotation(reading.attitude) * Vector3::z(),
            euler_rates: euler_rate_matrix(roll, pitch) * Vector3::from(reading.body_rates),
            velocity: Vector3::from(est.velocity),
            altitude_m: est.position[2],
        };
        if let Some(prev) = self.prev.filter(|p| now.tick == p.tick.wrapping_add(1)) {
            self.update_mass(&prev, &now, reading.applied[0]);
            self.update_inertia(&prev, &now, &reading.applied);
        }
        self.prev = Some(now);
        self.estimate(Stamp::new(reading.stamp.tick, reading.stamp.sim_time_s))
    }

    fn update_mass(&mut self, prev: &Sample, now: &Sample, thrust_n: f64) {
        if prev.altitude_m.min(now.altitude_m) <= AIRBORNE_M || thrust_n <= 0.0 {
            return;
        }
        let axis = (prev.thrust_axis + now.thrust_axis).normalize();
        let accel = (now.velocity - prev.velocity) / self.ts;
        let specific_force = axis.dot(&(accel + Vector3::z() * self.gravity));
        let sigma = self.settings.accel_noise_m_s2;
        self.update(MASS, specific_force, thrust_n / self.mass_kg, sigma);
    }

    fn update_inertia(&mut self, prev: &Sample, now: &Sample, applied: &[f64; 4]) {
        let rates = (prev.euler_rates + now.euler_rates) / 2.0;
        let angular_accel = (now.euler_rates - prev.euler_rates) / self.ts;
        let inertia = self.inertia_estimate();
        for axis in 0..3 {
            let (j, k) = ((axis + 1) % 3, (axis + 2) % 3);
            let coupling = (inertia[j] - inertia[k]) * rates[j] * rates[k];
            let nominal_accel = (applied[1 + axis] + coupling) / self.inertia_kg_m2[axis];
            if nominal_accel.abs() < self.settings.excitation_rad_s2.max(f64::MIN_POSITIVE) {
                continue;
            }
            let sigma = self.settings.angular_accel_noise_rad_s2;
            self.update(1 + axis, angular_accel[axis], nominal_accel, sigma);
        }
    }

    /// One RLS step of ratio `i` on y = ρ·φ with noise σ.
    fn update(&mut self, i: usize, y: f64, phi: f64, sigma: f64) {
        let s = &self.settings;
        let (lowest, highest) = (1.0 / s.bounds[1], 1.0 / s.bounds[0]);
        let (cap, floor) = (s.initial_sigma.powi(2), s.sigma_floor.powi(2));
        let (y, phi) = (y / sigma, phi / sigma);
        if !(y.is_finite() && phi.is_finite()) {
            return;
        }
        let r = &mut self.ratios[i];
        let p = (r.variance / self.forgetting).min(cap);
        let gain = p * phi / (1.0 + phi * phi * p);
        r.value = (r.value + gain * (y - phi * r.value)).clamp(lowest, highest);
        r.variance = ((1.0 - gain * phi) * p).max(floor);
        r.updates += 1;
    }

    fn inertia_estimate(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| self.inertia_kg_m2[i] / self.ratios[1 + i].value)
    }

    fn estimate(&self, stamp: Stamp) -> ParameterEstimate {
        ParameterEstimate {
            stamp,
            mass_kg: self.mass_kg / self.ratios[MASS].value,
            inertia_kg_m2: self.inertia_estimate(),
            relative_sigma: self.ratios.map(|r| r.variance.sqrt() / r.value),
            updates: self.ratios.map(|r| r.updates),
        }
    }
}

#[cfg(test)]
mod tests;
