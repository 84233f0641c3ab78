//! `[sensors]`: the noise on what the plant measures.

use super::error::Invalid;
use super::limits::standard_deviations;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSettings {
    pub attitude_sigma_rad: f64,
    pub body_rate_sigma_rad_s: f64,
    pub position_sigma_m: f64,
    /// Seed of the noise generators; the same seed gives the same flight.
    pub seed: u64,
}

impl Default for SensorSettings {
    fn default() -> Self {
        Self {
            attitude_sigma_rad: 0.0,
            body_rate_sigma_rad_s: 0.0,
            position_sigma_m: 0.0,
            seed: 1,
        }
    }
}

impl SensorSettings {
    pub fn validate(&self) -> Result<(), Invalid> {
        standard_deviations(&[
            ("attitude_sigma_rad", self.attitude_sigma_rad),
            ("body_rate_sigma_rad_s", self.body_rate_sigma_rad_s),
            ("position_sigma_m", self.position_sigma_m),
        ])
    }
}
