//! `[controllers]`: the settings of each attitude MPC and of the plant's
//! fallback PD.

use super::error::{Invalid, invalid};
use crate::ControllerKind;
use crate::outputs::HorizonSettings;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FblInputLimits {
    /// The thesis: the QP ignores the torque limits; clip after mapping back.
    #[default]
    Clip,
    /// Bounds on v computed from the current state, so the QP respects the
    /// torque limits over the first move.
    StateDependent,
}

/// How FBL+LMPC reads `r`: a weight on Δv is per (rad/s²)², one on a
/// torque move per (N·m)², and Δv = ΔU/I.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FblWeightUnits {
    /// `r` weighs torque moves, as for LMPC; applied to Δv as r·I²
    /// (Δv = ΔU/I), so the same numbers mean the same for both controllers.
    #[default]
    Torque,
    /// `r` weighs Δv literally (the thesis used the same numbers for both).
    Virtual,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NmpcMode {
    /// Real-time iteration: one SQP step per sample.
    #[default]
    Rti,
    /// SQP until the step is below the tolerance or the iteration cap.
    Converged,
}

/// The model NMPC predicts the attitude with (docs/controllers.md, 'NMPC
/// on the rigid-body model').
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NmpcPrediction {
    /// The thesis's attitude model f1 (eq. 3.38): Euler angles whose rates
    /// obey Euler's equations, exact near hover only.
    #[default]
    Thesis,
    /// The rigid body the full plant integrates: η̇ = T(η)·ω and Euler's
    /// equations in the body rates ω.
    RigidBody,
}

/// The input constraints an MPC's QP knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RotorLimits {
    /// The thesis: each torque in its own box, derived at hover, so the
    /// axes stay separate QPs; the mixer may not deliver all three at once.
    #[default]
    Boxes,
    /// 0 ≤ ωᵢ² ≤ ωmax² for each rotor through the mixer, at the commanded
    /// thrust: what the rotors can really deliver, coupling the axes.
    Coupled,
}

/// Settings of one attitude MPC. Keys marked "fbl-lmpc only" (which
/// adaptive-fbl-lmpc reads too) or "nmpc only" are ignored by the other
/// controllers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcSettings {
    pub ts_s: f64,
    pub np: u32,
    pub nc: u32,
    /// Weights on `[roll, pitch, yaw]` tracking error.
    pub q: [f64; 3],
    /// Weights on input moves `[ΔU2, ΔU3, ΔU4]` (or Δv for FBL).
    pub r: [f64; 3],
    /// Keep |φ|,|θ| < π/2 over the horizon, and turn less than half a turn
    /// in yaw from the current heading (soft, with slack).
    pub angle_limits: bool,
    /// Weight of the angle-limit slack.
    pub slack_weight: f64,
    /// The torque constraints: per-axis boxes (thesis) or the rotors'
    /// (with the boxes; for fbl-lmpc both enter its QP through the map at
    /// the current rates, whatever `input_limits` says).
    pub rotor_limits: RotorLimits,
    /// Add the estimate's angular-acceleration disturbance to the
    /// prediction, held over the horizon (offset-free MPC).
    pub offset_free: bool,
    /// fbl-lmpc only.
    pub input_limits: FblInputLimits,
    /// fbl-lmpc only: the units `r` is given in.
    pub fbl_r_units: FblWeightUnits,
    /// nmpc only.
    pub mode: NmpcMode,
    /// nmpc only: SQP iteration cap in converged mode.
    pub max_iterations: u32,
    /// nmpc only: converged when the step's ∞-norm is below this.
    pub tolerance: f64,
    /// nmpc only: the prediction model.
    pub prediction: NmpcPrediction,
}

impl MpcSettings {
    fn with(ts_s: f64, np: u32, nc: u32) -> Self {
        Self {
            ts_s,
            np,
            nc,
            q: [1.0; 3],
            r: [0.1; 3],
            angle_limits: true,
            slack_weight: 1.0e4,
            rotor_limits: RotorLimits::Boxes,
            offset_free: false,
            input_limits: FblInputLimits::Clip,
            fbl_r_units: FblWeightUnits::Torque,
            mode: NmpcMode::Rti,
            max_iterations: 10,
            tolerance: 1.0e-6,
            prediction: NmpcPrediction::Thesis,
        }
    }

    pub fn horizon(&self) -> HorizonSettings {
        HorizonSettings {
            ts_s: self.ts_s,
            np: self.np,
            nc: self.nc,
        }
    }

