//! `[wind]`: the air the plant flies through, world frame, m/s, the sum of
//! its parts (docs/robustness.md, 'Wind kinds' and 'Dryden turbulence'). The
//! plant feels it through drag on the air-relative velocity
//! (docs/robustness.md, 'Wind through drag'); the controllers do not see it.

use super::error::{Invalid, invalid};
use super::limits::MAX_EVENTS;
use serde::{Deserialize, Serialize};

/// Largest wind speed of any part, m/s: beyond a hurricane's, so a larger
/// one is a typo.
pub const MAX_WIND_M_S: f64 = 100.0;

/// One foot, m: the Dryden model is written in feet.
pub const FOOT_M: f64 = 0.3048;

/// Highest altitude of the low-altitude Dryden model, m (1000 ft).
pub const MAX_TURBULENCE_ALTITUDE_M: f64 = 1000.0 * FOOT_M;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct WindSettings {
    /// Constant part, m/s.
    pub mean_m_s: [f64; 3],
    /// Each adds `change_m_s` from `at_s` on.
    pub steps: Vec<WindStep>,
    pub sinusoid: Option<WindSinusoid>,
    /// Discrete 1 − cos gusts.
    pub gusts: Vec<Gust>,
    /// Dryden turbulence around the mean.
    pub turbulence: Option<Turbulence>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindStep {
    pub at_s: f64,
    pub change_m_s: [f64; 3],
}

/// `amplitude · sin(2π t / period + phase)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSinusoid {
    pub amplitude_m_s: [f64; 3],
    pub period_s: f64,
    #[serde(default)]
    pub phase_rad: f64,
}

/// Rises as (peak/2)(1 − cos(π (t − at)/rise)) over `rise_s` seconds, holds
/// `peak_m_s` for `hold_s`, falls back the same way.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gust {
    pub at_s: f64,
    pub peak_m_s: [f64; 3],
    pub rise_s: f64,
    #[serde(default)]
    pub hold_s: f64,
}

/// MIL-F-8785C's wind speeds at 20 ft: 15, 30 and 45 kt.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TurbulenceIntensity {
    Light,
    Moderate,
    Severe,
}

impl TurbulenceIntensity {
    /// W20, m/s.
    pub fn w20_m_s(self) -> f64 {
        const KNOT_M_S: f64 = 1852.0 / 3600.0;
        KNOT_M_S
            * match self {
                Self::Light => 15.0,
                Self::Moderate => 30.0,
                Self::Severe => 45.0,
            }
    }
}

/// Dryden turbulence, MIL-F-8785C low altitude: `intensity` or `w20_m_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Turbulence {
    #[serde(default)]
    pub intensity: Option<TurbulenceIntensity>,
    #[serde(default)]
    pub w20_m_s: Option<f64>,
    /// Altitude h of the model, m; `None`: the flight's reference altitude.
    /// Floored at 10 ft; it does not follow the vehicle.
    #[serde(default)]
    pub altitude_m: Option<f64>,
    /// The series depends only on this seed and the scenario.
    #[serde(default = "one")]
    pub seed: u64,
}

fn one() -> u64 {
    1
}

impl Turbulence {
    /// W20, m/s, from whichever of the two keys is set.
    pub fn resolved_w20_m_s(&self) -> f64 {
        self.w20_m_s
            .or(self.intensity.map(TurbulenceIntensity::w20_m_s))
            .unwrap_or(0.0)
    }

    pub fn validate(&self) -> Result<(), Invalid> {
        match (self.intensity, self.w20_m_s) {
            (Some(_), Some(_)) => return invalid("w20_m_s", "set intensity or w20_m_s, not both"),
            (None, None) => {
                return invalid("", "set intensity (light, moderate, severe) or w20_m_s");
            }
            (None, Some(w)) if !(w.is_finite() && w > 0.0 && w <= MAX_WIND_M_S) => {
                return invalid(
                    "w20_m_s",
                    format!("must be within (0, {MAX_WIND_M_S}] m/s, got {w}"),
                );
            }
            _ => {}
        }
        if let Some(h) = self.altitude_m
            && !(h.is_finite() && (0.0..=MAX_TURBULENCE_ALTITUDE_M).contains(&h))
        {
            return invalid(
                "altitude_m",
                format!(
                    "must be within [0, {MAX_TURBULENCE_ALTITUDE_M}] m (the low-altitude model, below 1000 ft), got {h}"
                ),
            );
        }
        Ok(())
    }
}

