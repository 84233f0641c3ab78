//! The flights of a scenario: [`Scenario::flights`] expands the experiments
//! into [`FlightPlan`]s, each with every setting it needs resolved, and the
//! expansion is checked for what the run directory cannot hold.

use super::error::{Invalid, short, shown};
use super::limits::MAX_FLIGHTS;
use super::{
    AttitudeTest, AttitudeTestSettings, EstimatorSettings, Event, Experiment, ExperimentKind,
    FallbackSettings, GraphSettings, HorizonOverride, Mismatch, MpcSettings, PlantSettings,
    PositionGains, PositionSettings, Push, ReferenceTiming, Scenario, SensorSettings, StartState,
    TrajectorySpec, WindSettings,
};
use crate::ControllerKind;
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What a flight follows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum FlightReference {
    Path { name: String, spec: TrajectorySpec },
    Attitude(AttitudeTest),
}

/// One flight with every setting it needs, resolved from the scenario once
/// (by [`Scenario::flights`]): the launcher writes it to the run directory
/// and every service of the flight reads it from there, so no process
/// re-derives a setting and each number has one source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightPlan {
    /// Index in [`Scenario::flights`].
    pub index: usize,
    /// `<experiment>/<trajectory or test>/<controller>[/sigma=..][/ff][/offset-free]`.
    pub name: String,
    /// Name of the scenario the flight belongs to.
    pub scenario: String,
    pub experiment: String,
    pub reference: FlightReference,
    pub controller: ControllerKind,
    /// Settings of every MPC the flight may fly, its own and those it may be
    /// swapped to, with the experiment's horizon override applied.
    pub mpc: BTreeMap<ControllerKind, MpcSettings>,
    pub fallback: FallbackSettings,
    pub position_gains: PositionGains,
    pub position: PositionSettings,
    pub position_feedforward: bool,
    pub disturbance_sigma_rad: f64,
    pub duration_s: f64,
    pub events: Vec<Event>,
    pub vehicle: VehicleParams,
    pub plant: PlantSettings,
    pub sensors: SensorSettings,
    pub estimator: EstimatorSettings,
    pub graph: GraphSettings,
    pub reference_timing: ReferenceTiming,
    pub attitude_tests: AttitudeTestSettings,
    /// Where the vehicle starts; `None`: at rest on the ground, rotors stopped.
    pub start: Option<StartState>,
    /// The air, the pushes and the plant's vehicle (docs/robustness.md).
    #[serde(default)]
    pub wind: WindSettings,
    #[serde(default)]
    pub pushes: Vec<Push>,
    #[serde(default)]
    pub mismatch: Mismatch,
}

impl FlightPlan {
    pub fn is_attitude_only(&self) -> bool {
        matches!(self.reference, FlightReference::Attitude(_))
    }

    /// The vehicle the plant flies at t = 0: `vehicle` (what the
    /// controllers, the estimator and the position loop model) with the
    /// mismatch applied.
    pub fn plant_vehicle(&self) -> VehicleParams {
        self.mismatch.vehicle_at(&self.vehicle, 0.0)
    }

    /// The name without its controller: what the flights of the same
    /// experiment, reference and options share, whichever controller flies.
    pub fn case(&self) -> String {
        let mut parts: Vec<&str> = self.name.split('/').collect();
        if parts.get(2) == Some(&self.controller.name()) {
            parts.remove(2);
        }
        parts.join("/")
    }

    /// Settings of the controller the flight starts with.
    pub fn flying(&self) -> &MpcSettings {
        &self.mpc[&self.controller]
    }

    /// Control sample time of the flight, s.
    pub fn ts_s(&self) -> f64 {
        self.flying().ts_s
    }

    /// Number of control ticks of the flight.
    pub fn ticks(&self) -> u64 {
        (self.duration_s / self.ts_s()).round() as u64
    }

    /// Plant steps per control tick.
    pub fn substeps(&self, plant_step_s: f64) -> u32 {
        (self.ts_s() / plant_step_s).round() as u32
    }

    /// Settings of `kind` for a swap within this flight (none for the
    /// fallback, which needs no horizon).
    pub fn settings_for(&self, kind: ControllerKind) -> Option<&MpcSettings> {
        self.mpc.get(&kind)
    }
}

pub(super) fn apply_override(base: &MpcSettings, o: &HorizonOverride) -> MpcSettings {
    let mut s = base.clone();
    if let Some(ts) = o.ts_s {
        s.ts_s = ts;
    }
    if let Some(np) = o.np {
        s.np = np;
    }
    if let Some(nc) = o.nc {
        s.nc = nc;
    }
    s
}

/// Where in the scenario a flight comes from: its experiment and the index
/// in each list that was expanded.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FlightSource {
    experiment: usize,
    reference: usize,
    sigma: usize,
    /// `None` when the experiment has no `position_feedforward` list.
    feedforward: Option<usize>,
    /// `None` when the experiment has no `offset_free` list.
    offset_free: Option<usize>,
    controller: usize,
}

