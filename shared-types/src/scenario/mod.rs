//! The scenario file (TOML): vehicle, plant, sensors, estimator, controllers,
//! trajectories, experiments and timed events. Unknown keys are errors, and
//! every error names the key and the line it is on.
//!
//! [`Scenario::parse`] reads and checks a file; [`Scenario::flights`] expands
//! its experiments into the flights to fly, each with every setting resolved,
//! so the launcher and every service agree on what flight N is.
//!
//! Each section is a file of its own that checks itself (`validate`, keys
//! relative to the section); [`Scenario::validate`] composes them in the
//! order of the file and adds what needs two sections at once.

mod conditions;
mod controllers;
mod disturbances;
mod error;
mod estimator;
mod experiments;
mod graph;
mod limits;
mod mismatch;
mod plan;
mod plant;
mod position;
mod pushes;
mod reference;
mod sensors;
mod start;
mod sweep;
mod trajectories;
mod wind;

#[cfg(test)]
mod tests;

pub use conditions::TimedDisturbance;
pub use controllers::{
    ControllerSettings, FallbackSettings, FblInputLimits, FblWeightUnits, MpcSettings, NmpcMode,
    NmpcPrediction, RotorLimits,
};
pub use error::{Invalid, ScenarioError, ScenarioWarning, locate, too_large};
pub use estimator::{EstimatorMode, EstimatorSettings, ParameterEstimatorSettings};
pub use experiments::{AttitudeTest, Event, Experiment, ExperimentKind, HorizonOverride};
pub use graph::{GraphSettings, LoopMode, Record};
pub use limits::{
    ENVELOPE_RADIUS_M, MAX_EVENTS, MAX_FLIGHT_TICKS, MAX_FLIGHTS, MAX_NAME_CHARS,
    MAX_PARALLEL_FLIGHTS, MAX_PATH_EXTENT_M, MAX_PLANT_STEPS, MAX_RATE_RAD_S, MAX_SCENARIO_BYTES,
    MAX_WAIT_MS, TELEMETRY_BYTES_PER_TICK,
};
pub use mismatch::{Mismatch, Payload};
pub use plan::{FlightPlan, FlightReference};
pub use plant::{PlantModel, PlantSettings};
pub use position::{CascadeGains, Pid, PositionGains, PositionSettings};
pub use pushes::Push;
pub use reference::{AttitudeTestSettings, ReferenceTiming, SampleInterpolation};
pub use sensors::SensorSettings;
pub use start::StartState;
pub use sweep::{
    Distribution, Draw, MAX_SAMPLES, NORMAL_TRUNCATION_SD, NoiseSeed, Parameter, SweepSettings,
};
pub use trajectories::{TrajectorySpec, Waypoint};
pub use wind::{
    FOOT_M, Gust, MAX_TURBULENCE_ALTITUDE_M, MAX_WIND_M_S, Turbulence, TurbulenceIntensity,
    WindSettings, WindSinusoid, WindStep,
};

use crate::ControllerKind;
use crate::vehicle::VehicleParams;
use error::{from_toml_error, invalid};
use limits::name_problem;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub vehicle: VehicleParams,
    #[serde(default)]
    pub plant: PlantSettings,
    #[serde(default)]
    pub sensors: SensorSettings,
    #[serde(default)]
    pub estimator: EstimatorSettings,
    #[serde(default)]
    pub position: PositionSettings,
    #[serde(default)]
    pub controllers: ControllerSettings,
    #[serde(default)]
    pub graph: GraphSettings,
    #[serde(default)]
    pub reference: ReferenceTiming,
    #[serde(default)]
    pub attitude_tests: AttitudeTestSettings,
    /// Named trajectories; the thesis paths `circle`, `helix` and
    /// `figure-eight` exist without being declared.
    #[serde(default)]
    pub trajectories: BTreeMap<String, TrajectorySpec>,
    pub experiments: Vec<Experiment>,
    /// The air every flight flies through (docs/robustness.md, 'Wind kinds').
    #[serde(default)]
    pub wind: WindSettings,
    /// External impulses on the plant.
    #[serde(default)]
    pub pushes: Vec<Push>,
    /// What the plant flies instead of `[vehicle]`.
    #[serde(default)]
    pub mismatch: Mismatch,
    /// What `quadmpc sweep` draws from (docs/robustness.md, 'Sweeps').
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepSettings>,
}

impl Scenario {
    /// Parses and validates a scenario.
    pub fn parse(src: &str) -> Result<Self, ScenarioError> {
        if src.len() > MAX_SCENARIO_BYTES {
            return Err(too_large(Some(src.len() as u64)));
        }
        let scenario: Scenario = toml::from_str(src).map_err(|e| from_toml_error(src, &e))?;
        scenario.validate().map_err(|e| e.located(src))?;
        Ok(scenario)
    }

