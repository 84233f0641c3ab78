//! The disturbances of a scenario checked together: `[wind]`, `[[pushes]]`
//! and `[mismatch]` each check themselves, and every time they name must
//! fall within every flight, which only the scenario knows.

use super::Scenario;
use super::error::{Invalid, short, shown};
use super::pushes::validate_pushes;

impl Scenario {
    pub(super) fn validate_disturbances(&self) -> Result<(), Invalid> {
        self.wind.validate().map_err(|e| e.within("wind"))?;
        validate_pushes(&self.pushes)?;
        self.mismatch
            .validate(&self.vehicle)
            .map_err(|e| e.within("mismatch"))?;
        self.validate_disturbance_times()
    }

    /// Every flight meets the same disturbances, so each one starts before
    /// the shortest flight ends (a later one would silently miss some).
    fn validate_disturbance_times(&self) -> Result<(), Invalid> {
        let wind = self.wind.times().map(|(k, t)| (format!("wind.{k}"), t));
        let pushes =
            (self.pushes.iter().enumerate()).map(|(i, p)| (format!("pushes[{i}].at_s"), p.at_s));
        let payloads = (self.mismatch.payloads.iter().enumerate())
            .map(|(i, p)| (format!("mismatch.payloads[{i}].at_s"), p.at_s));
        for (key, t) in wind.chain(pushes).chain(payloads) {
            for (i, exp) in self.experiments.iter().enumerate() {
                let duration = self.flight_duration(exp);
                if t >= duration {
                    return Err(Invalid::new(
                        key,
                        format!(
                            "{} s is not within the flights of experiments[{i}] '{}' ({} s): every flight meets the same disturbances; move it earlier or fly that experiment from another scenario",
                            short(t),
                            shown(&exp.name),
                            short(duration)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}
