//! `[plant]`: which model is integrated, and its step.

use super::error::{Invalid, invalid};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PlantModel {
    /// Thesis eq. 3.42: Euler-angle rates stand in for body rates.
    #[default]
    Thesis,
    /// Rigid body with body rates, T matrix, gyroscopic term, drag and rotor lag.
    Full,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSettings {
    pub model: PlantModel,
    /// RK4 step, s. Every controller sample time must be a multiple of it.
    pub step_s: f64,
}

impl Default for PlantSettings {
    fn default() -> Self {
        Self {
            model: PlantModel::Thesis,
            step_s: 0.001,
        }
    }
}

impl PlantSettings {
    pub fn validate(&self) -> Result<(), Invalid> {
        let step = self.step_s;
        if !(step.is_finite() && step > 0.0) {
            return invalid("step_s", format!("must be > 0, got {step}"));
        }
        Ok(())
    }
}