    /// The plant step comes in because the plant integrates whole steps
    /// between two control samples: the sample time must be a multiple of it.
    pub fn validate(&self, plant_step_s: f64) -> Result<(), Invalid> {
        self.validate_timing(plant_step_s)?;
        if self.q.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return invalid("q", format!("weights must be >= 0, got {:?}", self.q));
        }
        if self.r.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return invalid(
                "r",
                format!(
                    "move weights must be > 0 (the QP needs them), got {:?}",
                    self.r
                ),
            );
        }
        if !(self.slack_weight.is_finite() && self.slack_weight > 0.0) {
            return invalid(
                "slack_weight",
                format!("must be > 0, got {}", self.slack_weight),
            );
        }
        if self.max_iterations == 0 {
            return invalid("max_iterations", "must be at least 1");
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return invalid("tolerance", format!("must be > 0, got {}", self.tolerance));
        }
        Ok(())
    }

    /// The sample time and the horizons.
    fn validate_timing(&self, plant_step_s: f64) -> Result<(), Invalid> {
        let (ts, np, nc) = (self.ts_s, self.np, self.nc);
        if !(ts.is_finite() && ts > 0.0) {
            return invalid("ts_s", format!("the sample time must be > 0, got {ts}"));
        }
        let ratio = ts / plant_step_s;
        if !ratio.is_finite() || (ratio - ratio.round()).abs() > 1e-6 || ratio.round() < 1.0 {
            return invalid(
                "ts_s",
                format!(
                    "the sample time {ts} s must be a whole multiple of the plant step {plant_step_s} s"
                ),
            );
        }
        if np == 0 {
            return invalid("np", "the prediction horizon must be at least 1");
        }
        if nc == 0 {
            return invalid("nc", "the control horizon must be at least 1");
        }
        if nc > np {
            return invalid(
                "nc",
                format!("the control horizon ({nc}) cannot exceed the prediction horizon ({np})"),
            );
        }
        if np > 200 {
            return invalid(
                "np",
                format!(
                    "a horizon of {np} steps is beyond what this tool solves in time (max 200)"
                ),
            );
        }
        Ok(())
    }
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self::with(0.01, 30, 6)
    }
}

/// The permanent fallback attitude controller: a PD on each axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FallbackSettings {
    /// Natural frequency of each closed axis, rad/s.
    pub bandwidth_rad_s: f64,
    pub damping: f64,
}

impl Default for FallbackSettings {
    fn default() -> Self {
        Self {
            bandwidth_rad_s: 12.0,
            damping: 0.9,
        }
    }
}

impl FallbackSettings {
    pub fn validate(&self) -> Result<(), Invalid> {
        if !(self.bandwidth_rad_s.is_finite() && self.bandwidth_rad_s > 0.0) {
            return invalid("bandwidth_rad_s", "must be > 0");
        }
        if !(self.damping.is_finite() && self.damping > 0.0) {
            return invalid("damping", "must be > 0");
        }
        Ok(())
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSettings {
    pub lmpc: MpcSettings,
    #[serde(rename = "fbl-lmpc")]
    pub fbl_lmpc: MpcSettings,
    pub nmpc: MpcSettings,
    /// FBL+LMPC on the online parameter estimate: the same keys as
    /// `fbl-lmpc`, and its defaults.
    #[serde(rename = "adaptive-fbl-lmpc")]
    pub adaptive_fbl_lmpc: MpcSettings,
    pub fallback: FallbackSettings,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            lmpc: MpcSettings::with(0.01, 30, 6),
            fbl_lmpc: MpcSettings::with(0.01, 30, 6),
            nmpc: MpcSettings::with(0.01, 20, 6),
            adaptive_fbl_lmpc: MpcSettings::with(0.01, 30, 6),
            fallback: FallbackSettings::default(),
        }
    }
}

impl ControllerSettings {
    pub fn get(&self, kind: ControllerKind) -> Option<&MpcSettings> {
        match kind {
            ControllerKind::Lmpc => Some(&self.lmpc),
            ControllerKind::FblLmpc => Some(&self.fbl_lmpc),
            ControllerKind::Nmpc => Some(&self.nmpc),
            ControllerKind::AdaptiveFblLmpc => Some(&self.adaptive_fbl_lmpc),
            ControllerKind::FallbackPd => None,
        }
    }

    /// Every MPC (see [`MpcSettings::validate`] for the plant step), then the
    /// fallback.
    pub fn validate(&self, plant_step_s: f64) -> Result<(), Invalid> {
        for kind in ControllerKind::MPC {
            let s = self.get(kind).expect("MPC settings");
            s.validate(plant_step_s)
                .map_err(|e| e.within(kind.name()))?;
        }
        self.fallback.validate().map_err(|e| e.within("fallback"))
    }
}