impl FlightSource {
    fn entries(&self, kind: ExperimentKind) -> [(&'static str, Option<usize>); 5] {
        let reference = match kind {
            ExperimentKind::Tracking => "trajectories",
            ExperimentKind::Attitude => "tests",
        };
        [
            (reference, Some(self.reference)),
            ("disturbance_sigma_rad", Some(self.sigma)),
            ("position_feedforward", self.feedforward),
            ("offset_free", self.offset_free),
            ("controllers", Some(self.controller)),
        ]
    }

    fn describe(&self, kind: ExperimentKind) -> String {
        let parts: Vec<String> = self
            .entries(kind)
            .iter()
            .filter_map(|(list, i)| i.map(|i| format!("{list}[{i}]")))
            .collect();
        format!("experiments[{}] ({})", self.experiment, parts.join(", "))
    }
}

impl Scenario {
    /// Settings of every MPC with an experiment's overrides (horizon, rotor
    /// limits, NMPC's prediction model) applied: the one place an override
    /// is applied.
    fn mpc_settings(&self, exp: &Experiment) -> BTreeMap<ControllerKind, MpcSettings> {
        ControllerKind::MPC
            .into_iter()
            .filter_map(|k| {
                let mut s = apply_override(self.controllers.get(k)?, &exp.horizon);
                s.rotor_limits = exp.rotor_limits.unwrap_or(s.rotor_limits);
                s.prediction = exp.prediction.unwrap_or(s.prediction);
                Some((k, s))
            })
            .collect()
    }

    /// Every flight of the scenario, in the order they are flown.
    pub fn flights(&self) -> Vec<FlightPlan> {
        self.expand().into_iter().map(|(plan, _)| plan).collect()
    }

    /// What the flights of `exp` follow, in the order of its list.
    fn references(&self, exp: &Experiment) -> Vec<FlightReference> {
        match exp.kind {
            ExperimentKind::Tracking => exp
                .trajectories
                .iter()
                .filter_map(|name| {
                    self.trajectory(name).map(|spec| FlightReference::Path {
                        name: name.clone(),
                        spec,
                    })
                })
                .collect(),
            ExperimentKind::Attitude => exp
                .tests
                .iter()
                .map(|t| FlightReference::Attitude(*t))
                .collect(),
        }
    }

    /// The flights with where each comes from.
    fn expand(&self) -> Vec<(FlightPlan, FlightSource)> {
        let mut out: Vec<(FlightPlan, FlightSource)> = Vec::new();
        for (ei, exp) in self.experiments.iter().enumerate() {
            let references = self.references(exp);
            for source in self.sources(ei, exp, references.len()) {
                let plan = self.plan(exp, &references[source.reference], &source, out.len());
                out.push((plan, source));
            }
        }
        out
    }

    /// Experiment `ei`'s flights as indices into its lists, in the order
    /// they are flown: references outer, then σ, feed-forward, offset-free,
    /// controllers inner. An unlisted feed-forward or offset-free list flies
    /// once with the scenario's setting.
    fn sources(&self, ei: usize, exp: &Experiment, references: usize) -> Vec<FlightSource> {
        let listed = |n: usize| -> Vec<Option<usize>> {
            if n == 0 {
                vec![None]
            } else {
                (0..n).map(Some).collect()
            }
        };
        let mut out = Vec::new();
        for reference in 0..references {
            for sigma in 0..exp.disturbance_sigma_rad.len() {
                for &feedforward in &listed(exp.position_feedforward.len()) {
                    for &offset_free in &listed(exp.offset_free.len()) {
                        for (controller, &kind) in exp.controllers.iter().enumerate() {
                            if self.controllers.get(kind).is_none() {
                                continue;
                            }
                            out.push(FlightSource {
                                experiment: ei,
                                reference,
                                sigma,
                                feedforward,
                                offset_free,
                                controller,
                            });
                        }
                    }
                }
            }
        }
        out
    }

    /// The flight `source` of `exp`, following `reference`, flown `index`th.
    fn plan(
        &self,
        exp: &Experiment,
        reference: &FlightReference,
        source: &FlightSource,
        index: usize,
    ) -> FlightPlan {
        let controller = exp.controllers[source.controller];
        let sigma = exp.disturbance_sigma_rad[source.sigma];
        let ff = source
            .feedforward
            .map_or(self.position.feedforward, |i| exp.position_feedforward[i]);
        let offset_free = source.offset_free.map(|i| exp.offset_free[i]);
        let mut plan = FlightPlan {
            index,
            name: flight_name(
                exp,
                reference,
                controller,
                sigma,
                ff,
                offset_free == Some(true),
            ),
            scenario: self.name.clone(),
            experiment: exp.name.clone(),
            reference: reference.clone(),
            controller,
            mpc: self.mpc_settings(exp),
            fallback: self.controllers.fallback.clone(),
            position_gains: self.position_gains(controller),
            position: self.position.clone(),
            position_feedforward: ff,
            disturbance_sigma_rad: sigma,
            duration_s: self.flight_duration(exp),
            events: exp.events.clone(),
            vehicle: self.vehicle.clone(),
            plant: self.plant.clone(),
            sensors: self.sensors.clone(),
            estimator: self.estimator.clone(),
            graph: self.graph.clone(),
            reference_timing: self.reference.clone(),
            attitude_tests: AttitudeTestSettings {
                step_rad: exp.step_rad.unwrap_or(self.attitude_tests.step_rad),
                ..self.attitude_tests.clone()
            },
            start: exp.start.clone(),
            wind: self.wind.clone(),
            pushes: self.pushes.clone(),
            mismatch: self.mismatch.clone(),
        };
        if let Some(on) = offset_free {
            set_offset_free(&mut plan, on);
        }
        plan
    }

