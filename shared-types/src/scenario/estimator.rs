//! `[estimator]`: how the state is estimated from the measurements.

use super::error::Invalid;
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
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        Self {
            mode: EstimatorMode::Kalman,
            angular_accel_sigma_rad_s2: 5.0,
            accel_sigma_m_s2: 2.0,
            disturbance_state: true,
            disturbance_walk_sigma_rad_s2: 0.5,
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
        ])
    }
}
