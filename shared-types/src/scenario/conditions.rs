//! What a flight's plant meets beyond the thesis — wind, pushes, model
//! mismatch, a start in the air, the full plant — said in words for the
//! report, and the disturbances that strike at a set time, which a recovery
//! is measured from (docs/robustness.md).

use super::{FlightPlan, PlantModel};

/// A disturbance that strikes at a set time.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedDisturbance {
    pub at_s: f64,
    /// What it is, e.g. "wind step (0, 4, 0) m/s".
    pub what: String,
}

impl FlightPlan {
    /// True when the flight meets anything the thesis's experiments do not:
    /// the full plant, wind, a push, a mismatched vehicle or a start in the air.
    pub fn beyond_thesis(&self) -> bool {
        self.plant.model == PlantModel::Full
            || self.wind != Default::default()
            || !self.pushes.is_empty()
            || self.mismatch != Default::default()
            || self.start.is_some()
    }

    /// The wind steps, gusts, pushes and payloads, in time order.
    pub fn timed_disturbances(&self) -> Vec<TimedDisturbance> {
        let wind = &self.wind;
        let steps = wind.steps.iter().map(|s| TimedDisturbance {
            at_s: s.at_s,
            what: format!("wind step {} m/s", vector(&s.change_m_s)),
        });
        let gusts = wind.gusts.iter().map(|g| TimedDisturbance {
            at_s: g.at_s,
            what: format!(
                "1 − cos gust to {} m/s (rise {} s, hold {} s)",
                vector(&g.peak_m_s),
                g.rise_s,
                g.hold_s
            ),
        });
        let pushes = self.pushes.iter().map(|p| {
            let force = (p.force_n != [0.0; 3]).then(|| format!("{} N", vector(&p.force_n)));
            let torque = (p.torque_nm != [0.0; 3]).then(|| format!("{} N·m", vector(&p.torque_nm)));
            let what: Vec<String> = force.into_iter().chain(torque).collect();
            TimedDisturbance {
                at_s: p.at_s,
                what: format!("push {} for {} s", what.join(" and "), p.duration_s),
            }
        });
        let payloads = self.mismatch.payloads.iter().map(|p| TimedDisturbance {
            at_s: p.at_s,
            what: format!("payload +{} kg", p.mass_kg),
        });
        let mut all: Vec<TimedDisturbance> =
            steps.chain(gusts).chain(pushes).chain(payloads).collect();
        all.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        all
    }

    /// What the flight meets for all of its length, one phrase each.
    pub fn conditions(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.plant.model == PlantModel::Full {
            out.push("full rigid-body plant".to_string());
        }
        let wind = &self.wind;
        if wind.mean_m_s != [0.0; 3] {
            out.push(format!("steady wind {} m/s", vector(&wind.mean_m_s)));
        }
        if let Some(s) = &wind.sinusoid {
            out.push(format!(
                "sinusoidal wind {} m/s, period {} s",
                vector(&s.amplitude_m_s),
                s.period_s
            ));
        }
        if let Some(t) = &wind.turbulence {
            out.push(format!(
                "Dryden turbulence, W20 = {:.2} m/s, seed {}",
                t.resolved_w20_m_s(),
                t.seed
            ));
        }
        if self.mismatch.apply(&self.vehicle) != self.vehicle {
            out.push("plant vehicle differs from the controllers' model".to_string());
        }
        if let Some(s) = &self.start {
            out.push(format!(
                "starts in the air at {} m, attitude {} rad",
                vector(&s.position_m),
                vector(&s.attitude_rad)
            ));
        }
        out
    }
}

/// `(x, y, z)` with each number as the scenario gave it.
fn vector(v: &[f64; 3]) -> String {
    format!("({}, {}, {})", v[0], v[1], v[2])
}
