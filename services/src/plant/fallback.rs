//! The plant's own fallback controller (`fallback-pd`): it flies when no MPC
//! answers in time, on what the plant itself knows, so it depends on no
//! other service but the position loop: the plant's sensor readings passed
//! through a truth estimator, and the last attitude command.

use crate::checks::{InputCheck, Rejection};
use anyhow::Result;
use quadmpc_control::AttitudeController;
use quadmpc_estimator::Estimator;
use shared_types::scenario::FlightPlan;
use shared_types::services::ATTITUDE_COMMAND;
use shared_types::{AttitudeCommand, ControllerKind, SensorReading, StateEstimate};

pub struct Fallback {
    controller: Box<dyn AttitudeController>,
    /// Truth mode: the readings passed through, independent of the
    /// estimator service.
    estimator: Estimator,
    estimate: StateEstimate,
    reading: SensorReading,
    command: Option<AttitudeCommand>,
    check: InputCheck,
    hover_thrust: f64,
}

impl Fallback {
    pub fn for_flight(plan: &FlightPlan) -> Result<Self> {
        Ok(Self {
            controller: quadmpc_control::for_flight(plan, ControllerKind::FallbackPd)?,
            estimator: Estimator::truth_for_flight(plan)?,
            estimate: StateEstimate::default(),
            reading: SensorReading::default(),
            command: None,
            check: InputCheck::new(ATTITUDE_COMMAND.name),
            hover_thrust: plan.vehicle.weight_n(),
        })
    }

    /// An attitude command from the position loop, checked on its stream.
    pub fn take(&mut self, c: AttitudeCommand) -> Result<(), Rejection> {
        self.check.check(&c)?;
        self.command = Some(c);
        Ok(())
    }

    /// The plant's sensor reading of the tick just published.
    pub fn observe(&mut self, reading: &SensorReading) {
        self.reading = *reading;
        self.estimate = self.estimator.step(reading);
    }

    /// The attitude command for tick k is there.
    pub fn ready(&self, k: u64) -> bool {
        self.command.is_some_and(|c| c.stamp.tick == k)
    }

    /// The fallback's command on the last reading and attitude command;
    /// with no attitude command yet it levels the vehicle at hover thrust,
    /// holding its yaw.
    pub fn fly(&mut self) -> [f64; 4] {
        let cmd = self.command.unwrap_or(AttitudeCommand {
            stamp: self.reading.stamp,
            thrust: self.hover_thrust,
            roll: 0.0,
            pitch: 0.0,
            yaw: self.reading.attitude[2],
        });
        self.controller.step(&cmd, &self.estimate).u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::Stamp;
    use shared_types::scenario::Scenario;

    fn plan() -> FlightPlan {
        let src = include_str!("../../../scenarios/thesis.toml");
        Scenario::parse(src).unwrap().flights().remove(0)
    }

    #[test]
    fn with_no_attitude_command_it_levels_the_vehicle_at_hover_thrust() {
        let plan = plan();
        let mut f = Fallback::for_flight(&plan).unwrap();
        f.observe(&SensorReading::default());
        assert!(!f.ready(0));
        let u = f.fly();
        assert_eq!(u[0], plan.vehicle.weight_n());
        assert_eq!(&u[1..], &[0.0; 3], "level and still: no torque");
    }

    #[test]
    fn it_flies_the_last_checked_attitude_command() {
        let mut f = Fallback::for_flight(&plan()).unwrap();
        let command = |tick, thrust| AttitudeCommand {
            stamp: Stamp::new(tick, tick as f64 * 0.01),
            thrust,
            ..Default::default()
        };
        f.take(command(4, 5.0)).unwrap();
        assert!(f.ready(4) && !f.ready(5));
        assert!(f.take(command(5, f64::NAN)).is_err());
        assert!(f.take(command(3, 6.0)).is_err(), "out of order");
        assert_eq!(f.fly()[0], 5.0);
    }
}