impl WindSettings {
    /// Whether any part of the wind is set (a zero mean alone is not).
    pub fn is_set(&self) -> bool {
        self.mean_m_s != [0.0; 3]
            || !self.steps.is_empty()
            || self.sinusoid.is_some()
            || !self.gusts.is_empty()
            || self.turbulence.is_some()
    }

    /// Times of the steps and gusts, with their keys, for the check that
    /// they fall within every flight.
    pub fn times(&self) -> impl Iterator<Item = (String, f64)> + '_ {
        let steps =
            (self.steps.iter().enumerate()).map(|(i, s)| (format!("steps[{i}].at_s"), s.at_s));
        let gusts =
            (self.gusts.iter().enumerate()).map(|(i, g)| (format!("gusts[{i}].at_s"), g.at_s));
        steps.chain(gusts)
    }

    pub fn validate(&self) -> Result<(), Invalid> {
        wind_vector("mean_m_s", self.mean_m_s)?;
        for (list, n) in [("steps", self.steps.len()), ("gusts", self.gusts.len())] {
            if n > MAX_EVENTS {
                return invalid(list, format!("{n} entries; at most {MAX_EVENTS}"));
            }
        }
        for (i, s) in self.steps.iter().enumerate() {
            time("at_s", s.at_s)
                .and_then(|()| wind_vector("change_m_s", s.change_m_s))
                .map_err(|e| e.within(&format!("steps[{i}]")))?;
        }
        if let Some(s) = &self.sinusoid {
            validate_sinusoid(s).map_err(|e| e.within("sinusoid"))?;
        }
        for (i, g) in self.gusts.iter().enumerate() {
            validate_gust(g).map_err(|e| e.within(&format!("gusts[{i}]")))?;
        }
        if let Some(t) = &self.turbulence {
            t.validate().map_err(|e| e.within("turbulence"))?;
        }
        Ok(())
    }
}

fn validate_sinusoid(s: &WindSinusoid) -> Result<(), Invalid> {
    wind_vector("amplitude_m_s", s.amplitude_m_s)?;
    positive("period_s", s.period_s)?;
    if !s.phase_rad.is_finite() {
        return invalid("phase_rad", format!("must be finite, got {}", s.phase_rad));
    }
    Ok(())
}

fn validate_gust(g: &Gust) -> Result<(), Invalid> {
    time("at_s", g.at_s)?;
    wind_vector("peak_m_s", g.peak_m_s)?;
    positive("rise_s", g.rise_s)?;
    if !(g.hold_s.is_finite() && g.hold_s >= 0.0) {
        return invalid("hold_s", format!("must be >= 0 s, got {}", g.hold_s));
    }
    Ok(())
}

/// A wind vector: finite, each component at most [`MAX_WIND_M_S`].
fn wind_vector(key: &str, v: [f64; 3]) -> Result<(), Invalid> {
    if v.iter()
        .any(|c| !(c.is_finite() && c.abs() <= MAX_WIND_M_S))
    {
        return invalid(
            key,
            format!("each component must be finite and within ±{MAX_WIND_M_S} m/s, got {v:?}"),
        );
    }
    Ok(())
}

/// A start time, s: finite and >= 0 (that it falls within every flight is
/// the scenario's check, which knows the flights).
pub(super) fn time(key: &str, t: f64) -> Result<(), Invalid> {
    if !(t.is_finite() && t >= 0.0) {
        return invalid(key, format!("must be a time >= 0 s, got {t}"));
    }
    Ok(())
}

/// A finite number > 0.
pub(super) fn positive(key: &str, v: f64) -> Result<(), Invalid> {
    if !(v.is_finite() && v > 0.0) {
        return invalid(key, format!("must be a finite number > 0, got {v}"));
    }
    Ok(())
}