    /// The expanded flights: not too many, and each with its own name (the
    /// telemetry file and log directory are named after it).
    pub(super) fn check_flights(&self) -> Result<(), Invalid> {
        self.check_flight_count()?;
        let mut seen: std::collections::HashMap<String, FlightSource> =
            std::collections::HashMap::new();
        for (plan, source) in self.expand() {
            let kind = self.experiments[source.experiment].kind;
            let file = crate::outputs::telemetry_file(&plan.name);
            let file_name = file.trim_start_matches("telemetry/");
            // The longest file name Linux file systems hold.
            if file_name.len() > 255 {
                return Err(Invalid::at(
                    format!("experiments[{}].name", source.experiment),
                    format!(
                        "flight '{}' would be written to a telemetry file name of {} bytes; at most 255: shorten the names",
                        shown(&plan.name),
                        file_name.len()
                    ),
                ));
            }
            if let Some(first) = seen.get(&plan.name) {
                return Err(Invalid::at(
                    repeated_entry(first, &source, kind),
                    format!(
                        "flight '{}' comes twice, from {} and from {}: its telemetry would overwrite the other's; list each entry once",
                        shown(&plan.name),
                        first.describe(kind),
                        source.describe(kind)
                    ),
                ));
            }
            seen.insert(plan.name, source);
        }
        Ok(())
    }

    /// At most [`MAX_FLIGHTS`], counted before any is expanded.
    fn check_flight_count(&self) -> Result<(), Invalid> {
        let mut total = 0usize;
        for (i, e) in self.experiments.iter().enumerate() {
            let references = match e.kind {
                ExperimentKind::Tracking => e.trajectories.len(),
                ExperimentKind::Attitude => e.tests.len(),
            };
            let n = [
                references,
                e.disturbance_sigma_rad.len(),
                e.position_feedforward.len().max(1),
                e.offset_free.len().max(1),
                e.controllers.len(),
            ]
            .iter()
            .fold(1usize, |acc, n| acc.saturating_mul(*n));
            total = total.saturating_add(n);
            if total > MAX_FLIGHTS {
                return Err(Invalid::at(
                    format!("experiments[{i}]"),
                    format!(
                        "the scenario expands to {} flights with this experiment's {n}; the limit is {MAX_FLIGHTS}",
                        short(total as f64)
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// `<experiment>/<trajectory or test>/<controller>[/sigma=..][/ff][/offset-free]`.
fn flight_name(
    exp: &Experiment,
    reference: &FlightReference,
    controller: ControllerKind,
    sigma: f64,
    ff: bool,
    offset_free: bool,
) -> String {
    let what = match reference {
        FlightReference::Path { name, .. } => name.clone(),
        FlightReference::Attitude(t) => t.name().to_string(),
    };
    let mut name = format!("{}/{}/{}", exp.name, what, controller.name());
    if exp.disturbance_sigma_rad.len() > 1 || sigma != 0.0 {
        name.push_str(&format!("/sigma={sigma}"));
    }
    if ff {
        name.push_str("/ff");
    }
    if offset_free {
        name.push_str("/offset-free");
    }
    name
}

/// The experiment's offset-free choice for the flight's position loop and
/// every MPC it may fly (docs/robustness.md, 'Offset-free control').
fn set_offset_free(plan: &mut FlightPlan, on: bool) {
    plan.position.offset_free = on;
    for mpc in plan.mpc.values_mut() {
        mpc.offset_free = on;
    }
}

/// The key of the entry that makes `source` a second flight of `first`'s
/// name: in one experiment, the entry of the list in which the two differ;
/// across experiments, the later experiment's name.
fn repeated_entry(first: &FlightSource, source: &FlightSource, kind: ExperimentKind) -> String {
    if first.experiment != source.experiment {
        return format!("experiments[{}].name", source.experiment);
    }
    let ours = source.entries(kind);
    let (list, index) = ours
        .iter()
        .zip(first.entries(kind))
        .find(|(a, b)| a.1 != b.1)
        .map_or(ours[4], |(a, _)| *a);
    format!(
        "experiments[{}].{list}[{}]",
        source.experiment,
        index.unwrap_or(0)
    )
}
