//! `[estimator]`: how the state is estimated from the measurements.

use super::error::{Invalid, invalid};
use super::limits::standard_deviations;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorMode {
    #[default]
    Kalman,
    /// Pass the measurements through (reproduces the thesis's ideal states).
    Truth,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSettings {
    pub mode: EstimatorMode,
    /// Process noise on angular acceleration, rad/s².
    pub angular_accel_sigma_rad_s2: f64,
    /// Process noise on linear acceleration, m/s².
    pub accel_sigma_m_s2: f64,
    /// Estimate a slowly varying angular-acceleration disturbance per axis
    /// (unmodelled torques), so the attitude estimates stay unbiased. (An
    /// offset on the measured angles themselves is not observable from an
    /// angle sensor and a rate gyro: it is indistinguishable from the angle.)
    pub disturbance_state: bool,
    /// Random-walk rate of that disturbance, rad/s² per √s.
    pub disturbance_walk_sigma_rad_s2: f64,
    /// Estimate a slowly varying disturbance acceleration per world axis
    /// (wind, pushes, payload, model error), published as
    /// `StateEstimate::accel_disturbance`: a third state of the position
    /// filter in Kalman mode, a low-pass disturbance observer in truth mode.
    /// What `position.offset_free` subtracts; off, it is 0.
    pub accel_disturbance_state: bool,
    /// Kalman mode: random-walk rate of that disturbance, m/s² per √s.
    pub accel_disturbance_walk_sigma_m_s2: f64,
    /// Truth mode: time constant of the observer's low-pass filter, s.
    pub accel_disturbance_filter_s: f64,
    /// `[estimator.parameters]`: the online estimate of mass and inertia.
    pub parameters: ParameterEstimatorSettings,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        Self {
            mode: EstimatorMode::Kalman,
            angular_accel_sigma_rad_s2: 5.0,
            accel_sigma_m_s2: 2.0,
            disturbance_state: true,
            disturbance_walk_sigma_rad_s2: 0.5,
            accel_disturbance_state: false,
            accel_disturbance_walk_sigma_m_s2: 0.5,
            accel_disturbance_filter_s: 0.2,
            parameters: ParameterEstimatorSettings::default(),
        }
    }
}

impl EstimatorSettings {
    pub fn validate(&self) -> Result<(), Invalid> {
        standard_deviations(&[
            (
                "angular_accel_sigma_rad_s2",
                self.angular_accel_sigma_rad_s2,
            ),
            ("accel_sigma_m_s2", self.accel_sigma_m_s2),
            (
                "disturbance_walk_sigma_rad_s2",
                self.disturbance_walk_sigma_rad_s2,
            ),
            (
                "accel_disturbance_walk_sigma_m_s2",
                self.accel_disturbance_walk_sigma_m_s2,
            ),
        ])?;
        let filter = self.accel_disturbance_filter_s;
        if !(filter.is_finite() && filter >= 0.0) {
            return invalid(
                "accel_disturbance_filter_s",
                format!("must be a finite time >= 0, got {filter}"),
            );
        }
        self.parameters
            .validate()
            .map_err(|e| e.within("parameters"))
    }

    /// Whether the estimate carries a disturbance acceleration for an
    /// offset-free position loop to subtract (a Kalman state without a
    /// random walk stays at 0).
    pub fn estimates_accel_disturbance(&self) -> bool {
        self.accel_disturbance_state
            && (self.mode == EstimatorMode::Truth || self.accel_disturbance_walk_sigma_m_s2 > 0.0)
    }
}

/// `[estimator.parameters]`: recursive least squares of the mass and the
/// three principal inertias (quadmpc_estimator::parameters). Each parameter
/// is estimated as its ratio to the nominal `[vehicle]` value; the
/// standard deviations below are of that ratio.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParameterEstimatorSettings {
    /// Memory of the exponential forgetting, s: the forgetting factor is
    /// λ = 1 − Ts/memory_s per sample, so the memory is the same at any
    /// sample time.
    pub memory_s: f64,
    /// Standard deviation of the prior around nominal, relative; also the
    /// cap of the covariance (a long unexcited stretch cannot wind it up
    /// further).
    pub initial_sigma: f64,
    /// Floor of the standard deviation, relative: the estimate keeps
    /// listening to new samples, so it follows a payload change.
    pub sigma_floor: f64,
    /// `[lowest, highest]` factor of the nominal value an estimate may take.
    pub bounds: [f64; 2],
    /// Noise of the specific force along the thrust axis taken from the
    /// estimated velocities' differences, m/s².
    pub accel_noise_m_s2: f64,
    /// Noise of the angular acceleration taken from the measured rates'
    /// differences, rad/s².
    pub angular_accel_noise_rad_s2: f64,
    /// An axis's inertia is updated only when the nominal model's angular
    /// acceleration of the applied torque (coupling included) exceeds this,
    /// rad/s²: hover tells nothing about the inertia.
    pub excitation_rad_s2: f64,
}

impl Default for ParameterEstimatorSettings {
    fn default() -> Self {
        Self {
            memory_s: 2.0,
            initial_sigma: 0.3,
            sigma_floor: 0.01,
            bounds: [0.5, 2.0],
            accel_noise_m_s2: 0.5,
            angular_accel_noise_rad_s2: 5.0,
            excitation_rad_s2: 2.0,
        }
    }
}

impl ParameterEstimatorSettings {
    pub fn validate(&self) -> Result<(), Invalid> {
        let positive = [
            ("memory_s", self.memory_s),
            ("initial_sigma", self.initial_sigma),
            ("accel_noise_m_s2", self.accel_noise_m_s2),
            (
                "angular_accel_noise_rad_s2",
                self.angular_accel_noise_rad_s2,
            ),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return invalid(key, format!("must be > 0, got {v}"));
            }
        }
        let floor = self.sigma_floor;
        if !(floor.is_finite() && (0.0..=self.initial_sigma).contains(&floor)) {
            return invalid(
                "sigma_floor",
                format!(
                    "must be in [0, initial_sigma = {}], got {floor}",
                    self.initial_sigma
                ),
            );
        }
        let [lo, hi] = self.bounds;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= 1.0 && 1.0 <= hi) {
            return invalid(
                "bounds",
                format!(
                    "must be [lowest, highest] with 0 < lowest <= 1 <= highest, got {:?}",
                    self.bounds
                ),
            );
        }
        let e = self.excitation_rad_s2;
        if !(e.is_finite() && e >= 0.0) {
            return invalid("excitation_rad_s2", format!("must be >= 0, got {e}"));
        }
        Ok(())
    }
}
