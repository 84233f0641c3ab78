//! The vehicle: the plant model flown one sample at a time under a
//! zero-order hold, its sensors, and what the rotors made of the command.

use crate::timed;
use anyhow::{Result, bail};
use quadmpc_model::{Divergence, Plant, Sensors, check_envelope};
use shared_types::scenario::FlightPlan;
use shared_types::{AttitudeTrace, SensorReading, VehicleState};

pub struct Physics {
    plant: Plant,
    sensors: Sensors,
    ts: f64,
    attitude_only: bool,
    /// Command held over the current interval and what the rotors made of it.
    held: [f64; 4],
    applied: [f64; 4],
    /// Wall time of the last integration, ns.
    plant_ns: u64,
    divergence: Option<Divergence>,
}

impl Physics {
    pub fn for_flight(plan: &FlightPlan) -> Self {
        Self {
            plant: Plant::for_flight(plan),
            sensors: Sensors::for_flight(plan),
            ts: plan.ts_s(),
            attitude_only: plan.is_attitude_only(),
            held: [0.0; 4],
            applied: [0.0; 4],
            plant_ns: 0,
            divergence: None,
        }
    }

    /// The command held over the last interval.
    pub fn held(&self) -> [f64; 4] {
        self.held
    }

    /// What the rotors made of the held command.
    pub fn applied(&self) -> [f64; 4] {
        self.applied
    }

    pub fn plant_ns(&self) -> u64 {
        self.plant_ns
    }

    pub fn state(&self) -> VehicleState {
        self.plant.state()
    }

    /// The attitude over the last interval's fine steps.
    pub fn trace(&self) -> AttitudeTrace {
        self.plant.trace()
    }

    /// How the vehicle left the flight envelope in the last interval.
    pub fn divergence(&self) -> Option<&Divergence> {
        self.divergence.as_ref()
    }

    pub fn diverged(&self) -> bool {
        self.divergence.is_some()
    }

    /// Holds `u` over tick k's interval and integrates it.
    pub fn fly(&mut self, k: u64, u: [f64; 4]) -> Result<()> {
        if u.iter().any(|v| !v.is_finite()) {
            bail!("tick {k}: non-finite command {u:?} (this is a bug: inputs are checked)");
        }
        self.held = u;
        let (applied, ns) = timed(|| self.plant.advance(u, self.ts));
        self.applied = applied;
        self.plant_ns = ns;
        self.divergence = check_envelope(&self.plant.state(), self.attitude_only).err();
        Ok(())
    }

    /// The sensors' reading of `state` at tick k (time `t`), stamped with
    /// what it cost.
    pub fn measure(&mut self, k: u64, t: f64, state: &VehicleState) -> SensorReading {
        let (mut reading, ns) = timed(|| self.sensors.measure(k, t, state, self.applied));
        reading.stamp.compute_ns = ns;
        reading
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::scenario::Scenario;

    fn physics() -> (Physics, f64) {
        let src = include_str!("../../../scenarios/thesis.toml");
        let plan = Scenario::parse(src).unwrap().flights().remove(0);
        (Physics::for_flight(&plan), plan.vehicle.weight_n())
    }

    #[test]
    fn a_command_is_held_over_the_interval_and_hover_stays_in_the_envelope() {
        let (mut p, weight) = physics();
        let u = [weight, 0.0, 0.0, 0.0];
        p.fly(0, u).unwrap();
        assert_eq!(p.held(), u);
        assert!(!p.diverged());
        let reading = p.measure(1, 0.01, &p.state());
        assert_eq!(reading.stamp.tick, 1);
        assert_eq!(reading.applied, p.applied());
    }

    #[test]
    fn the_flight_s_disturbances_reach_the_plant() {
        let src = include_str!("../../../scenarios/thesis.toml");
        let pushed =
            format!("{src}\n[[pushes]]\nat_s = 0.0\nduration_s = 0.1\nforce_n = [0.0, 0.0, 5.0]\n");
        let flights = Scenario::parse(&pushed).unwrap().flights();
        // A tracking flight: the attitude tests freeze the translation.
        let plan = flights.into_iter().find(|f| !f.is_attitude_only()).unwrap();
        let mut p = Physics::for_flight(&plan);
        p.fly(0, [plan.vehicle.weight_n(), 0.0, 0.0, 0.0]).unwrap();
        let want = 5.0 * plan.ts_s() / plan.vehicle.mass_kg;
        assert!(
            (p.state().velocity[2] - want).abs() < 1e-9,
            "{:?}",
            p.state()
        );
    }

    #[test]
    fn a_non_finite_command_is_a_bug_and_is_not_held() {
        let (mut p, weight) = physics();
        p.fly(0, [weight, 0.0, 0.0, 0.0]).unwrap();
        assert!(p.fly(1, [f64::NAN, 0.0, 0.0, 0.0]).is_err());
        assert_eq!(p.held(), [weight, 0.0, 0.0, 0.0]);
    }
}
