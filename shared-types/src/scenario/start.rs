//! `start` of an experiment: the vehicle already in the air (a throw, a
//! recovery), instead of at rest on the ground with the rotors stopped.

use super::error::{Invalid, invalid};
use super::limits::ENVELOPE_RADIUS_M;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// The state a flight starts from, rotors at hover speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct StartState {
    /// World frame, m.
    pub position_m: [f64; 3],
    /// World frame, m/s.
    pub velocity_m_s: [f64; 3],
    /// `[roll, pitch, yaw]`, rad.
    pub attitude_rad: [f64; 3],
    /// Body rates `[p, q, r]`, rad/s.
    pub body_rates_rad_s: [f64; 3],
}

impl StartState {
    /// Inside the envelope a flight is judged by: |roll|, |pitch| < π/2,
    /// above the ground, within the envelope radius.
    pub fn validate(&self) -> Result<(), Invalid> {
        for (key, v) in [
            ("position_m", self.position_m),
            ("velocity_m_s", self.velocity_m_s),
            ("attitude_rad", self.attitude_rad),
            ("body_rates_rad_s", self.body_rates_rad_s),
        ] {
            if v.iter().any(|x| !x.is_finite()) {
                return invalid(key, format!("must be finite, got {v:?}"));
            }
        }
        let [roll, pitch, _] = self.attitude_rad;
        if roll.abs() >= FRAC_PI_2 || pitch.abs() >= FRAC_PI_2 {
            return invalid(
                "attitude_rad",
                format!(
                    "roll and pitch must be within (−π/2, π/2), where the flight envelope ends; got {:?}",
                    self.attitude_rad
                ),
            );
        }
        if self.position_m[2] < 0.0 {
            return invalid(
                "position_m",
                format!(
                    "z is height above the ground, >= 0; got {}",
                    self.position_m[2]
                ),
            );
        }
        let distance = self.position_m.iter().map(|p| p * p).sum::<f64>().sqrt();
        if distance > 0.5 * ENVELOPE_RADIUS_M {
            return invalid(
                "position_m",
                format!(
                    "{distance} m from the origin; start within {} m, half the envelope",
                    0.5 * ENVELOPE_RADIUS_M
                ),
            );
        }
        Ok(())
    }
}
