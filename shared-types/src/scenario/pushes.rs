//! `[[pushes]]`: external impulses on the plant, a force (world frame) and
//! a torque (body frame) held over `[at_s, at_s + duration_s)`.

use super::error::{Invalid, invalid};
use super::limits::MAX_EVENTS;
use super::wind::{positive, time};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    pub at_s: f64,
    pub duration_s: f64,
    /// World frame, N.
    #[serde(default)]
    pub force_n: [f64; 3],
    /// Body frame, N·m.
    #[serde(default)]
    pub torque_nm: [f64; 3],
}

impl Push {
    /// Whether the push acts at time `t`.
    pub fn acts_at(&self, t: f64) -> bool {
        t >= self.at_s && t < self.at_s + self.duration_s
    }

    pub fn validate(&self) -> Result<(), Invalid> {
        time("at_s", self.at_s)?;
        positive("duration_s", self.duration_s)?;
        for (key, v) in [("force_n", self.force_n), ("torque_nm", self.torque_nm)] {
            if v.iter().any(|c| !c.is_finite()) {
                return invalid(key, format!("must be finite, got {v:?}"));
            }
        }
        Ok(())
    }
}

/// The scenario's list, keys `pushes[i]...`.
pub(super) fn validate_pushes(pushes: &[Push]) -> Result<(), Invalid> {
    if pushes.len() > MAX_EVENTS {
        return invalid(
            "pushes",
            format!("{} pushes; at most {MAX_EVENTS}", pushes.len()),
        );
    }
    for (i, p) in pushes.iter().enumerate() {
        p.validate()
            .map_err(|e| e.within(&format!("pushes[{i}]")))?;
    }
    Ok(())
}
