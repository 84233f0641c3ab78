//! `[[experiments]]` and their timed events: what to fly, as the product of
//! lists (trajectories or tests × σ × feed-forward × offset-free ×
//! controllers).

use super::error::{Invalid, bytes, invalid, short};
use super::limits::{
    MAX_EVENTS, MAX_FLIGHT_TICKS, MAX_NAME_CHARS, MAX_PLANT_STEPS, TELEMETRY_BYTES_PER_TICK,
    name_problem,
};
use super::plan::apply_override;
use super::{MpcSettings, NmpcPrediction, RotorLimits, Scenario, StartState};
use crate::ControllerKind;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExperimentKind {
    /// Fly trajectories through the position loop.
    Tracking,
    /// Attitude references only (step / sine), translation frozen.
    Attitude,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AttitudeTest {
    Step,
    Sine,
}

impl AttitudeTest {
    pub fn name(self) -> &'static str {
        match self {
            Self::Step => "step",
            Self::Sine => "sine",
        }
    }
}

/// Overrides of the controllers' sample time and horizons for an experiment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct HorizonOverride {
    pub ts_s: Option<f64>,
    pub np: Option<u32>,
    pub nc: Option<u32>,
}

/// A timed event: exactly one of `swap`, `kill` or `freeze`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// Sim time, s.
    pub at: f64,
    /// Swap the attitude MPC to this controller.
    #[serde(default)]
    pub swap: Option<ControllerKind>,
    /// SIGKILL this service (`trajectory`, `position-pid`, `attitude-mpc`,
    /// `plant`, `estimator`).
    #[serde(default)]
    pub kill: Option<String>,
    /// SIGSTOP this service: it lives but never answers again (a hung
    /// process), until the launcher declares it dead (`graph.dead_after_s`).
    #[serde(default)]
    pub freeze: Option<String>,
}

impl Event {
    /// Within a flight of `duration_s`, one action, on a service that
    /// exists; keys relative to the event. That a swap keeps the sample time
    /// is the experiment's check, which knows the controllers.
    pub fn validate(&self, duration_s: f64) -> Result<(), Invalid> {
        let at = self.at;
        if !(at.is_finite() && at >= 0.0 && at < duration_s) {
            return invalid(
                "at",
                format!("must be within the flight [0, {duration_s}) s, got {at}"),
            );
        }
        match (&self.swap, &self.kill, &self.freeze) {
            (Some(_), None, None) => {}
            (None, Some(service), None) | (None, None, Some(service)) => {
                if crate::ServiceKind::from_name(service).is_none() {
                    let field = if self.kill.is_some() {
                        "kill"
                    } else {
                        "freeze"
                    };
                    return invalid(
                        field,
                        format!(
                            "unknown service '{service}' (trajectory, position-pid, attitude-mpc, plant, estimator)"
                        ),
                    );
                }
            }
            _ => {
                return invalid(
                    "",
                    "an event needs exactly one of `swap`, `kill` or `freeze`",
                );
            }
        }
        if self.swap == Some(ControllerKind::FallbackPd) {
            return invalid(
                "swap",
                format!("swap to an MPC: {}", ControllerKind::mpc_names()),
            );
        }
        Ok(())
    }
}

/// An experiment expands to the product of its lists.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    pub name: String,
    pub kind: ExperimentKind,
    pub controllers: Vec<ControllerKind>,
    /// Tracking: trajectory names (built-in or from `[trajectories]`).
    #[serde(default)]
    pub trajectories: Vec<String>,
    /// Attitude: which tests.
    #[serde(default)]
    pub tests: Vec<AttitudeTest>,
    /// σ of the Gaussian output disturbance on the measured angles, rad.
    #[serde(default = "zero_list")]
    pub disturbance_sigma_rad: Vec<f64>,
    /// Fly with and/or without the position loop's feed-forward.
    #[serde(default)]
    pub position_feedforward: Vec<bool>,
    /// Fly with and/or without offset-free control: sets
    /// `position.offset_free` and every MPC's `offset_free` of the flight
    /// (docs/robustness.md, 'Offset-free control').
    #[serde(default)]
    pub offset_free: Vec<bool>,
    #[serde(default)]
    pub horizon: HorizonOverride,
    /// Overrides the reference / attitude-test duration, s.
    #[serde(default)]
    pub duration_s: Option<f64>,
    #[serde(default)]
    pub events: Vec<Event>,
    /// Overrides `attitude_tests.step_rad` for this experiment's steps, rad.
    #[serde(default)]
    pub step_rad: Option<f64>,
    /// Start in the air from this state instead of on the ground at rest.
    #[serde(default)]
    pub start: Option<StartState>,
    /// Overrides every MPC's `rotor_limits` for this experiment.
    #[serde(default)]
    pub rotor_limits: Option<RotorLimits>,
    /// Overrides NMPC's `prediction` model for this experiment.
    #[serde(default)]
    pub prediction: Option<NmpcPrediction>,
}

