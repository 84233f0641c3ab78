//! The scenario file (TOML): vehicle, plant, sensors, estimator, controllers,
//! trajectories, experiments and timed events. Unknown keys are errors, and
//! every error names the key and the line it is on.
//!
//! [`Scenario::parse`] reads and checks a file; [`Scenario::flights`] expands
//! its experiments into the flights to fly, each with every setting resolved,
//! so the launcher and every service agree on what flight N is.

use crate::ControllerKind;
use crate::outputs::HorizonSettings;
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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
}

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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSettings {
    pub attitude_sigma_rad: f64,
    pub body_rate_sigma_rad_s: f64,
    pub position_sigma_m: f64,
    /// Seed of the noise generators; the same seed gives the same flight.
    pub seed: u64,
}

impl Default for SensorSettings {
    fn default() -> Self {
        Self {
            attitude_sigma_rad: 0.0,
            body_rate_sigma_rad_s: 0.0,
            position_sigma_m: 0.0,
            seed: 1,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EstimatorMode {
    #[default]
    Kalman,
    /// Pass the measurements through (reproduces the thesis's ideal states).
    Truth,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSettings {
    pub mode: EstimatorMode,
    /// Process noise on angular acceleration, rad/s².
    pub angular_accel_sigma_rad_s2: f64,
    /// Process noise on linear acceleration, m/s².
    pub accel_sigma_m_s2: f64,
    /// Estimate a slowly varying angular-acceleration disturbance per axis
    /// (unmodelled torques), so the attitude estimates stay unbiased. (An
    /// offset on the measured angles themselves is not observable from an
    /// angle sensor and a rate gyro: it is indistinguishable from the angle.)
    pub disturbance_state: bool,
    /// Random-walk rate of that disturbance, rad/s² per √s.
    pub disturbance_walk_sigma_rad_s2: f64,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        Self {
            mode: EstimatorMode::Kalman,
            angular_accel_sigma_rad_s2: 5.0,
            accel_sigma_m_s2: 2.0,
            disturbance_state: true,
            disturbance_walk_sigma_rad_s2: 0.5,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Pid {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

/// Two PIDs in cascade: position error → speed reference → angle (x, y) or
/// thrust (z). PID-1 of the thesis's tables is `outer`, PID-2 `inner`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CascadeGains {
    pub outer: Pid,
    pub inner: Pid,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionGains {
    pub x: CascadeGains,
    pub y: CascadeGains,
    pub z: CascadeGains,
}

impl Default for PositionGains {
    fn default() -> Self {
        let xy = CascadeGains {
            outer: Pid {
                kp: 1.0,
                ki: 0.0,
                kd: 0.0,
            },
            inner: Pid {
                kp: 0.3,
                ki: 0.05,
                kd: 0.0,
            },
        };
        Self {
            x: xy,
            y: xy,
            z: CascadeGains {
                outer: Pid {
                    kp: 2.0,
                    ki: 0.0,
                    kd: 0.0,
                },
                inner: Pid {
                    kp: 4.0,
                    ki: 0.5,
                    kd: 0.0,
                },
            },
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionSettings {
    /// Largest roll/pitch reference the position loop may ask for, rad.
    pub tilt_limit_rad: f64,
    /// Divide the thrust by cos φ cos θ so tilting does not lose altitude.
    pub tilt_compensation: bool,
    /// Add the trajectory's velocity (speed loop) and acceleration (angle)
    /// as feed-forward terms.
    pub feedforward: bool,
    /// Clamp of each integrator state (anti-windup), in its own units.
    pub integral_limit: f64,
    /// Largest speed reference of the outer loops, m/s.
    pub speed_limit_m_s: f64,
    /// Time constant of the low-pass filter on the measured acceleration the
    /// inner (speed) loops differentiate for their D terms, s.
    pub derivative_filter_s: f64,
    /// Gains used when no entry for the attitude controller exists.
    pub gains: PositionGains,
    /// Gains per attitude controller (`lmpc`, `fbl-lmpc`, `nmpc`), as the
    /// thesis tuned one set per controller (Tables 5.6, 5.9, 5.12).
    pub per_controller: BTreeMap<String, PositionGains>,
}

impl Default for PositionSettings {
    fn default() -> Self {
        Self {
            tilt_limit_rad: 0.5,
            tilt_compensation: true,
            feedforward: false,
            integral_limit: 2.0,
            speed_limit_m_s: 5.0,
            derivative_filter_s: 0.02,
            gains: PositionGains::default(),
            per_controller: BTreeMap::new(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FblInputLimits {
    /// The thesis: the QP ignores the torque limits; clip after mapping back.
    #[default]
    Clip,
    /// Bounds on v computed from the current state, so the QP respects the
    /// torque limits over the first move.
    StateDependent,
}

/// How FBL+LMPC reads `r`: a weight on Δv is per (rad/s²)², one on a
/// torque move per (N·m)², and Δv = ΔU/I.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FblWeightUnits {
    /// `r` weighs torque moves, as for LMPC; applied to Δv as r·I²
    /// (Δv = ΔU/I), so the same numbers mean the same for both controllers.
    #[default]
    Torque,
    /// `r` weighs Δv literally (the thesis used the same numbers for both).
    Virtual,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NmpcMode {
    /// Real-time iteration: one SQP step per sample.
    #[default]
    Rti,
    /// SQP until the step is below the tolerance or the iteration cap.
    Converged,
}

/// Settings of one attitude MPC. Keys marked "fbl-lmpc only" or "nmpc only"
/// are ignored by the other controllers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcSettings {
    pub ts_s: f64,
    pub np: u32,
    pub nc: u32,
    /// Weights on `[roll, pitch, yaw]` tracking error.
    pub q: [f64; 3],
    /// Weights on input moves `[ΔU2, ΔU3, ΔU4]` (or Δv for FBL).
    pub r: [f64; 3],
    /// Keep |φ|,|θ| < π/2 over the horizon, and turn less than half a turn
    /// in yaw from the current heading (soft, with slack).
    pub angle_limits: bool,
    /// Weight of the angle-limit slack.
    pub slack_weight: f64,
    /// fbl-lmpc only.
    pub input_limits: FblInputLimits,
    /// fbl-lmpc only: the units `r` is given in.
    pub fbl_r_units: FblWeightUnits,
    /// nmpc only.
    pub mode: NmpcMode,
    /// nmpc only: SQP iteration cap in converged mode.
    pub max_iterations: u32,
    /// nmpc only: converged when the step's ∞-norm is below this.
    pub tolerance: f64,
}

impl MpcSettings {
    fn with(ts_s: f64, np: u32, nc: u32) -> Self {
        Self {
            ts_s,
            np,
            nc,
            q: [1.0; 3],
            r: [0.1; 3],
            angle_limits: true,
            slack_weight: 1.0e4,
            input_limits: FblInputLimits::Clip,
            fbl_r_units: FblWeightUnits::Torque,
            mode: NmpcMode::Rti,
            max_iterations: 10,
            tolerance: 1.0e-6,
        }
    }

    pub fn horizon(&self) -> HorizonSettings {
        HorizonSettings {
            ts_s: self.ts_s,
            np: self.np,
            nc: self.nc,
        }
    }
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self::with(0.01, 30, 6)
    }
}

/// The permanent fallback attitude controller: a PD on each axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FallbackSettings {
    /// Natural frequency of each closed axis, rad/s.
    pub bandwidth_rad_s: f64,
    pub damping: f64,
}

impl Default for FallbackSettings {
    fn default() -> Self {
        Self {
            bandwidth_rad_s: 12.0,
            damping: 0.9,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSettings {
    pub lmpc: MpcSettings,
    #[serde(rename = "fbl-lmpc")]
    pub fbl_lmpc: MpcSettings,
    pub nmpc: MpcSettings,
    pub fallback: FallbackSettings,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            lmpc: MpcSettings::with(0.01, 30, 6),
            fbl_lmpc: MpcSettings::with(0.01, 30, 6),
            nmpc: MpcSettings::with(0.01, 20, 6),
            fallback: FallbackSettings::default(),
        }
    }
}

impl ControllerSettings {
    pub fn get(&self, kind: ControllerKind) -> Option<&MpcSettings> {
        match kind {
            ControllerKind::Lmpc => Some(&self.lmpc),
            ControllerKind::FblLmpc => Some(&self.fbl_lmpc),
            ControllerKind::Nmpc => Some(&self.nmpc),
            ControllerKind::FallbackPd => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LoopMode {
    /// The plant is the clock and waits for every answer: deterministic.
    #[default]
    LockStep,
    /// The plant paces ticks by the wall clock; late commands are missed ticks.
    RealTime,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GraphSettings {
    pub mode: LoopMode,
    /// Lock-step: wall-clock wait for the active command before the plant
    /// declares the tick missed and flies the fallback controller, ms.
    pub tick_timeout_ms: f64,
    /// Consecutive on-time answers a new MPC must give before it takes over.
    pub handover_on_time_ticks: u32,
    /// Run the loop services with SCHED_FIFO (needs privileges; optional).
    pub realtime_priority: bool,
    /// Grace period between SIGTERM and SIGKILL when stopping children, ms.
    pub stop_grace_ms: u64,
    /// Flights flown at the same time, each in its own namespace.
    pub parallel_flights: u32,
    /// A flight's services share one CPU (flights flying at once take the
    /// least busy allowed CPU), when a short probe of the machine finds a
    /// hop on one CPU cheaper than across two; `false` never pins.
    pub one_cpu_per_flight: bool,
    /// A loop service that has not answered for this long (wall clock) while
    /// the plant's fallback flies is declared dead: killed and restarted as
    /// a crash is. Long enough that a loaded machine's late ticks do not
    /// kill a healthy service, s.
    pub dead_after_s: f64,
}

impl Default for GraphSettings {
    fn default() -> Self {
        Self {
            mode: LoopMode::LockStep,
            tick_timeout_ms: 250.0,
            handover_on_time_ticks: 20,
            realtime_priority: false,
            stop_grace_ms: 1000,
            parallel_flights: 1,
            one_cpu_per_flight: true,
            dead_after_s: 2.0,
        }
    }
}

/// Timing of the tracking references (the thesis's path script, SPEC §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceTiming {
    pub duration_s: f64,
    /// The altitude reference steps to the path's first height here.
    pub takeoff_at_s: f64,
    /// The x–y path starts here; path time is `t − path_start_s`.
    pub path_start_s: f64,
    /// References are sampled every `sample_s` (0 = continuous).
    pub sample_s: f64,
    /// How the reference moves between its samples.
    pub interpolation: SampleInterpolation,
    /// Blend from the take-off point into the path instead of jumping.
    pub smooth_entry: bool,
    /// Duration of the smooth entry blend, s.
    pub smooth_entry_s: f64,
    pub yaw_rad: f64,
}

impl Default for ReferenceTiming {
    fn default() -> Self {
        Self {
            duration_s: 43.0,
            takeoff_at_s: 1.0,
            path_start_s: 2.0,
            sample_s: 0.1,
            interpolation: SampleInterpolation::default(),
            smooth_entry: false,
            smooth_entry_s: 2.0,
            yaw_rad: 0.0,
        }
    }
}

/// How a sampled reference moves between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SampleInterpolation {
    /// A straight line from each sample to the next: what Simulink's From
    /// Workspace block does by default with the thesis's `timeseries`.
    #[default]
    Linear,
    /// Each sample held until the next (a staircase). The position loop
    /// turns every step into a jump of its tilt command, so roll and pitch
    /// torques saw at the sample rate.
    Hold,
}

/// References of the attitude-only tests (SPEC §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeTestSettings {
    pub duration_s: f64,
    /// Simultaneous step on roll, pitch and yaw, rad.
    pub step_rad: f64,
    pub step_at_s: f64,
    pub sine_amplitude_rad: f64,
    pub sine_rate_rad_s: f64,
}

impl Default for AttitudeTestSettings {
    fn default() -> Self {
        Self {
            duration_s: 10.0,
            step_rad: 1.0,
            step_at_s: 0.0,
            sine_amplitude_rad: 1.0,
            sine_rate_rad_s: 1.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    pub t_s: f64,
    pub position_m: [f64; 3],
    #[serde(default)]
    pub yaw_rad: f64,
}

/// A path in the world frame (z up). Path time τ starts at
/// `reference.path_start_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TrajectorySpec {
    /// x = cx + r·sin ωτ, y = cy − r·cos ωτ, z = h (starts at (cx, cy − r)).
    Circle {
        radius_m: f64,
        rate_rad_s: f64,
        height_m: f64,
        centre_m: [f64; 2],
    },
    /// x = cx + r·cos ωτ, y = cy + r·sin ωτ, z = z0 + climb·τ.
    Helix {
        radius_m: f64,
        rate_rad_s: f64,
        climb_m_s: f64,
        start_height_m: f64,
        centre_m: [f64; 2],
    },
    /// x = a·cos ωτ, y = a·sin 2ωτ / 2, z = h.
    FigureEight {
        amplitude_m: f64,
        rate_rad_s: f64,
        height_m: f64,
    },
    /// Positions at times, joined smoothly (zero speed at the ends).
    Waypoints { points: Vec<Waypoint> },
}

impl TrajectorySpec {
    /// The thesis's paths (SPEC §6), available under their names.
    pub fn builtin(name: &str) -> Option<Self> {
        match name {
            "circle" => Some(Self::Circle {
                radius_m: 2.0,
                rate_rad_s: 0.3,
                height_m: 3.0,
                centre_m: [0.0, 2.0],
            }),
            "helix" => Some(Self::Helix {
                radius_m: 2.0,
                rate_rad_s: 1.0,
                climb_m_s: 0.3,
                start_height_m: 0.0,
                centre_m: [0.0, 0.0],
            }),
            "figure-eight" => Some(Self::FigureEight {
                amplitude_m: 1.0,
                rate_rad_s: 1.0,
                height_m: 1.0,
            }),
            _ => None,
        }
    }
}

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
    #[serde(default)]
    pub horizon: HorizonOverride,
    /// Overrides the reference / attitude-test duration, s.
    #[serde(default)]
    pub duration_s: Option<f64>,
    #[serde(default)]
    pub events: Vec<Event>,
}

fn zero_list() -> Vec<f64> {
    vec![0.0]
}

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
    /// `<experiment>/<trajectory or test>/<controller>[/sigma=..][/ff]`.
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
}

impl FlightPlan {
    pub fn is_attitude_only(&self) -> bool {
        matches!(self.reference, FlightReference::Attitude(_))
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

fn apply_override(base: &MpcSettings, o: &HorizonOverride) -> MpcSettings {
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

/// A scenario error, with the key it is about and where it is in the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{key}: {message}", location(*.line, *.column))]
pub struct ScenarioError {
    /// Dotted path of the offending key, e.g. `vehicle.mass_kg`.
    pub key: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub message: String,
}

fn location(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!("line {l}, column {c}: "),
        (Some(l), None) => format!("line {l}: "),
        _ => String::new(),
    }
}

/// Largest scenario file read: far above any real scenario (the thesis
/// matrix is 4 KiB), and small enough that junk is refused at once.
pub const MAX_SCENARIO_BYTES: usize = 1 << 20;

/// Longest experiment or trajectory name, in characters: names become
/// parts of flight names, telemetry file names and log directories.
pub const MAX_NAME_CHARS: usize = 64;

/// Most control ticks of one flight. The launcher keeps a flight's telemetry
/// rows in memory until it ends, so this bounds that memory.
pub const MAX_FLIGHT_TICKS: u64 = 1_000_000;

/// Memory one control tick of telemetry takes while a flight flies (the row
/// and its controller name), for the cost stated when a flight is too long.
pub const TELEMETRY_BYTES_PER_TICK: u64 =
    std::mem::size_of::<crate::outputs::TelemetryRow>() as u64 + 16;

/// Most flights of one scenario.
pub const MAX_FLIGHTS: usize = 10_000;

/// Longest wait a `graph` setting may ask for, ms: every one of them is
/// turned into a timer, and a longer one only hides a hung flight.
pub const MAX_WAIT_MS: f64 = 60_000.0;

/// Most flights flown at once (each is five processes).
pub const MAX_PARALLEL_FLIGHTS: u32 = 64;

/// Distance from the origin beyond which the plant declares a flight lost, m.
pub const ENVELOPE_RADIUS_M: f64 = 1000.0;

/// Largest size or coordinate of a path, m: far beyond the envelope, and
/// small enough that no error of a flight's metrics overflows when squared.
pub const MAX_PATH_EXTENT_M: f64 = 1.0e6;

/// Largest rate of a path or test signal, rad/s (ten turns a tick at 100 Hz
/// would be a typo, not a study).
pub const MAX_RATE_RAD_S: f64 = 100.0;

/// Most timed events of one experiment: each flight carries its own copy,
/// and each kill restarts a process.
pub const MAX_EVENTS: usize = 100;

/// Most plant (RK4) steps of one flight: at ≈ 0.3 µs a step, minutes.
pub const MAX_PLANT_STEPS: f64 = 1.0e9;

/// Something a scenario asks for that it may not get: a path the vehicle
/// cannot follow, or one that leaves the flight envelope. Not an error; the
/// flights fly, and the warning goes into the run's report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{key}: {message}", location(*.line, *.column))]
pub struct ScenarioWarning {
    pub key: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub message: String,
}

/// Why `name` cannot be an experiment or trajectory name, if it cannot.
fn name_problem(name: &str, max_chars: usize, one_segment: bool) -> Option<String> {
    let chars = name.chars().count();
    if name.is_empty() {
        return Some("must not be empty".into());
    }
    if chars > max_chars {
        return Some(format!(
            "'{}' is {chars} characters long; at most {max_chars}",
            shown(name)
        ));
    }
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return Some(format!(
            "'{}' contains the control character {}",
            shown(name),
            c.escape_unicode()
        ));
    }
    if one_segment && name.starts_with('.') {
        return Some(format!(
            "'{}' must not start with '.' (its files would be hidden)",
            shown(name)
        ));
    }
    if one_segment && name.contains('/') {
        return Some(format!(
            "'{}' must not contain '/', which separates the parts of a flight name",
            shown(name)
        ));
    }
    None
}

/// A name as it can be printed: escaped, and cut short if long.
fn shown(name: &str) -> String {
    let escaped: String = name.escape_debug().collect();
    match escaped.char_indices().nth(40) {
        Some((i, _)) => format!("{}…", &escaped[..i]),
        None => escaped,
    }
}

/// A byte count for a message: "440 MB".
fn bytes(n: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = n;
    let mut unit = 0;
    while v >= 1000.0 && unit + 1 < units.len() {
        v /= 1000.0;
        unit += 1;
    }
    format!("{} {}", short(v), units[unit])
}

/// A number for a message: at most three decimals, or in exponent form when
/// very large or small (`1e300`, not three hundred digits).
fn short(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{}", (v * 1000.0).round() / 1000.0)
    }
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
    controller: usize,
}

impl FlightSource {
    fn entries(&self, kind: ExperimentKind) -> [(&'static str, Option<usize>); 4] {
        let reference = match kind {
            ExperimentKind::Tracking => "trajectories",
            ExperimentKind::Attitude => "tests",
        };
        [
            (reference, Some(self.reference)),
            ("disturbance_sigma_rad", Some(self.sigma)),
            ("position_feedforward", self.feedforward),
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
    /// Parses and validates a scenario.
    pub fn parse(src: &str) -> Result<Self, ScenarioError> {
        if src.len() > MAX_SCENARIO_BYTES {
            return Err(too_large(Some(src.len() as u64)));
        }
        let scenario: Scenario = toml::from_str(src).map_err(|e| from_toml_error(src, &e))?;
        if let Err((key, message)) = scenario.validate() {
            let (line, column) = locate(src, &key);
            return Err(ScenarioError {
                key,
                line,
                column,
                message,
            });
        }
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

    /// Settings of every MPC with an experiment's horizon override applied:
    /// the one place an override is applied.
    fn mpc_settings(&self, horizon: &HorizonOverride) -> BTreeMap<ControllerKind, MpcSettings> {
        ControllerKind::MPC
            .into_iter()
            .filter_map(|k| Some((k, apply_override(self.controllers.get(k)?, horizon))))
            .collect()
    }

    /// Every flight of the scenario, in the order they are flown.
    pub fn flights(&self) -> Vec<FlightPlan> {
        self.expand().into_iter().map(|(plan, _)| plan).collect()
    }

    /// The flights with where each comes from.
    fn expand(&self) -> Vec<(FlightPlan, FlightSource)> {
        let mut out: Vec<(FlightPlan, FlightSource)> = Vec::new();
        for (ei, exp) in self.experiments.iter().enumerate() {
            let refs: Vec<FlightReference> = match exp.kind {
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
            };
            let (feedforward, ff_listed) = if exp.position_feedforward.is_empty() {
                (vec![self.position.feedforward], false)
            } else {
                (exp.position_feedforward.clone(), true)
            };
            let duration = exp.duration_s.unwrap_or(match exp.kind {
                ExperimentKind::Tracking => self.reference.duration_s,
                ExperimentKind::Attitude => self.attitude_tests.duration_s,
            });
            for (ri, reference) in refs.iter().enumerate() {
                for (si, &sigma) in exp.disturbance_sigma_rad.iter().enumerate() {
                    for (fi, &ff) in feedforward.iter().enumerate() {
                        for (ci, &controller) in exp.controllers.iter().enumerate() {
                            if self.controllers.get(controller).is_none() {
                                continue;
                            }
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
                            let source = FlightSource {
                                experiment: ei,
                                reference: ri,
                                sigma: si,
                                feedforward: ff_listed.then_some(fi),
                                controller: ci,
                            };
                            let plan = FlightPlan {
                                index: out.len(),
                                name,
                                scenario: self.name.clone(),
                                experiment: exp.name.clone(),
                                reference: reference.clone(),
                                controller,
                                mpc: self.mpc_settings(&exp.horizon),
                                fallback: self.controllers.fallback.clone(),
                                position_gains: self.position_gains(controller),
                                position: self.position.clone(),
                                position_feedforward: ff,
                                disturbance_sigma_rad: sigma,
                                duration_s: duration,
                                events: exp.events.clone(),
                                vehicle: self.vehicle.clone(),
                                plant: self.plant.clone(),
                                sensors: self.sensors.clone(),
                                estimator: self.estimator.clone(),
                                graph: self.graph.clone(),
                                reference_timing: self.reference.clone(),
                                attitude_tests: self.attitude_tests.clone(),
                            };
                            out.push((plan, source));
                        }
                    }
                }
            }
        }
        out
    }

    /// Physical and logical checks; `Err((dotted key, message))`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let err = |k: &str, m: String| Err((k.to_string(), m));
        if let Some(why) = name_problem(&self.name, 2 * MAX_NAME_CHARS, false) {
            return err("name", why);
        }
        if let Err((field, why)) = self.vehicle.validate() {
            return err(&format!("vehicle.{field}"), why);
        }
        let step = self.plant.step_s;
        if !(step.is_finite() && step > 0.0) {
            return err("plant.step_s", format!("must be > 0, got {step}"));
        }
        for (name, v) in [
            (
                "sensors.attitude_sigma_rad",
                self.sensors.attitude_sigma_rad,
            ),
            (
                "sensors.body_rate_sigma_rad_s",
                self.sensors.body_rate_sigma_rad_s,
            ),
            ("sensors.position_sigma_m", self.sensors.position_sigma_m),
            (
                "estimator.angular_accel_sigma_rad_s2",
                self.estimator.angular_accel_sigma_rad_s2,
            ),
            (
                "estimator.accel_sigma_m_s2",
                self.estimator.accel_sigma_m_s2,
            ),
            (
                "estimator.disturbance_walk_sigma_rad_s2",
                self.estimator.disturbance_walk_sigma_rad_s2,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(name, format!("a standard deviation must be >= 0, got {v}"));
            }
        }
        let p = &self.position;
        if !(p.tilt_limit_rad.is_finite()
            && p.tilt_limit_rad > 0.0
            && p.tilt_limit_rad < std::f64::consts::FRAC_PI_2)
        {
            return err(
                "position.tilt_limit_rad",
                format!("must be in (0, π/2), got {}", p.tilt_limit_rad),
            );
        }
        for (name, v) in [
            ("position.integral_limit", p.integral_limit),
            ("position.speed_limit_m_s", p.speed_limit_m_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(name, format!("must be > 0, got {v}"));
            }
        }
        if !(p.derivative_filter_s.is_finite() && p.derivative_filter_s >= 0.0) {
            return err(
                "position.derivative_filter_s",
                format!("must be a finite time >= 0, got {}", p.derivative_filter_s),
            );
        }
        let mut gain_sets = vec![("position.gains".to_string(), p.gains)];
        for (k, g) in &p.per_controller {
            if ControllerKind::from_name(k).is_none() {
                return err(
                    &format!("position.per_controller.{k}"),
                    "unknown controller (expected lmpc, fbl-lmpc or nmpc)".into(),
                );
            }
            gain_sets.push((format!("position.per_controller.{k}"), *g));
        }
        for (prefix, g) in gain_sets {
            for (axis, c) in [("x", g.x), ("y", g.y), ("z", g.z)] {
                for (stage, pid) in [("outer", c.outer), ("inner", c.inner)] {
                    for (term, v) in [("kp", pid.kp), ("ki", pid.ki), ("kd", pid.kd)] {
                        if !(v.is_finite() && v >= 0.0) {
                            return err(
                                &format!("{prefix}.{axis}.{stage}.{term}"),
                                format!("gains must be finite and >= 0, got {v}"),
                            );
                        }
                    }
                }
            }
        }
        for kind in ControllerKind::MPC {
            let s = self.controllers.get(kind).expect("MPC settings");
            check_mpc(&format!("controllers.{}", kind.name()), s, step)?;
        }
        let fb = &self.controllers.fallback;
        if !(fb.bandwidth_rad_s.is_finite() && fb.bandwidth_rad_s > 0.0) {
            return err("controllers.fallback.bandwidth_rad_s", "must be > 0".into());
        }
        if !(fb.damping.is_finite() && fb.damping > 0.0) {
            return err("controllers.fallback.damping", "must be > 0".into());
        }
        let g = &self.graph;
        // Below 0.1 ms no service could ever answer in time.
        if !(g.tick_timeout_ms.is_finite() && (0.1..=MAX_WAIT_MS).contains(&g.tick_timeout_ms)) {
            return err(
                "graph.tick_timeout_ms",
                format!(
                    "must be within [0.1, {MAX_WAIT_MS}] ms, got {}",
                    short(g.tick_timeout_ms)
                ),
            );
        }
        if g.stop_grace_ms as f64 > MAX_WAIT_MS {
            return err(
                "graph.stop_grace_ms",
                format!(
                    "must be within [0, {MAX_WAIT_MS}] ms, got {}",
                    g.stop_grace_ms
                ),
            );
        }
        if g.handover_on_time_ticks == 0 {
            return err("graph.handover_on_time_ticks", "must be at least 1".into());
        }
        if !(1..=MAX_PARALLEL_FLIGHTS).contains(&g.parallel_flights) {
            return err(
                "graph.parallel_flights",
                format!(
                    "must be within [1, {MAX_PARALLEL_FLIGHTS}] (each flight is five processes), got {}",
                    g.parallel_flights
                ),
            );
        }
        // Above the stall watchdog's 10 s a frozen service would end the
        // flight before it could be replaced.
        if !(g.dead_after_s.is_finite() && (0.1..=10.0).contains(&g.dead_after_s)) {
            return err(
                "graph.dead_after_s",
                format!("must be within [0.1, 10] s, got {}", g.dead_after_s),
            );
        }
        let r = &self.reference;
        for (name, v) in [
            ("reference.duration_s", r.duration_s),
            ("reference.takeoff_at_s", r.takeoff_at_s),
            ("reference.path_start_s", r.path_start_s),
            ("reference.sample_s", r.sample_s),
            ("reference.smooth_entry_s", r.smooth_entry_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(name, format!("must be a finite time >= 0, got {v}"));
            }
        }
        if r.duration_s <= 0.0 {
            return err("reference.duration_s", "must be > 0".into());
        }
        if r.path_start_s < r.takeoff_at_s {
            return err(
                "reference.path_start_s",
                format!(
                    "the path cannot start ({}) before take-off ({})",
                    r.path_start_s, r.takeoff_at_s
                ),
            );
        }
        if !r.yaw_rad.is_finite() {
            return err("reference.yaw_rad", "must be finite".into());
        }
        if r.smooth_entry && r.smooth_entry_s <= 0.0 {
            return err(
                "reference.smooth_entry_s",
                "must be > 0 when smooth_entry is on".into(),
            );
        }
        if r.sample_s > 0.0 && r.sample_s < step {
            return err(
                "reference.sample_s",
                format!(
                    "must be 0 (continuous) or at least the plant step {step} s, got {}",
                    short(r.sample_s)
                ),
            );
        }
        let a = &self.attitude_tests;
        for (name, v) in [
            ("attitude_tests.duration_s", a.duration_s),
            ("attitude_tests.step_rad", a.step_rad),
            ("attitude_tests.step_at_s", a.step_at_s),
            ("attitude_tests.sine_amplitude_rad", a.sine_amplitude_rad),
            ("attitude_tests.sine_rate_rad_s", a.sine_rate_rad_s),
        ] {
            if !v.is_finite() {
                return err(name, format!("must be finite, got {v}"));
            }
        }
        if a.duration_s <= 0.0 {
            return err("attitude_tests.duration_s", "must be > 0".into());
        }
        for (name, v) in [
            ("attitude_tests.step_rad", a.step_rad),
            ("attitude_tests.sine_amplitude_rad", a.sine_amplitude_rad),
        ] {
            if v.abs() > std::f64::consts::PI {
                return err(
                    name,
                    format!(
                        "an attitude test turns at most half a turn (π rad), got {}",
                        short(v)
                    ),
                );
            }
        }
        if a.sine_rate_rad_s.abs() > MAX_RATE_RAD_S {
            return err(
                "attitude_tests.sine_rate_rad_s",
                format!(
                    "must be within ±{MAX_RATE_RAD_S} rad/s, got {}",
                    short(a.sine_rate_rad_s)
                ),
            );
        }
        for (name, spec) in &self.trajectories {
            if let Some(why) = name_problem(name, MAX_NAME_CHARS, true) {
                return err(&format!("trajectories.{name}"), why);
            }
            check_trajectory(&format!("trajectories.{name}"), spec)?;
        }
        if self.experiments.is_empty() {
            return err(
                "experiments",
                "the scenario flies nothing: add an [[experiments]] entry".into(),
            );
        }
        let mut names = std::collections::BTreeSet::new();
        for (i, e) in self.experiments.iter().enumerate() {
            let key = format!("experiments[{i}]");
            if let Some(why) = name_problem(&e.name, MAX_NAME_CHARS, true) {
                return err(&format!("{key}.name"), format!("an experiment name {why}"));
            }
            if !names.insert(e.name.clone()) {
                return err(
                    &format!("{key}.name"),
                    format!(
                        "experiment names must be unique and non-empty: '{}'",
                        e.name
                    ),
                );
            }
            if e.controllers.is_empty() {
                return err(
                    &format!("{key}.controllers"),
                    "name at least one controller".into(),
                );
            }
            if e.controllers.contains(&ControllerKind::FallbackPd) {
                return err(
                    &format!("{key}.controllers"),
                    "fallback-pd is the plant's safety controller, not an MPC to fly".into(),
                );
            }
            match e.kind {
                ExperimentKind::Tracking => {
                    if e.trajectories.is_empty() {
                        return err(
                            &format!("{key}.trajectories"),
                            "a tracking experiment needs trajectories".into(),
                        );
                    }
                    for t in &e.trajectories {
                        if self.trajectory(t).is_none() {
                            return err(
                                &format!("{key}.trajectories"),
                                format!(
                                    "unknown trajectory '{t}' (built-in: circle, helix, figure-eight; or declare [trajectories.{t}])"
                                ),
                            );
                        }
                    }
                }
                ExperimentKind::Attitude => {
                    if e.tests.is_empty() {
                        return err(
                            &format!("{key}.tests"),
                            "an attitude experiment needs tests (step, sine)".into(),
                        );
                    }
                }
            }
            if e.disturbance_sigma_rad.is_empty() {
                return err(
                    &format!("{key}.disturbance_sigma_rad"),
                    "give at least one σ (0 for none)".into(),
                );
            }
            for s in &e.disturbance_sigma_rad {
                if !(s.is_finite() && *s >= 0.0 && *s < 1.0) {
                    return err(
                        &format!("{key}.disturbance_sigma_rad"),
                        format!("σ must be in [0, 1) rad, got {s}"),
                    );
                }
            }
            if let Some(d) = e.duration_s
                && !(d.is_finite() && d > 0.0)
            {
                return err(
                    &format!("{key}.duration_s"),
                    format!("must be > 0, got {d}"),
                );
            }
            let duration = e.duration_s.unwrap_or(match e.kind {
                ExperimentKind::Tracking => r.duration_s,
                ExperimentKind::Attitude => a.duration_s,
            });
            for kind in &e.controllers {
                let s = apply_override(self.controllers.get(*kind).expect("MPC"), &e.horizon);
                check_mpc(&format!("{key}.horizon"), &s, step)?;
                let ticks = duration / s.ts_s;
                if ticks > MAX_FLIGHT_TICKS as f64 {
                    let from = match (e.duration_s, e.kind) {
                        (Some(_), _) => format!("{key}.duration_s"),
                        (None, ExperimentKind::Tracking) => "reference.duration_s".into(),
                        (None, ExperimentKind::Attitude) => "attitude_tests.duration_s".into(),
                    };
                    let per_tick = TELEMETRY_BYTES_PER_TICK as f64;
                    return err(
                        &from,
                        format!(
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
                        ),
                    );
                }
                let plant_steps = duration / step;
                if plant_steps > MAX_PLANT_STEPS {
                    return err(
                        "plant.step_s",
                        format!(
                            "a plant step of {} s makes {} steps of {key}'s {} s flight; the limit is {} (minutes of integration)",
                            short(step),
                            short(plant_steps.round()),
                            short(duration),
                            short(MAX_PLANT_STEPS)
                        ),
                    );
                }
                if s.ts_s > duration {
                    return err(
                        &format!("{key}.horizon"),
                        format!(
                            "{}'s sample time {} s is longer than the flight ({duration} s)",
                            kind.name(),
                            s.ts_s
                        ),
                    );
                }
            }
            if e.events.len() > MAX_EVENTS {
                return err(
                    &format!("{key}.events"),
                    format!(
                        "{} events; an experiment has at most {MAX_EVENTS}",
                        e.events.len()
                    ),
                );
            }
            for (j, ev) in e.events.iter().enumerate() {
                let ek = format!("{key}.events[{j}]");
                if !(ev.at.is_finite() && ev.at >= 0.0 && ev.at < duration) {
                    return err(
                        &format!("{ek}.at"),
                        format!("must be within the flight [0, {duration}) s, got {}", ev.at),
                    );
                }
                match (&ev.swap, &ev.kill, &ev.freeze) {
                    (Some(_), None, None) => {}
                    (None, Some(service), None) | (None, None, Some(service)) => {
                        if crate::ServiceKind::from_name(service).is_none() {
                            let field = if ev.kill.is_some() { "kill" } else { "freeze" };
                            return err(
                                &format!("{ek}.{field}"),
                                format!(
                                    "unknown service '{service}' (trajectory, position-pid, attitude-mpc, plant, estimator)"
                                ),
                            );
                        }
                    }
                    _ => {
                        return err(
                            &ek,
                            "an event needs exactly one of `swap`, `kill` or `freeze`".into(),
                        );
                    }
                }
                if let Some(to) = ev.swap {
                    if to == ControllerKind::FallbackPd {
                        return err(
                            &format!("{ek}.swap"),
                            "swap to an MPC: lmpc, fbl-lmpc or nmpc".into(),
                        );
                    }
                    let s = apply_override(self.controllers.get(to).expect("MPC"), &e.horizon);
                    for c in &e.controllers {
                        let own =
                            apply_override(self.controllers.get(*c).expect("MPC"), &e.horizon);
                        if (own.ts_s - s.ts_s).abs() > 1e-12 {
                            return err(
                                &format!("{ek}.swap"),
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
                }
            }
        }
        self.check_flights()
    }

    /// The expanded flights: not too many, and each with its own name (the
    /// telemetry file and log directory are named after it).
    fn check_flights(&self) -> Result<(), (String, String)> {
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
                e.controllers.len(),
            ]
            .iter()
            .fold(1usize, |acc, n| acc.saturating_mul(*n));
            total = total.saturating_add(n);
            if total > MAX_FLIGHTS {
                return Err((
                    format!("experiments[{i}]"),
                    format!(
                        "the scenario expands to {} flights with this experiment's {n}; the limit is {MAX_FLIGHTS}",
                        short(total as f64)
                    ),
                ));
            }
        }
        let mut seen: std::collections::HashMap<String, FlightSource> =
            std::collections::HashMap::new();
        for (plan, source) in self.expand() {
            let kind = self.experiments[source.experiment].kind;
            let file = crate::outputs::telemetry_file(&plan.name);
            let file_name = file.trim_start_matches("telemetry/");
            // The longest file name Linux file systems hold.
            if file_name.len() > 255 {
                return Err((
                    format!("experiments[{}].name", source.experiment),
                    format!(
                        "flight '{}' would be written to a telemetry file name of {} bytes; at most 255: shorten the names",
                        shown(&plan.name),
                        file_name.len()
                    ),
                ));
            }
            if let Some(first) = seen.get(&plan.name) {
                let key = if first.experiment == source.experiment {
                    // The list in which the two flights differ names the repeated entry.
                    let ours = source.entries(kind);
                    let (list, index) = ours
                        .iter()
                        .zip(first.entries(kind))
                        .find(|(a, b)| a.1 != b.1)
                        .map_or(ours[3], |(a, _)| *a);
                    format!(
                        "experiments[{}].{list}[{}]",
                        source.experiment,
                        index.unwrap_or(0)
                    )
                } else {
                    format!("experiments[{}].name", source.experiment)
                };
                return Err((
                    key,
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

    /// What the scenario asks for that the vehicle will not do: waypoints
    /// beyond the flight envelope, paths faster than the position loop's
    /// speed limit. `src` is the scenario's text, for the lines.
    pub fn warnings(&self, src: &str) -> Vec<ScenarioWarning> {
        let mut out = Vec::new();
        let mut warn = |key: String, message: String| {
            let (line, column) = locate(src, &key);
            out.push(ScenarioWarning {
                key,
                line,
                column,
                message,
            });
        };
        let limit = self.position.speed_limit_m_s;
        let too_fast = || {
            format!(
                "faster than the position loop's speed limit ({} m/s, position.speed_limit_m_s): the vehicle will fall behind",
                short(limit)
            )
        };
        for (name, spec) in &self.trajectories {
            let key = format!("trajectories.{name}");
            match spec {
                TrajectorySpec::Waypoints { points } => {
                    for (i, p) in points.iter().enumerate() {
                        let d = p.position_m.iter().map(|v| v * v).sum::<f64>().sqrt();
                        if d > ENVELOPE_RADIUS_M {
                            warn(
                                format!("{key}.points[{i}]"),
                                format!(
                                    "this waypoint is {} m from the origin, outside the flight envelope ({ENVELOPE_RADIUS_M} m): the flight will end as diverged on its way",
                                    short(d)
                                ),
                            );
                        }
                        if i == 0 {
                            continue;
                        }
                        let q = &points[i - 1];
                        let dist = (0..3)
                            .map(|k| (p.position_m[k] - q.position_m[k]).powi(2))
                            .sum::<f64>()
                            .sqrt();
                        let speed = dist / (p.t_s - q.t_s);
                        if speed > limit {
                            warn(
                                format!("{key}.points[{i}]"),
                                format!(
                                    "reaching this waypoint from points[{}] takes {} m/s on average, {}",
                                    i - 1,
                                    short(speed),
                                    too_fast()
                                ),
                            );
                        }
                    }
                }
                TrajectorySpec::Circle {
                    radius_m,
                    rate_rad_s,
                    ..
                }
                | TrajectorySpec::Helix {
                    radius_m,
                    rate_rad_s,
                    ..
                } => {
                    let speed = radius_m * rate_rad_s.abs();
                    if speed > limit {
                        warn(
                            format!("{key}.rate_rad_s"),
                            format!("the path runs at {} m/s, {}", short(speed), too_fast()),
                        );
                    }
                }
                TrajectorySpec::FigureEight {
                    amplitude_m,
                    rate_rad_s,
                    ..
                } => {
                    let speed = std::f64::consts::SQRT_2 * amplitude_m * rate_rad_s.abs();
                    if speed > limit {
                        warn(
                            format!("{key}.rate_rad_s"),
                            format!(
                                "the path runs at up to {} m/s, {}",
                                short(speed),
                                too_fast()
                            ),
                        );
                    }
                }
            }
        }
        out
    }
}

/// The error for a scenario over [`MAX_SCENARIO_BYTES`]: `len` bytes, or
/// `None` for a stream of unknown length.
pub fn too_large(len: Option<u64>) -> ScenarioError {
    let size = len.map_or("more than that".into(), |n| bytes(n as f64));
    ScenarioError {
        key: "(file)".into(),
        line: None,
        column: None,
        message: format!(
            "a scenario is at most {} MiB, this is {size}: is it a scenario?",
            MAX_SCENARIO_BYTES >> 20
        ),
    }
}

fn check_mpc(key: &str, s: &MpcSettings, plant_step: f64) -> Result<(), (String, String)> {
    let err = |k: &str, m: String| Err((format!("{key}.{k}"), m));
    if !(s.ts_s.is_finite() && s.ts_s > 0.0) {
        return err(
            "ts_s",
            format!("the sample time must be > 0, got {}", s.ts_s),
        );
    }
    let ratio = s.ts_s / plant_step;
    if !ratio.is_finite() || (ratio - ratio.round()).abs() > 1e-6 || ratio.round() < 1.0 {
        return err(
            "ts_s",
            format!(
                "the sample time {} s must be a whole multiple of the plant step {} s",
                s.ts_s, plant_step
            ),
        );
    }
    if s.np == 0 {
        return err("np", "the prediction horizon must be at least 1".into());
    }
    if s.nc == 0 {
        return err("nc", "the control horizon must be at least 1".into());
    }
    if s.nc > s.np {
        return err(
            "nc",
            format!(
                "the control horizon ({}) cannot exceed the prediction horizon ({})",
                s.nc, s.np
            ),
        );
    }
    if s.np > 200 {
        return err(
            "np",
            format!(
                "a horizon of {} steps is beyond what this tool solves in time (max 200)",
                s.np
            ),
        );
    }
    if s.q.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return err("q", format!("weights must be >= 0, got {:?}", s.q));
    }
    if s.r.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return err(
            "r",
            format!(
                "move weights must be > 0 (the QP needs them), got {:?}",
                s.r
            ),
        );
    }
    if !(s.slack_weight.is_finite() && s.slack_weight > 0.0) {
        return err(
            "slack_weight",
            format!("must be > 0, got {}", s.slack_weight),
        );
    }
    if s.max_iterations == 0 {
        return err("max_iterations", "must be at least 1".into());
    }
    if !(s.tolerance.is_finite() && s.tolerance > 0.0) {
        return err("tolerance", format!("must be > 0, got {}", s.tolerance));
    }
    Ok(())
}

fn check_trajectory(key: &str, spec: &TrajectorySpec) -> Result<(), (String, String)> {
    let err = |k: &str, m: String| Err((format!("{key}.{k}"), m));
    // Finite, and lengths (`_m`, `_m_s`) and rates (`_rad_s`) within bounds.
    let finite = |vals: &[(&str, f64)]| -> Result<(), (String, String)> {
        for (k, v) in vals {
            if !v.is_finite() {
                return err(k, format!("must be finite, got {v}"));
            }
            let (limit, unit) = if k.ends_with("_rad_s") {
                (MAX_RATE_RAD_S, "rad/s")
            } else {
                (MAX_PATH_EXTENT_M, "m (m/s)")
            };
            if v.abs() > limit {
                return err(
                    k,
                    format!("must be within ±{limit} {unit}, got {}", short(*v)),
                );
            }
        }
        Ok(())
    };
    match spec {
        TrajectorySpec::Circle {
            radius_m,
            rate_rad_s,
            height_m,
            centre_m,
        } => {
            finite(&[
                ("radius_m", *radius_m),
                ("rate_rad_s", *rate_rad_s),
                ("height_m", *height_m),
                ("centre_m", centre_m[0]),
                ("centre_m", centre_m[1]),
            ])?;
            if *radius_m <= 0.0 {
                return err("radius_m", "must be > 0".into());
            }
            if *height_m < 0.0 {
                return err("height_m", "must be >= 0 (z is up)".into());
            }
        }
        TrajectorySpec::Helix {
            radius_m,
            rate_rad_s,
            climb_m_s,
            start_height_m,
            centre_m,
        } => {
            finite(&[
                ("radius_m", *radius_m),
                ("rate_rad_s", *rate_rad_s),
                ("climb_m_s", *climb_m_s),
                ("start_height_m", *start_height_m),
                ("centre_m", centre_m[0]),
                ("centre_m", centre_m[1]),
            ])?;
            if *radius_m <= 0.0 {
                return err("radius_m", "must be > 0".into());
            }
            if *start_height_m < 0.0 {
                return err("start_height_m", "must be >= 0 (z is up)".into());
            }
        }
        TrajectorySpec::FigureEight {
            amplitude_m,
            rate_rad_s,
            height_m,
        } => {
            finite(&[
                ("amplitude_m", *amplitude_m),
                ("rate_rad_s", *rate_rad_s),
                ("height_m", *height_m),
            ])?;
            if *amplitude_m <= 0.0 {
                return err("amplitude_m", "must be > 0".into());
            }
            if *height_m < 0.0 {
                return err("height_m", "must be >= 0 (z is up)".into());
            }
        }
        TrajectorySpec::Waypoints { points } => {
            if points.is_empty() {
                return err("points", "give at least one waypoint".into());
            }
            let mut last = f64::NEG_INFINITY;
            for (i, p) in points.iter().enumerate() {
                if !(p.t_s.is_finite()
                    && p.position_m.iter().all(|v| v.is_finite())
                    && p.yaw_rad.is_finite())
                {
                    return err(&format!("points[{i}]"), "must be finite".into());
                }
                if p.position_m.iter().any(|v| v.abs() > MAX_PATH_EXTENT_M) {
                    return err(
                        &format!("points[{i}]"),
                        format!(
                            "coordinates must be within ±{MAX_PATH_EXTENT_M} m, got {:?}",
                            p.position_m
                        ),
                    );
                }
                if p.t_s <= last {
                    return err(
                        &format!("points[{i}].t_s"),
                        format!("times must increase, got {} after {last}", p.t_s),
                    );
                }
                if p.position_m[2] < 0.0 {
                    return err(
                        &format!("points[{i}].position_m"),
                        "z must be >= 0 (z is up)".into(),
                    );
                }
                last = p.t_s;
            }
        }
    }
    Ok(())
}

fn from_toml_error(src: &str, e: &toml::de::Error) -> ScenarioError {
    let (line, column) = match e.span() {
        Some(span) => {
            let (l, c) = line_col(src, span.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    // toml's message repeats the source excerpt; keep its first line.
    let message = e
        .message()
        .lines()
        .next()
        .unwrap_or("invalid TOML")
        .to_string();
    let mut key = key_at(src, e.span().map(|s| s.start));
    // A missing field is reported on its table: name the field too.
    if let Some(field) = message
        .strip_prefix("missing field `")
        .and_then(|m| m.strip_suffix('`'))
    {
        key = if key == "(file)" {
            field.to_string()
        } else {
            format!("{key}.{field}")
        };
    }
    ScenarioError {
        key,
        line,
        column,
        message,
    }
}

fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let before = &src[..offset.min(src.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |nl| before.len() - nl - 1)
        + 1;
    (line, column)
}

/// Best-effort dotted key at a byte offset: the enclosing table header plus the
/// key on that line.
fn key_at(src: &str, offset: Option<usize>) -> String {
    let Some(offset) = offset else {
        return String::from("(file)");
    };
    let before = &src[..offset.min(src.len())];
    let mut table = String::new();
    for line in before.lines() {
        let t = line.trim();
        if t.starts_with('[') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
        }
    }
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line_end = src[line_start..]
        .find('\n')
        .map_or(src.len(), |i| line_start + i);
    let this_line = src[line_start..line_end].trim();
    let key = if this_line.starts_with('[') {
        // The error is on a table header (e.g. a field missing from it).
        table = this_line
            .trim_matches(|c| c == '[' || c == ']')
            .trim()
            .to_string();
        String::new()
    } else {
        this_line.split('=').next().unwrap_or("").trim().to_string()
    };
    match (table.is_empty(), key.is_empty()) {
        (true, true) => "(file)".into(),
        (true, false) => key,
        (false, true) => table,
        (false, false) => format!("{table}.{key}"),
    }
}

/// Line and column of a dotted key (`a.b[2].c`) in the source, for errors
/// found after parsing. Falls back to the nearest existing parent.
pub fn locate(src: &str, key: &str) -> (Option<usize>, Option<usize>) {
    let Ok(doc) = src.parse::<toml_edit::Document<String>>() else {
        return (None, None);
    };
    let mut item: &toml_edit::Item = doc.as_item();
    let mut best = None;
    for part in key.split('.') {
        let (name, index) = match part.find('[') {
            Some(b) => (
                &part[..b],
                part[b + 1..part.len() - 1].parse::<usize>().ok(),
            ),
            None => (part, None),
        };
        let Some(next) = item.get(name) else { break };
        item = next;
        if let Some(i) = index {
            let Some(next) = item.get(i) else { break };
            item = next;
        }
        if let Some(span) = item_span(item) {
            best = Some(span);
        }
    }
    match best {
        Some(offset) => {
            let (l, c) = line_col(src, offset);
            (Some(l), Some(c))
        }
        None => (None, None),
    }
}

fn item_span(item: &toml_edit::Item) -> Option<usize> {
    match item {
        toml_edit::Item::Value(v) => v.span().map(|s| s.start),
        toml_edit::Item::Table(t) => t.span().map(|s| s.start),
        toml_edit::Item::ArrayOfTables(a) => a.span().map(|s| s.start),
        toml_edit::Item::None => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "minimal"

[[experiments]]
name = "track"
kind = "tracking"
trajectories = ["circle"]
controllers = ["lmpc", "nmpc"]
"#;

    #[test]
    fn minimal_scenario_expands_to_flights() {
        let s = Scenario::parse(MINIMAL).unwrap();
        let flights = s.flights();
        assert_eq!(flights.len(), 2);
        assert_eq!(flights[0].name, "track/circle/lmpc");
        assert_eq!(flights[1].flying().np, 20);
        assert_eq!(flights[0].ticks(), 4300);
        assert_eq!(flights[0].substeps(0.001), 10);
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        let src = MINIMAL.replace(
            "kind = \"tracking\"",
            "kind = \"tracking\"\ncolour = \"red\"",
        );
        let e = Scenario::parse(&src).unwrap_err();
        assert_eq!(e.line, Some(7), "{e}");
        assert!(e.message.contains("colour"), "{e}");
    }

    #[test]
    fn impossible_values_name_key_and_line() {
        let src = format!("{MINIMAL}\n[vehicle]\nmass_kg = -1.0\n");
        let e = Scenario::parse(&src).unwrap_err();
        assert_eq!(e.key, "vehicle.mass_kg");
        assert_eq!(e.line, Some(11), "{e}");

        let src = format!("{MINIMAL}\n[controllers.lmpc]\nnp = 3\nnc = 5\n");
        let e = Scenario::parse(&src).unwrap_err();
        assert_eq!(e.key, "controllers.lmpc.nc");
        assert_eq!(e.line, Some(12), "{e}");

        let src = format!("{MINIMAL}\n[controllers.nmpc]\nts_s = 0.0125\n");
        let e = Scenario::parse(&src).unwrap_err();
        assert_eq!(e.key, "controllers.nmpc.ts_s");
        assert!(e.message.contains("multiple"), "{e}");
    }

    #[test]
    fn wrong_type_is_reported_with_line() {
        let src = format!("{MINIMAL}\n[plant]\nstep_s = \"fast\"\n");
        let e = Scenario::parse(&src).unwrap_err();
        assert_eq!(e.line, Some(11), "{e}");
        assert!(e.key.contains("step_s"), "{e}");
    }

    #[test]
    fn a_missing_field_names_its_table_and_the_field() {
        let src = MINIMAL.replace("kind = \"tracking\"\n", "");
        assert_ne!(src, MINIMAL);
        let e = Scenario::parse(&src).unwrap_err();
        assert_eq!(e.key, "experiments.kind", "{e}");
        let header = src
            .lines()
            .position(|l| l.trim() == "[[experiments]]")
            .unwrap()
            + 1;
        assert_eq!(e.line, Some(header), "{e}");
    }

    fn refused(src: &str) -> ScenarioError {
        match Scenario::parse(src) {
            Ok(_) => panic!("accepted:\n{src}"),
            Err(e) => e,
        }
    }

    #[test]
    fn a_controller_listed_twice_is_refused_naming_both_entries() {
        let src = MINIMAL.replace(r#"["lmpc", "nmpc"]"#, r#"["lmpc", "nmpc", "lmpc"]"#);
        let e = refused(&src);
        assert_eq!(e.key, "experiments[0].controllers[2]", "{e}");
        assert!(
            e.message.contains("track/circle/lmpc") && e.message.contains("controllers[0]"),
            "{e}"
        );
        assert_eq!(e.line, Some(8), "{e}");
    }

    #[test]
    fn a_sigma_listed_twice_is_refused_naming_both_entries() {
        let src = format!("{MINIMAL}disturbance_sigma_rad = [0.02, 0.0, 0.020]\n");
        let e = refused(&src);
        assert_eq!(e.key, "experiments[0].disturbance_sigma_rad[2]", "{e}");
        assert!(e.message.contains("disturbance_sigma_rad[0]"), "{e}");
    }

    #[test]
    fn a_trajectory_listed_twice_is_refused() {
        let src = MINIMAL.replace(r#"["circle"]"#, r#"["circle", "helix", "circle"]"#);
        assert_eq!(refused(&src).key, "experiments[0].trajectories[2]");
    }

    #[test]
    fn names_are_one_plain_segment_of_a_flight_name() {
        let long = "x".repeat(300);
        for (name, why) in [
            ("a\u{0}b", "control character"),
            ("tab\there", "control character"),
            (long.as_str(), "at most"),
            (".hidden", "'.'"),
            ("x/circle", "'/'"),
            ("", "empty"),
        ] {
            let escaped = toml::Value::String(name.to_string()).to_string();
            let src = MINIMAL.replace(r#"name = "track""#, &format!("name = {escaped}"));
            let e = refused(&src);
            assert_eq!(e.key, "experiments[0].name", "{name:?}: {e}");
            assert!(e.message.contains(why), "{name:?}: {e}");
            assert_eq!(e.line, Some(5), "{name:?}: {e}");
        }
        let src = format!(
            "{MINIMAL}\n[trajectories.\"fast\\u0000\"]\nkind = \"waypoints\"\npoints = [{{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }}]\n"
        );
        let e = refused(&src);
        assert!(e.key.starts_with("trajectories."), "{e}");
        assert!(e.message.contains("control character"), "{e}");
    }

    #[test]
    fn graph_settings_that_become_waits_or_processes_are_bounded() {
        for (table, key, bad) in [
            ("graph", "tick_timeout_ms", "1e300"),
            ("graph", "tick_timeout_ms", "1e-9"),
            ("graph", "stop_grace_ms", "9223372036854775807"),
            ("graph", "parallel_flights", "100000"),
        ] {
            let src = format!("{MINIMAL}\n[{table}]\n{key} = {bad}\n");
            let e = refused(&src);
            assert_eq!(e.key, format!("{table}.{key}"), "{bad}: {e}");
            assert!(e.message.contains("within"), "{bad}: {e}");
            assert_eq!(e.line, Some(11), "{bad}: {e}");
        }
    }

    #[test]
    fn a_flight_too_long_to_keep_in_memory_is_refused_with_its_cost() {
        let src = format!("{MINIMAL}\n[reference]\nduration_s = 1e9\n");
        let e = refused(&src);
        assert_eq!(e.key, "reference.duration_s", "{e}");
        assert_eq!(e.line, Some(11), "{e}");
        assert!(
            e.message.starts_with("duration_s = 1e9 s is 1e11 ticks"),
            "{e}"
        );
        assert!(e.message.contains("TB of telemetry"), "{e}");
        assert!(e.message.contains("the limit is"), "{e}");
        let src = format!("{MINIMAL}duration_s = 1e9\n");
        assert_eq!(refused(&src).key, "experiments[0].duration_s");
    }

    #[test]
    fn an_experiment_of_too_many_flights_is_refused() {
        let sigmas: Vec<String> = (0..200)
            .map(|i| format!("{}", f64::from(i) * 1e-3))
            .collect();
        let src = format!(
            "{}disturbance_sigma_rad = [{}]\nposition_feedforward = [true, false]\n",
            MINIMAL
                .replace(r#"["lmpc", "nmpc"]"#, r#"["lmpc", "nmpc", "fbl-lmpc"]"#)
                .replace(r#"["circle"]"#, r#"["circle", "helix", "figure-eight"]"#)
                .replace("[[experiments]]", "[[experiments]]\nduration_s = 1.0"),
            sigmas.join(", ")
        );
        let mut text = src.clone();
        for i in 1..3 {
            text.push_str(
                &src[src.find("[[experiments]]").unwrap()..]
                    .replace(r#"name = "track""#, &format!(r#"name = "track{i}""#)),
            );
        }
        let e = refused(&text);
        assert!(e.key.starts_with("experiments"), "{e}");
        assert!(
            e.message.contains("flights") && e.message.contains("limit"),
            "{e}"
        );
    }

    #[test]
    fn a_file_larger_than_the_cap_is_refused_before_parsing() {
        let src = format!("{MINIMAL}#{}\n", "x".repeat(MAX_SCENARIO_BYTES));
        let e = refused(&src);
        assert_eq!(e.key, "(file)", "{e}");
        assert!(e.message.contains("MiB"), "{e}");
    }

    #[test]
    fn what_the_flight_would_fail_on_or_record_as_infinity_is_refused() {
        let circle = |body: &str| {
            format!(
                "{}\n[trajectories.c]\nkind = \"circle\"\n{body}\n",
                MINIMAL.replace(r#"["circle"]"#, r#"["c"]"#)
            )
        };
        let good = "radius_m = 1.0\nrate_rad_s = 0.5\nheight_m = 1.0\ncentre_m = [0.0, 0.0]";
        assert!(Scenario::parse(&circle(good)).is_ok());
        for (src, key) in [
            (
                format!("{MINIMAL}\n[reference]\nsmooth_entry = true\nsmooth_entry_s = 0.0\n"),
                "reference.smooth_entry_s",
            ),
            (
                format!("{MINIMAL}\n[reference]\nsample_s = 1e-300\n"),
                "reference.sample_s",
            ),
            (
                format!("{MINIMAL}\n[attitude_tests]\nstep_rad = 1e300\n"),
                "attitude_tests.step_rad",
            ),
            (
                format!("{MINIMAL}\n[attitude_tests]\nsine_amplitude_rad = -1e300\n"),
                "attitude_tests.sine_amplitude_rad",
            ),
            (
                format!("{MINIMAL}\n[attitude_tests]\nsine_rate_rad_s = 1e300\n"),
                "attitude_tests.sine_rate_rad_s",
            ),
            (
                circle(&good.replace("radius_m = 1.0", "radius_m = 1e300")),
                "trajectories.c.radius_m",
            ),
            (
                circle(&good.replace("rate_rad_s = 0.5", "rate_rad_s = 1e300")),
                "trajectories.c.rate_rad_s",
            ),
            (
                circle(&good.replace("[0.0, 0.0]", "[1e300, 0.0]")),
                "trajectories.c.centre_m",
            ),
            (
                circle(&good.replace("height_m = 1.0", "height_m = 1e300")),
                "trajectories.c.height_m",
            ),
            (
                format!(
                    "{}\n[trajectories.w]\nkind = \"waypoints\"\npoints = [{{ t_s = 0.0, position_m = [1e300, 0.0, 1.0] }}]\n",
                    MINIMAL.replace(r#"["circle"]"#, r#"["w"]"#)
                ),
                "trajectories.w.points[0]",
            ),
            (
                format!("{MINIMAL}\n[plant]\nstep_s = 1e-9\n"),
                "plant.step_s",
            ),
        ] {
            let e = refused(&src);
            assert_eq!(e.key, key, "{e}");
            assert!(e.line.is_some(), "{e}");
        }
    }

    #[test]
    fn an_experiment_with_more_events_than_a_flight_can_take_is_refused() {
        let events: Vec<String> = (0..=MAX_EVENTS)
            .map(|i| {
                format!(
                    "{{ at = {}, kill = \"plant\" }}",
                    f64::from(i as u32) * 0.001
                )
            })
            .collect();
        let src = format!("{MINIMAL}events = [{}]\n", events.join(", "));
        let e = refused(&src);
        assert_eq!(e.key, "experiments[0].events", "{e}");
        assert!(e.message.contains("at most 100"), "{e}");
    }

    #[test]
    fn a_heading_beyond_half_a_turn_is_accepted() {
        let src = format!(
            "{}\n[trajectories.turn]\nkind = \"waypoints\"\npoints = [{{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }}, {{ t_s = 10.0, position_m = [0.0, 0.0, 1.0], yaw_rad = 6.28 }}]\n",
            MINIMAL.replace(r#"["circle"]"#, r#"["turn"]"#)
        );
        let s = Scenario::parse(&src).unwrap();
        assert!(s.warnings(&src).is_empty(), "{:?}", s.warnings(&src));
    }

    #[test]
    fn waypoints_far_outside_the_envelope_or_too_fast_are_warnings() {
        let with = |points: &str| {
            format!(
                "{}\n[trajectories.far]\nkind = \"waypoints\"\npoints = [{points}]\n",
                MINIMAL.replace(r#"["circle"]"#, r#"["far"]"#)
            )
        };
        let src = with(
            "{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }, { t_s = 10.0, position_m = [5000.0, 0.0, 1.0] }",
        );
        let w = Scenario::parse(&src).unwrap().warnings(&src);
        assert!(
            w.iter()
                .any(|w| w.key == "trajectories.far.points[1]" && w.message.contains("envelope")),
            "{w:?}"
        );
        assert!(w.iter().any(|w| w.message.contains("m/s")), "{w:?}");
        assert!(w.iter().all(|w| w.line == Some(12)), "{w:?}");
        let src = with(
            "{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }, { t_s = 1.0, position_m = [20.0, 0.0, 1.0] }",
        );
        let w = Scenario::parse(&src).unwrap().warnings(&src);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].message.contains("20 m/s"), "{w:?}");
        assert!(w[0].to_string().starts_with("line 12, column "), "{}", w[0]);
    }

    #[test]
    fn the_shipped_scenarios_give_no_warnings() {
        for src in [
            include_str!("../../../scenarios/thesis.toml"),
            include_str!("../../../scenarios/circle.toml"),
            include_str!("../../../scenarios/swap-and-kill.toml"),
        ] {
            let s = Scenario::parse(src).unwrap();
            assert!(s.warnings(src).is_empty(), "{:?}", s.warnings(src));
        }
    }

    #[test]
    fn events_need_exactly_one_action() {
        let src = MINIMAL.replace(
            "controllers = [\"lmpc\", \"nmpc\"]",
            "controllers = [\"lmpc\"]\nevents = [{ at = 5.0 }]",
        );
        let e = Scenario::parse(&src).unwrap_err();
        assert_eq!(e.key, "experiments[0].events[0]", "{e}");
    }
}
