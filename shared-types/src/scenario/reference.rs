//! `[reference]` and `[attitude_tests]`: when and how the references of the
//! tracking flights and of the attitude-only tests move.

use super::error::{Invalid, invalid, short};
use super::limits::MAX_RATE_RAD_S;
use serde::{Deserialize, Serialize};

/// Timing of the tracking references (the thesis's path script;
/// docs/thesis.md, 'Experiment matrix').
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceTiming {
    pub duration_s: f64,
    /// The altitude reference steps to the path's first height here.
    pub takeoff_at_s: f64,
    /// The x–y path starts here; path time is `t − path_start_s`.
    pub path_start_s: f64,
    /// References are sampled every `sample_s` (0 = continuous).
    pub sample_s: f64,
    /// How the reference moves between its samples.
    pub interpolation: SampleInterpolation,
    /// Blend from the take-off point into the path instead of jumping.
    pub smooth_entry: bool,
    /// Duration of the smooth entry blend, s.
    pub smooth_entry_s: f64,
    pub yaw_rad: f64,
    /// Tracking metrics are also reported from this time on (`*_window`
    /// in metrics.json; none for a flight that ends before it), leaving out
    /// the take-off and the jump onto the path, which dominate the whole
    /// flight's maximum error, s.
    pub tracking_window_start_s: f64,
}

impl Default for ReferenceTiming {
    fn default() -> Self {
        Self {
            duration_s: 43.0,
            takeoff_at_s: 1.0,
            path_start_s: 2.0,
            sample_s: 0.1,
            interpolation: SampleInterpolation::default(),
            smooth_entry: false,
            smooth_entry_s: 2.0,
            yaw_rad: 0.0,
            tracking_window_start_s: 5.0,
        }
    }
}

impl ReferenceTiming {
    /// The times on their own; that `sample_s` is not shorter than a plant
    /// step is the scenario's check, which knows the plant.
    pub fn validate(&self) -> Result<(), Invalid> {
        for (name, v) in [
            ("duration_s", self.duration_s),
            ("takeoff_at_s", self.takeoff_at_s),
            ("path_start_s", self.path_start_s),
            ("sample_s", self.sample_s),
            ("smooth_entry_s", self.smooth_entry_s),
            ("tracking_window_start_s", self.tracking_window_start_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return invalid(name, format!("must be a finite time >= 0, got {v}"));
            }
        }
        if self.duration_s <= 0.0 {
            return invalid("duration_s", "must be > 0");
        }
        if self.path_start_s < self.takeoff_at_s {
            return invalid(
                "path_start_s",
                format!(
                    "the path cannot start ({}) before take-off ({})",
                    self.path_start_s, self.takeoff_at_s
                ),
            );
        }
        if !self.yaw_rad.is_finite() {
            return invalid("yaw_rad", "must be finite");
        }
        // A blend of no time divides by zero.
        if self.smooth_entry && self.smooth_entry_s <= 0.0 {
            return invalid("smooth_entry_s", "must be > 0 when smooth_entry is on");
        }
        Ok(())
    }

    /// A sample shorter than a plant step would never be seen.
    pub(super) fn validate_sampling(&self, plant_step_s: f64) -> Result<(), Invalid> {
        let sample = self.sample_s;
        if sample > 0.0 && sample < plant_step_s {
            return invalid(
                "sample_s",
                format!(
                    "must be 0 (continuous) or at least the plant step {plant_step_s} s, got {}",
                    short(sample)
                ),
            );
        }
        Ok(())
    }
}

/// How a sampled reference moves between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SampleInterpolation {
    /// A straight line from each sample to the next: what Simulink's From
    /// Workspace block does by default with the thesis's `timeseries`.
    #[default]
    Linear,
    /// Each sample held until the next (a staircase). The position loop
    /// turns every step into a jump of its tilt command, so roll and pitch
    /// torques saw at the sample rate.
    Hold,
}

/// References of the attitude-only tests (docs/thesis.md, 'Experiment
/// matrix').
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeTestSettings {
    pub duration_s: f64,
    /// Simultaneous step on roll, pitch and yaw, rad.
    pub step_rad: f64,
    pub step_at_s: f64,
    pub sine_amplitude_rad: f64,
    pub sine_rate_rad_s: f64,
}

impl Default for AttitudeTestSettings {
    fn default() -> Self {
        Self {
            duration_s: 10.0,
            step_rad: 1.0,
            step_at_s: 0.0,
            sine_amplitude_rad: 1.0,
            sine_rate_rad_s: 1.0,
        }
    }
}

impl AttitudeTestSettings {
    pub fn validate(&self) -> Result<(), Invalid> {
        for (name, v) in [
            ("duration_s", self.duration_s),
            ("step_rad", self.step_rad),
            ("step_at_s", self.step_at_s),
            ("sine_amplitude_rad", self.sine_amplitude_rad),
            ("sine_rate_rad_s", self.sine_rate_rad_s),
        ] {
            if !v.is_finite() {
                return invalid(name, format!("must be finite, got {v}"));
            }
        }
        if self.duration_s <= 0.0 {
            return invalid("duration_s", "must be > 0");
        }
        for (name, v) in [
            ("step_rad", self.step_rad),
            ("sine_amplitude_rad", self.sine_amplitude_rad),
        ] {
            if v.abs() > std::f64::consts::PI {
                return invalid(
                    name,
                    format!(
                        "an attitude test turns at most half a turn (π rad), got {}",
                        short(v)
                    ),
                );
            }
        }
        let rate = self.sine_rate_rad_s;
        if rate.abs() > MAX_RATE_RAD_S {
            return invalid(
                "sine_rate_rad_s",
                format!(
                    "must be within ±{MAX_RATE_RAD_S} rad/s, got {}",
                    short(rate)
                ),
            );
        }
        Ok(())
    }
}