fn zero_list() -> Vec<f64> {
    vec![0.0]
}

impl Experiment {
    /// Checks experiment `index` of `scenario` against the rest of it: the
    /// trajectories it names, its controllers with its horizon, how long its
    /// flights are, its events. `earlier` holds the names of the experiments
    /// before it. Keys are relative to the experiment, but for the settings
    /// of other sections a flight is too long for (`reference.duration_s`,
    /// `plant.step_s`).
    pub fn validate(
        &self,
        index: usize,
        scenario: &Scenario,
        earlier: &BTreeSet<&str>,
    ) -> Result<(), Invalid> {
        if let Some(why) = name_problem(&self.name, MAX_NAME_CHARS, true) {
            return invalid("name", format!("an experiment name {why}"));
        }
        if earlier.contains(self.name.as_str()) {
            return invalid(
                "name",
                format!(
                    "experiment names must be unique and non-empty: '{}'",
                    self.name
                ),
            );
        }
        self.validate_lists(scenario)?;
        let duration = scenario.flight_duration(self);
        for kind in &self.controllers {
            self.validate_flight(index, scenario, *kind, duration)?;
        }
        if self.events.len() > MAX_EVENTS {
            return invalid(
                "events",
                format!(
                    "{} events; an experiment has at most {MAX_EVENTS}",
                    self.events.len()
                ),
            );
        }
        for (j, ev) in self.events.iter().enumerate() {
            ev.validate(duration)
                .and_then(|()| self.validate_swap(scenario, ev))
                .map_err(|e| e.within(&format!("events[{j}]")))?;
        }
        Ok(())
    }

    /// The lists the flights are the product of, and the duration.
    fn validate_lists(&self, scenario: &Scenario) -> Result<(), Invalid> {
        if self.controllers.is_empty() {
            return invalid("controllers", "name at least one controller");
        }
        if self.controllers.contains(&ControllerKind::FallbackPd) {
            return invalid(
                "controllers",
                "fallback-pd is the plant's safety controller, not an MPC to fly",
            );
        }
        match self.kind {
            ExperimentKind::Tracking => {
                if self.trajectories.is_empty() {
                    return invalid("trajectories", "a tracking experiment needs trajectories");
                }
                if let Some(t) = self
                    .trajectories
                    .iter()
                    .find(|t| scenario.trajectory(t).is_none())
                {
                    return invalid(
                        "trajectories",
                        format!(
                            "unknown trajectory '{t}' (built-in: circle, helix, figure-eight; or declare [trajectories.{t}])"
                        ),
                    );
                }
            }
            ExperimentKind::Attitude if self.tests.is_empty() => {
                return invalid("tests", "an attitude experiment needs tests (step, sine)");
            }
            ExperimentKind::Attitude => {}
        }
        if self.disturbance_sigma_rad.is_empty() {
            return invalid("disturbance_sigma_rad", "give at least one σ (0 for none)");
        }
        if let Some(s) = self
            .disturbance_sigma_rad
            .iter()
            .find(|s| !(s.is_finite() && **s >= 0.0 && **s < 1.0))
        {
            return invalid(
                "disturbance_sigma_rad",
                format!("σ must be in [0, 1) rad, got {s}"),
            );
        }
        if let Some(d) = self.duration_s
            && !(d.is_finite() && d > 0.0)
        {
            return invalid("duration_s", format!("must be > 0, got {d}"));
        }
        if let Some(step) = self.step_rad
            && !(step.is_finite() && step.abs() < std::f64::consts::FRAC_PI_2)
        {
            return invalid(
                "step_rad",
                format!("a step must stay within (−π/2, π/2) rad, got {step}"),
            );
        }
        if let Some(start) = &self.start {
            start.validate().map_err(|e| e.within("start"))?;
        }
        self.validate_offset_free(scenario)
    }

