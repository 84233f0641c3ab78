//! `[position]`: the cascaded PID position loop, and its gains per attitude
//! controller.

use super::error::{Invalid, invalid};
use crate::ControllerKind;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Pid {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

/// Two PIDs in cascade: position error → speed reference → angle (x, y) or
/// thrust (z). PID-1 of the thesis's tables is `outer`, PID-2 `inner`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CascadeGains {
    pub outer: Pid,
    pub inner: Pid,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionGains {
    pub x: CascadeGains,
    pub y: CascadeGains,
    pub z: CascadeGains,
}

impl Default for PositionGains {
    fn default() -> Self {
        let xy = CascadeGains {
            outer: Pid {
                kp: 1.0,
                ki: 0.0,
                kd: 0.0,
            },
            inner: Pid {
                kp: 0.3,
                ki: 0.05,
                kd: 0.0,
            },
        };
        Self {
            x: xy,
            y: xy,
            z: CascadeGains {
                outer: Pid {
                    kp: 2.0,
                    ki: 0.0,
                    kd: 0.0,
                },
                inner: Pid {
                    kp: 4.0,
                    ki: 0.5,
                    kd: 0.0,
                },
            },
        }
    }
}

impl PositionGains {
    /// Every gain finite and >= 0: a negative one turns feedback into
    /// positive feedback.
    pub fn validate(&self) -> Result<(), Invalid> {
        for (axis, c) in [("x", self.x), ("y", self.y), ("z", self.z)] {
            for (stage, pid) in [("outer", c.outer), ("inner", c.inner)] {
                for (term, v) in [("kp", pid.kp), ("ki", pid.ki), ("kd", pid.kd)] {
                    if !(v.is_finite() && v >= 0.0) {
                        return invalid(
                            &format!("{axis}.{stage}.{term}"),
                            format!("gains must be finite and >= 0, got {v}"),
                        );
                    }
                }
            }
        }
        Ok(())
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionSettings {
    /// Largest roll/pitch reference the position loop may ask for, rad.
    pub tilt_limit_rad: f64,
    /// Divide the thrust by cos φ cos θ so tilting does not lose altitude.
    pub tilt_compensation: bool,
    /// Add the trajectory's velocity (speed loop) and acceleration (angle)
    /// as feed-forward terms.
    pub feedforward: bool,
    /// Clamp of each integrator state (anti-windup), in its own units.
    pub integral_limit: f64,
    /// Largest speed reference of the outer loops, m/s.
    pub speed_limit_m_s: f64,
    /// Time constant of the low-pass filter on the measured acceleration the
    /// inner (speed) loops differentiate for their D terms, s.
    pub derivative_filter_s: f64,
    /// Subtract the estimate's disturbance acceleration from the demand
    /// (offset-free), instead of leaving a constant offset to the integrators.
    pub offset_free: bool,
    /// Gains used when no entry for the attitude controller exists.
    pub gains: PositionGains,
    /// Gains per attitude controller (`lmpc`, `fbl-lmpc`, `nmpc`,
    /// `adaptive-fbl-lmpc`), as the
    /// thesis tuned one set per controller (Tables 5.6, 5.9, 5.12).
    pub per_controller: BTreeMap<String, PositionGains>,
}

impl Default for PositionSettings {
    fn default() -> Self {
        Self {
            tilt_limit_rad: 0.5,
            tilt_compensation: true,
            feedforward: false,
            integral_limit: 2.0,
            speed_limit_m_s: 5.0,
            derivative_filter_s: 0.02,
            offset_free: false,
            gains: PositionGains::default(),
            per_controller: BTreeMap::new(),
        }
    }
}

impl PositionSettings {
    pub fn validate(&self) -> Result<(), Invalid> {
        let tilt = self.tilt_limit_rad;
        if !(tilt.is_finite() && tilt > 0.0 && tilt < std::f64::consts::FRAC_PI_2) {
            return invalid("tilt_limit_rad", format!("must be in (0, π/2), got {tilt}"));
        }
        for (name, v) in [
            ("integral_limit", self.integral_limit),
            ("speed_limit_m_s", self.speed_limit_m_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return invalid(name, format!("must be > 0, got {v}"));
            }
        }
        let filter = self.derivative_filter_s;
        if !(filter.is_finite() && filter >= 0.0) {
            return invalid(
                "derivative_filter_s",
                format!("must be a finite time >= 0, got {filter}"),
            );
        }
        // Every name is checked before any gain, so a misspelt controller is
        // reported even when its gains are wrong too.
        for k in self.per_controller.keys() {
            if ControllerKind::from_name(k).is_none() {
                return invalid(
                    &format!("per_controller.{k}"),
                    format!(
                        "unknown controller (expected one of: {})",
                        ControllerKind::mpc_names()
                    ),
                );
            }
        }
        self.gains.validate().map_err(|e| e.within("gains"))?;
        for (k, g) in &self.per_controller {
            g.validate()
                .map_err(|e| e.within(&format!("per_controller.{k}")))?;
        }
        Ok(())
    }
}