    pub fn trajectory(&self, name: &str) -> Option<TrajectorySpec> {
        self.trajectories
            .get(name)
            .cloned()
            .or_else(|| TrajectorySpec::builtin(name))
    }

    pub fn position_gains(&self, kind: ControllerKind) -> PositionGains {
        self.position
            .per_controller
            .get(kind.name())
            .copied()
            .unwrap_or(self.position.gains)
    }

    /// How long the flights of `exp` are, s: its own duration, or that of
    /// its kind of reference.
    fn flight_duration(&self, exp: &Experiment) -> f64 {
        exp.duration_s.unwrap_or(match exp.kind {
            ExperimentKind::Tracking => self.reference.duration_s,
            ExperimentKind::Attitude => self.attitude_tests.duration_s,
        })
    }

    /// Physical and logical checks: the first finding, with its full key.
    pub fn validate(&self) -> Result<(), Invalid> {
        if let Some(why) = name_problem(&self.name, 2 * MAX_NAME_CHARS, false) {
            return invalid("name", why);
        }
        self.vehicle
            .validate()
            .map_err(|(field, why)| Invalid::new(field, why).within("vehicle"))?;
        self.plant.validate().map_err(|e| e.within("plant"))?;
        let step = self.plant.step_s;
        self.sensors.validate().map_err(|e| e.within("sensors"))?;
        self.estimator
            .validate()
            .map_err(|e| e.within("estimator"))?;
        self.position.validate().map_err(|e| e.within("position"))?;
        self.controllers
            .validate(step)
            .map_err(|e| e.within("controllers"))?;
        self.graph.validate().map_err(|e| e.within("graph"))?;
        self.reference
            .validate()
            .and_then(|()| self.reference.validate_sampling(step))
            .map_err(|e| e.within("reference"))?;
        self.attitude_tests
            .validate()
            .map_err(|e| e.within("attitude_tests"))?;
        self.validate_trajectories()?;
        self.validate_experiments()?;
        self.validate_disturbances()?;
        self.check_flights()?;
        match &self.sweep {
            Some(sweep) => sweep.validate(self).map_err(|e| e.within("sweep")),
            None => Ok(()),
        }
    }

    fn validate_trajectories(&self) -> Result<(), Invalid> {
        for (name, spec) in &self.trajectories {
            let key = format!("trajectories.{name}");
            if let Some(why) = name_problem(name, MAX_NAME_CHARS, true) {
                return invalid(&key, why);
            }
            spec.validate().map_err(|e| e.within(&key))?;
        }
        Ok(())
    }

    fn validate_experiments(&self) -> Result<(), Invalid> {
        if self.experiments.is_empty() {
            return invalid(
                "experiments",
                "the scenario flies nothing: add an [[experiments]] entry",
            );
        }
        let mut names = BTreeSet::new();
        for (i, e) in self.experiments.iter().enumerate() {
            e.validate(i, self, &names)
                .map_err(|x| x.within(&format!("experiments[{i}]")))?;
            names.insert(e.name.as_str());
        }
        Ok(())
    }

    /// What the scenario asks for that the vehicle will not do: waypoints
    /// beyond the flight envelope, paths faster than the position loop's
    /// speed limit. `src` is the scenario's text, for the lines.
    pub fn warnings(&self, src: &str) -> Vec<ScenarioWarning> {
        let limit = self.position.speed_limit_m_s;
        let paths = self.trajectories.iter().flat_map(|(name, spec)| {
            let key = format!("trajectories.{name}");
            spec.warnings(limit)
                .into_iter()
                .map(move |w| w.within(&key).warning(src))
        });
        paths
            .chain(self.prediction_warnings().map(|w| w.warning(src)))
            .collect()
    }

    /// NMPC predicting the rigid body while the plant flies the thesis
    /// model: the prediction is not the vehicle flown.
    fn prediction_warnings(&self) -> impl Iterator<Item = Invalid> + '_ {
        let thesis_plant = self.plant.model == PlantModel::Thesis;
        let scenario = (self.controllers.nmpc.prediction == NmpcPrediction::RigidBody)
            .then(|| "controllers.nmpc.prediction".to_string());
        let experiments = (self.experiments.iter().enumerate())
            .filter(|(_, e)| e.prediction == Some(NmpcPrediction::RigidBody))
            .map(|(i, _)| format!("experiments[{i}].prediction"));
        scenario
            .into_iter()
            .chain(experiments)
            .filter(move |_| thesis_plant)
            .map(|key| {
                Invalid::at(
                    key,
                    "NMPC predicts the rigid body but the plant flies the thesis model \
                     (eq. 3.42): the prediction is not the vehicle flown; set plant.model = \"full\"",
                )
            })
    }
}