    /// An offset-free position loop needs the estimator's disturbance
    /// acceleration: without it the loop would subtract 0 and fly as if off.
    fn validate_offset_free(&self, scenario: &Scenario) -> Result<(), Invalid> {
        if scenario.estimator.estimates_accel_disturbance() {
            return Ok(());
        }
        let needs = "offset-free control needs the estimator's disturbance acceleration: \
                     set estimator.accel_disturbance_state = true (and, in Kalman mode, \
                     accel_disturbance_walk_sigma_m_s2 > 0)";
        if self.offset_free.contains(&true) {
            return invalid("offset_free", needs);
        }
        if self.offset_free.is_empty() && scenario.position.offset_free {
            return Err(Invalid::at("position.offset_free", needs));
        }
        Ok(())
    }

    /// `kind`'s settings with this experiment's horizon.
    fn settings(&self, scenario: &Scenario, kind: ControllerKind) -> MpcSettings {
        apply_override(scenario.controllers.get(kind).expect("MPC"), &self.horizon)
    }

    /// A flight of `kind` for `duration` s, for experiment `index`: a horizon
    /// it can solve, and not more ticks or plant steps than the launcher and
    /// the plant can take.
    fn validate_flight(
        &self,
        index: usize,
        scenario: &Scenario,
        kind: ControllerKind,
        duration: f64,
    ) -> Result<(), Invalid> {
        let step = scenario.plant.step_s;
        let s = self.settings(scenario, kind);
        s.validate(step).map_err(|e| e.within("horizon"))?;
        let ticks = duration / s.ts_s;
        if ticks > MAX_FLIGHT_TICKS as f64 {
            return Err(self.too_many_ticks(kind, &s, duration, ticks));
        }
        let plant_steps = duration / step;
        if plant_steps > MAX_PLANT_STEPS {
            return Err(Invalid::at(
                "plant.step_s",
                format!(
                    "a plant step of {} s makes {} steps of experiments[{index}]'s {} s flight; the limit is {} (minutes of integration)",
                    short(step),
                    short(plant_steps.round()),
                    short(duration),
                    short(MAX_PLANT_STEPS)
                ),
            ));
        }
        if s.ts_s > duration {
            return invalid(
                "horizon",
                format!(
                    "{}'s sample time {} s is longer than the flight ({duration} s)",
                    kind.name(),
                    s.ts_s
                ),
            );
        }
        Ok(())
    }

    /// The flight's telemetry would not fit in memory: said with its cost,
    /// on the duration it comes from.
    fn too_many_ticks(
        &self,
        kind: ControllerKind,
        s: &MpcSettings,
        duration: f64,
        ticks: f64,
    ) -> Invalid {
        let per_tick = TELEMETRY_BYTES_PER_TICK as f64;
        let message = format!(
            "duration_s = {} s is {} ticks of {} at ts_s = {} s, \
             ≈ {} of telemetry kept in memory while it flies; the limit is \
             {MAX_FLIGHT_TICKS} ticks (≈ {}, {} s at this ts_s)",
            short(duration),
            short(ticks.round()),
            kind.name(),
            s.ts_s,
            bytes(ticks * per_tick),
            bytes(MAX_FLIGHT_TICKS as f64 * per_tick),
            short(MAX_FLIGHT_TICKS as f64 * s.ts_s)
        );
        match (self.duration_s, self.kind) {
            (Some(_), _) => Invalid::new("duration_s", message),
            (None, ExperimentKind::Tracking) => Invalid::at("reference.duration_s", message),
            (None, ExperimentKind::Attitude) => Invalid::at("attitude_tests.duration_s", message),
        }
    }

    /// A swap keeps the sample time of every controller the experiment
    /// flies: a flight's ticks and plant substeps are counted in one; key
    /// relative to the event.
    fn validate_swap(&self, scenario: &Scenario, ev: &Event) -> Result<(), Invalid> {
        let Some(to) = ev.swap else { return Ok(()) };
        let s = self.settings(scenario, to);
        for c in &self.controllers {
            let own = self.settings(scenario, *c);
            if (own.ts_s - s.ts_s).abs() > 1e-12 {
                return invalid(
                    "swap",
                    format!(
                        "{} runs at ts_s = {} but {} at {}: a swap needs one sample time",
                        c.name(),
                        own.ts_s,
                        to.name(),
                        s.ts_s
                    ),
                );
            }
        }
        Ok(())
    }
}
