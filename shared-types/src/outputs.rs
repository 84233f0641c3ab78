//! Schemas of the run directory (docs/interfaces.md): one telemetry row per
//! control tick (`telemetry/*.csv`) and `metrics.json`. Writers and readers (launcher,
//! report, dashboard, server) all use these types.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub const METRICS_SCHEMA: &str = "quadmpc.metrics/1";
pub const BENCH_SCHEMA: &str = "quadmpc.bench/1";

/// One control tick of a flight. Column names carry their units.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TelemetryRow {
    pub tick: u64,
    pub t_s: f64,
    // Reference from the trajectory generator.
    pub ref_x_m: f64,
    pub ref_y_m: f64,
    pub ref_z_m: f64,
    pub ref_yaw_rad: f64,
    // Output of the position loop (attitude references and thrust).
    pub cmd_thrust_n: f64,
    pub cmd_roll_rad: f64,
    pub cmd_pitch_rad: f64,
    pub cmd_yaw_rad: f64,
    // True state.
    pub x_m: f64,
    pub y_m: f64,
    pub z_m: f64,
    pub vx_m_s: f64,
    pub vy_m_s: f64,
    pub vz_m_s: f64,
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub yaw_rad: f64,
    pub roll_rate_rad_s: f64,
    pub pitch_rate_rad_s: f64,
    pub yaw_rate_rad_s: f64,
    // State estimate the controllers used.
    pub est_x_m: f64,
    pub est_y_m: f64,
    pub est_z_m: f64,
    pub est_roll_rad: f64,
    pub est_pitch_rad: f64,
    pub est_yaw_rad: f64,
    // Command applied by the plant over the interval after this tick.
    pub u1_n: f64,
    pub u2_nm: f64,
    pub u3_nm: f64,
    pub u4_nm: f64,
    pub rotor1_rpm: f64,
    pub rotor2_rpm: f64,
    pub rotor3_rpm: f64,
    pub rotor4_rpm: f64,
    /// Controller that flew this interval ("lmpc", ..., "fallback-pd").
    pub controller: String,
    pub controller_id: u32,
    pub missed_ticks: u64,
    pub solver_iterations: u32,
    pub solve_status: u32,
    // Per-service compute time for this tick, µs.
    pub trajectory_us: f64,
    pub position_pid_us: f64,
    pub attitude_mpc_us: f64,
    pub plant_us: f64,
    pub estimator_us: f64,
    // The estimator's parameter estimate of this tick (0 in a run recorded
    // before it existed).
    #[serde(default)]
    pub mass_estimate_kg: f64,
    #[serde(default)]
    pub inertia_estimate_xx_kg_m2: f64,
    #[serde(default)]
    pub inertia_estimate_yy_kg_m2: f64,
    #[serde(default)]
    pub inertia_estimate_zz_kg_m2: f64,
    // What the flying MPC commanded for the interval after this tick,
    // before the plant's rotors bound it (`u*` is what they delivered); on
    // a tick the fallback flew, what it applied. 0 in a run recorded before
    // they existed.
    #[serde(default)]
    pub mpc_u1_n: f64,
    #[serde(default)]
    pub mpc_u2_nm: f64,
    #[serde(default)]
    pub mpc_u3_nm: f64,
    #[serde(default)]
    pub mpc_u4_nm: f64,
    // The attitude over the plant's fine steps of the interval that ended at
    // this tick ([`crate::AttitudeTrace`]); `trace_step_s` 0: none (the first
    // tick, or a run recorded before they existed).
    #[serde(default)]
    pub trace_step_s: f64,
    #[serde(default)]
    pub roll_min_rad: f64,
    #[serde(default)]
    pub roll_max_rad: f64,
    #[serde(default)]
    pub roll_mean_rad: f64,
    #[serde(default)]
    pub roll_mean_sq_rad2: f64,
    #[serde(default)]
    pub pitch_min_rad: f64,
    #[serde(default)]
    pub pitch_max_rad: f64,
    #[serde(default)]
    pub pitch_mean_rad: f64,
    #[serde(default)]
    pub pitch_mean_sq_rad2: f64,
    #[serde(default)]
    pub yaw_min_rad: f64,
    #[serde(default)]
    pub yaw_max_rad: f64,
    #[serde(default)]
    pub yaw_mean_rad: f64,
    #[serde(default)]
    pub yaw_mean_sq_rad2: f64,
}

impl TelemetryRow {
    /// The signal columns, recorded the same way by the process graph and
    /// the in-process loop: the tick's reference, attitude command, true
    /// state and estimate, the wrench applied over the tick and the rotor
    /// speeds after it. Tick and time (the reference may be one held from an
    /// earlier tick), controller, timing and solver columns are the caller's.
    pub fn signals(
        sp: &crate::Setpoint,
        cmd: &crate::AttitudeCommand,
        truth: &crate::VehicleState,
        est: &crate::StateEstimate,
        applied: [f64; 4],
        rotor_rpm: [f64; 4],
    ) -> Self {
        Self {
            ref_x_m: sp.position[0],
            ref_y_m: sp.position[1],
            ref_z_m: sp.position[2],
            ref_yaw_rad: sp.yaw,
            cmd_thrust_n: cmd.thrust,
            cmd_roll_rad: cmd.roll,
            cmd_pitch_rad: cmd.pitch,
            cmd_yaw_rad: cmd.yaw,
            x_m: truth.position[0],
            y_m: truth.position[1],
            z_m: truth.position[2],
            vx_m_s: truth.velocity[0],
            vy_m_s: truth.velocity[1],
            vz_m_s: truth.velocity[2],
            roll_rad: truth.attitude[0],
            pitch_rad: truth.attitude[1],
            yaw_rad: truth.attitude[2],
            roll_rate_rad_s: truth.euler_rates[0],
            pitch_rate_rad_s: truth.euler_rates[1],
            yaw_rate_rad_s: truth.euler_rates[2],
            est_x_m: est.position[0],
            est_y_m: est.position[1],
            est_z_m: est.position[2],
            est_roll_rad: est.attitude[0],
            est_pitch_rad: est.attitude[1],
            est_yaw_rad: est.attitude[2],
            u1_n: applied[0],
            u2_nm: applied[1],
            u3_nm: applied[2],
            u4_nm: applied[3],
            rotor1_rpm: rotor_rpm[0],
            rotor2_rpm: rotor_rpm[1],
            rotor3_rpm: rotor_rpm[2],
            rotor4_rpm: rotor_rpm[3],
            ..Self::default()
        }
    }

    /// The row with the command of the controller that flew (`mpc_u*`).
    pub fn with_command(self, u: [f64; 4]) -> Self {
        let [mpc_u1_n, mpc_u2_nm, mpc_u3_nm, mpc_u4_nm] = u;
        Self {
            mpc_u1_n,
            mpc_u2_nm,
            mpc_u3_nm,
            mpc_u4_nm,
            ..self
        }
    }

    /// The row with the plant's fine trace of the interval before it.
    pub fn with_trace(self, t: &crate::AttitudeTrace) -> Self {
        if t.samples == 0 {
            return self;
        }
        let [rmin, pmin, ymin] = t.min;
        let [rmax, pmax, ymax] = t.max;
        let [rmean, pmean, ymean] = t.mean;
        let [rsq, psq, ysq] = t.mean_sq;
        Self {
            trace_step_s: t.step_s,
            roll_min_rad: rmin,
            roll_max_rad: rmax,
            roll_mean_rad: rmean,
            roll_mean_sq_rad2: rsq,
            pitch_min_rad: pmin,
            pitch_max_rad: pmax,
            pitch_mean_rad: pmean,
            pitch_mean_sq_rad2: psq,
            yaw_min_rad: ymin,
            yaw_max_rad: ymax,
            yaw_mean_rad: ymean,
            yaw_mean_sq_rad2: ysq,
            ..self
        }
    }

    /// The row with the parameter estimate's columns.
    pub fn with_parameters(self, p: &crate::ParameterEstimate) -> Self {
        let [xx, yy, zz] = p.inertia_kg_m2;
        Self {
            mass_estimate_kg: p.mass_kg,
            inertia_estimate_xx_kg_m2: xx,
            inertia_estimate_yy_kg_m2: yy,
            inertia_estimate_zz_kg_m2: zz,
            ..self
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Xyz {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Rpy<T> {
    pub roll: T,
    pub pitch: T,
    pub yaw: T,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct U1234 {
    pub u1: f64,
    pub u2: f64,
    pub u3: f64,
    pub u4: f64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct U234 {
    pub u2: f64,
    pub u3: f64,
    pub u4: f64,
}

/// Median, 99th percentile and maximum of a sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub median: f64,
    pub p99: f64,
    pub max: f64,
}

/// Settings of the attitude controller a flight used.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct HorizonSettings {
    pub ts_s: f64,
    pub np: u32,
    pub nc: u32,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackingMetrics {
    /// Flight name, `<experiment>/<trajectory>/<controller>[/...]`; its
    /// telemetry file is [`telemetry_file`] of it.
    pub flight: String,
    pub trajectory: String,
    pub controller: String,
    pub disturbance_sigma_rad: f64,
    pub position_feedforward: bool,
    /// Over the whole flight, take-off included.
    pub rmse_m: Xyz,
    pub iae_m_s: Xyz,
    pub max_err_m: Xyz,
    /// Sim time the tracking window starts (`reference.tracking_window_start_s`).
    #[serde(default)]
    pub window_start_s: f64,
    /// Over the tracking window, t ≥ `window_start_s`; `None` when the
    /// flight ended before it.
    #[serde(default)]
    pub rmse_window_m: Option<Xyz>,
    #[serde(default)]
    pub iae_window_m_s: Option<Xyz>,
    #[serde(default)]
    pub max_err_window_m: Option<Xyz>,
    pub effort_abs: U1234,
    pub effort_sq: U1234,
    /// The thesis's signed |∫U dt|, for comparison with its Tables 5.4–5.5.
    pub effort_signed_abs: U1234,
    pub ticks: u64,
    pub missed_ticks: u64,
    pub diverged: bool,
    /// Why the flight diverged or ended early (which service, tick, quantity).
    pub diagnosis: Option<String>,
    /// Share of ticks at which each delivered torque sat at its limit.
    pub torque_sat_frac: U234,
    /// The same of the torques the MPC commanded (`mpc_u*`): where it asked
    /// for its limit, which the rotors may still deliver less of.
    #[serde(default)]
    pub torque_sat_frac_commanded: U234,
    /// Switches per second of each delivered torque: ticks where its
    /// increment changes sign with a jump over 10 % of its limit range.
    #[serde(default)]
    pub chatter_per_s: U234,
    /// Who flew the flight: each controller and its share of the ticks, in
    /// the order they first flew (a swap, a fallback episode).
    #[serde(default)]
    pub flown_by: Vec<FlownShare>,
    pub ts_s: f64,
    pub np: u32,
    pub nc: u32,
    /// Wall time of the flight, s.
    pub wall_s: f64,
    /// False when the run was interrupted before this flight finished.
    pub complete: bool,
}

/// A controller's share of a flight's ticks.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FlownShare {
    pub controller: String,
    pub share: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AttitudeMetrics {
    pub flight: String,
    pub test: String,
    pub controller: String,
    /// Overshoot, settling and RMSE come from the plant's fine trace at this
    /// step (s) when there is one, else (`None`) from the controller's samples.
    #[serde(default)]
    pub trace_step_s: Option<f64>,
    pub overshoot_pct: Rpy<f64>,
    /// The overshoot seen at the controller's samples only: what a peak
    /// between two samples hides from them.
    #[serde(default)]
    pub overshoot_sampled_pct: Rpy<f64>,
    pub settling_s: Rpy<Option<f64>>,
    /// From the controller's samples (10 % and 90 % crossings interpolated).
    pub rise_s: Rpy<Option<f64>>,
    pub rmse_rad: Rpy<f64>,
    pub effort_abs: U234,
    pub effort_sq: U234,
    pub effort_signed_abs: U234,
    pub solve_us: Percentiles,
    pub ts_s: f64,
    pub np: u32,
    pub nc: u32,
    pub diverged: bool,
    pub diagnosis: Option<String>,
    pub complete: bool,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ServiceMetrics {
    pub pid: u32,
    pub messages: u64,
    pub compute_us: Percentiles,
    /// Messages received and rejected (non-finite, out of order, wrong id).
    #[serde(default)]
    pub rejected: u64,
    /// Messages overwritten in a full inbox before this process read them.
    #[serde(default)]
    pub lost: u64,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FlightServices {
    pub flight: String,
    /// Keyed by service name: trajectory, position-pid, attitude-mpc, plant, estimator.
    pub services: BTreeMap<String, ServiceMetrics>,
    /// Lock-step: ticks per wall second of the whole graph.
    pub ticks_per_s: f64,
    /// Share of a tick's wall time not spent computing in a service.
    pub ipc_share: f64,
    /// Where the services ran: "CPU 1", "not pinned", or how they moved.
    #[serde(default)]
    pub placement: String,
    /// From the plant's publish of a tick to the flying MPC's answer, µs:
    /// what is left of a real-time tick (Ts) is its margin.
    #[serde(default)]
    pub answer_latency_us: Percentiles,
    /// Missed ticks and where their time went (the first
    /// [`MAX_LATE_TICKS`]; the flight's metrics count them all).
    #[serde(default)]
    pub late_ticks: Vec<LateTick>,
    /// `None`: the flight was not recorded (`graph.record = "none"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<RecordingSummary>,
}

/// A flight's recording of every message (`recordings/<flight>.mcap`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RecordingSummary {
    pub messages: u64,
    pub bytes: u64,
    /// Messages the recorder never saw: overwritten in its buffers before
    /// it read them. Real-time mode never waits for the recorder, so it
    /// may lose some; lock-step waits. A replay refuses to verify a
    /// recording with losses.
    pub lost_messages: u64,
}

/// Late ticks kept per flight in [`FlightServices::late_ticks`].
pub const MAX_LATE_TICKS: usize = 100;

/// A tick whose answer did not reach the plant in time, and where its time
/// went, from the messages' send times.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LateTick {
    pub tick: u64,
    pub t_s: f64,
    /// The first service of the chain that never answered, else the one
    /// whose hop took longest.
    pub service: String,
    /// Each hop, ms, in the order of [`crate::graph::chain`]: from the last
    /// of a service's inputs to its answer, so trajectory and estimator from
    /// the plant's publish, the position loop from the later of their
    /// answers, the attitude MPC from the later of the position loop's and
    /// the estimator's (`None`: no answer for this tick).
    pub hops_ms: [Option<f64>; 4],
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    pub flight: String,
    pub at_s: f64,
    /// "swap" | "kill" | "freeze" | "crash" | "unresponsive" (declared
    /// dead after `graph.dead_after_s` without an answer) | "fallback" (an
    /// episode of the plant's fallback controller) | "interrupt".
    pub kind: String,
    pub from: String,
    pub to: String,
    /// Missed ticks within ±0.5 s of the event (of a fallback episode: from
    /// 0.5 s before it to 0.5 s after it).
    pub missed_ticks: u64,
    pub recovered: bool,
    pub handover_ms: Option<f64>,
    #[serde(default)]
    pub detail: String,
    /// A fallback episode: sim time of its last tick, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until_s: Option<f64>,
    /// A fallback episode: ticks the fallback flew.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ticks: Option<u64>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    pub schema: String,
    pub scenario: String,
    /// RFC 3339 UTC time the run started.
    pub started: String,
    /// "lock-step" | "real-time" | "in-process".
    pub mode: String,
    pub tracking: Vec<TrackingMetrics>,
    pub attitude: Vec<AttitudeMetrics>,
    pub services: Vec<FlightServices>,
    pub events: Vec<EventRecord>,
    /// Flights beyond the thesis's regime (disturbances, mismatch, the full
    /// plant, a start in the air), in flight order; absent when there are none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub robustness: Vec<RobustnessMetrics>,
    /// False when the run was interrupted or ended on an error.
    pub complete: bool,
    pub wall_s: f64,
}

/// How one flight came through what it met beyond the thesis
/// (docs/robustness.md).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RobustnessMetrics {
    pub flight: String,
    pub experiment: String,
    /// The trajectory or attitude test flown.
    pub reference: String,
    /// The controller the flight started with.
    pub controller: String,
    pub offset_free: bool,
    /// "boxes" or "coupled".
    pub rotor_limits: String,
    /// What the plant met for the whole flight, one phrase each.
    pub conditions: Vec<String>,
    /// One per disturbance at a set time, in time order.
    pub recoveries: Vec<TimedRecovery>,
    /// Tracking: 3-D position error from the path's start on, m; attitude
    /// tests: the norm of the roll, pitch, yaw error, rad.
    pub rmse: f64,
    pub max_err: f64,
    /// "m" or "rad".
    pub unit: String,
    /// Largest tilt from level, rad.
    pub max_tilt_rad: f64,
    /// Share of ticks with some rotor at 0 rpm or at its top speed.
    pub rotor_sat_frac: f64,
    /// The attitude controller's compute per tick, µs.
    pub solve_us: Percentiles,
    /// Diverged, left the envelope or touched the ground after take-off.
    pub failed: bool,
    pub failure: Option<String>,
}

/// A disturbance at a set time and how the flight recovered from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimedRecovery {
    /// What struck, e.g. "wind step (0, 4, 0) m/s".
    pub what: String,
    #[serde(flatten)]
    pub recovery: Recovery,
}

/// How a flight recovered from a disturbance at `t0_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recovery {
    /// When the disturbance struck, s.
    pub t0_s: f64,
    /// Largest 3-D position error from t0 on, m.
    pub peak_err_m: f64,
    /// Largest |z error| from t0 on, m.
    pub peak_err_z_m: f64,
    /// Time from t0 until the 3-D error is within the recovery band and
    /// stays there to the last row, s (the crossing interpolated between
    /// rows; 0 if it never left the band); `None`: not back by the end.
    pub back_within_s: Option<f64>,
    /// Length of the window of `mean_err_z_m`, s.
    pub window_s: f64,
    /// Mean z error over the rows in [t0, t0 + window_s), m: the offset a
    /// load leaves (positive: below the reference). `None` if no row falls
    /// in the window.
    pub mean_err_z_m: Option<f64>,
}

impl RunMetrics {
    pub fn new(scenario: &str, mode: &str) -> Self {
        Self {
            schema: METRICS_SCHEMA.to_string(),
            scenario: scenario.to_string(),
            mode: mode.to_string(),
            ..Default::default()
        }
    }
}

/// `quadmpc bench --json` (schema [`BENCH_SCHEMA`]): how fast each part is,
/// on its own. Times are medians/p99 over many samples, never single runs.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    pub schema: String,
    /// 1-minute load average of the machine before and after the bench.
    pub load_average: [f64; 2],
    pub solves: Vec<BenchSolve>,
    pub horizon_scaling: Vec<BenchScaling>,
    /// Fitted exponent k of solve time ∝ Np^k, by `controller/mode`.
    pub horizon_order: BTreeMap<String, f64>,
    pub fbl_mapping_ns: Percentiles,
    pub plant_rk4_step_ns: Percentiles,
    /// One-way hop between two processes (half a publish → event → receive
    /// round trip) on one CPU, as a flight's services run by default
    /// (`graph.one_cpu_per_flight`); `None` when not measured.
    pub ipc_hop_us: Option<Percentiles>,
    pub ipc_hop_samples: usize,
    /// The same with the two processes on two CPUs; `None` when not
    /// measured or there is one CPU.
    pub ipc_hop_two_cpus_us: Option<Percentiles>,
    /// The lock-step flight through the five processes; `None` when not flown.
    pub flight: Option<BenchFlight>,
    /// Why the process-graph rows are missing, if they are.
    pub process_graph_error: Option<String>,
    /// In-process sweeps of the 43 s circle, one per controller timed.
    #[serde(default)]
    pub sweeps: Vec<BenchSweep>,
    pub targets: Vec<BenchTarget>,
}

/// A sweep flown in this process on every CPU: how many flights a second.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchSweep {
    pub controller: String,
    /// Simulated length of each flight, s.
    pub flight_s: f64,
    pub flights: usize,
    /// Workers (CPUs) flying them.
    pub jobs: usize,
    pub wall_s: f64,
    pub flights_per_s: f64,
    pub flights_per_s_per_core: f64,
    /// 10 000 flights at this rate, s.
    pub ten_thousand_flights_s: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchSolve {
    pub controller: String,
    pub ts_s: f64,
    pub np: u32,
    pub nc: u32,
    /// "qp" (LMPC, FBL+LMPC), "rti" or "converged" (NMPC).
    pub mode: String,
    /// Closed loop with warm data (true) or a fresh controller (false).
    pub warm: bool,
    pub solve_us: Percentiles,
    pub iterations_median: f64,
    pub samples: usize,
    /// The QPs these samples solved, by the method that answered them.
    pub qp_solves: BenchQpSolves,
}

/// QP solves counted by the method that answered: the unconstrained optimum
/// (no limit active), the active-set method, clarabel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchQpSolves {
    pub unconstrained: u64,
    pub active_set: u64,
    pub interior_point: u64,
}

impl std::ops::AddAssign for BenchQpSolves {
    fn add_assign(&mut self, o: Self) {
        self.unconstrained += o.unconstrained;
        self.active_set += o.active_set;
        self.interior_point += o.interior_point;
    }
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchScaling {
    pub controller: String,
    pub mode: String,
    pub np: u32,
    pub solve_us: Percentiles,
}

/// One lock-step flight through the five service processes, flown by the
/// launcher's own flight code.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchFlight {
    /// Where the flight comes from and what was changed.
    pub source: String,
    pub flight: String,
    pub ticks: u64,
    pub sim_s: f64,
    /// The plant's clock: first tick to last, holds excluded.
    pub wall_s: f64,
    /// Spawning the processes to their cleanup.
    pub total_wall_s: f64,
    pub ticks_per_s: f64,
    pub realtime_factor: f64,
    /// Mean wall time of one tick: the round trip plant → … → plant.
    pub tick_us: f64,
    /// Mean compute on a tick's critical path (plant, the slower of
    /// trajectory and estimator, position loop, attitude controller).
    pub critical_compute_us: f64,
    /// (tick_us − critical_compute_us) / tick_us: messages, wake-ups and
    /// scheduling between the processes.
    pub ipc_share: f64,
    pub services: BTreeMap<String, BenchService>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchService {
    /// The service's own step per message, µs.
    pub compute_us: Percentiles,
    /// `VmHWM` and `VmRSS` of the process when the plant finished, KiB.
    pub peak_rss_kib: u64,
    pub rss_kib: u64,
}

/// A target (docs/performance.md, 'Targets') beside what was measured (printed, never asserted).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BenchTarget {
    pub what: String,
    /// "≤ 50 µs" and the like.
    pub target: String,
    pub measured: String,
    pub met: bool,
}

/// The stem of a flight's files (`telemetry/<stem>.csv`,
/// `recordings/<stem>.mcap`): an injective, readable encoding of the
/// name, so two flights never share a file. '/' becomes '_'; letters,
/// digits, '-', '=' and '.' stay (a '.' only where it cannot start a stem or
/// make ".."); every other byte, '_' and '~' included, is `~XX` (hex). The
/// stem is one path component, safe in a URL segment as it is:
/// `tracking/circle/lmpc/sigma=0.02` → `tracking_circle_lmpc_sigma=0.02`.
pub fn flight_stem(flight: &str) -> String {
    let mut stem = String::with_capacity(flight.len());
    let mut prev = None;
    for b in flight.bytes() {
        match b {
            b'/' => stem.push('_'),
            b'.' if prev.is_some_and(|p| p != b'.' && p != b'/') => stem.push('.'),
            b if b.is_ascii_alphanumeric() || b == b'-' || b == b'=' => stem.push(b as char),
            b => stem.push_str(&format!("~{b:02X}")),
        }
        prev = Some(b);
    }
    stem
}

/// The flight's telemetry CSV, relative to the run directory.
pub fn telemetry_file(flight: &str) -> String {
    format!("telemetry/{}.csv", flight_stem(flight))
}

/// The flight's recording of every message (MCAP), relative to the run
/// directory; the same stem as its telemetry.
pub fn recording_file(flight: &str) -> String {
    format!("recordings/{}.mcap", flight_stem(flight))
}

/// File of a flight's resolved plan ([`crate::scenario::FlightPlan`], JSON),
/// relative to the run directory: the launcher writes it, the flight's
/// services read it.
pub fn plan_file(index: usize) -> String {
    format!("plans/{index:04}.json")
}

/// The flight name a telemetry stem encodes (the inverse of
/// [`telemetry_file`]); `None` for a string that is no such stem.
pub fn flight_of_telemetry_stem(stem: &str) -> Option<String> {
    let mut bytes = Vec::with_capacity(stem.len());
    let mut rest = stem.as_bytes();
    while let Some((&b, tail)) = rest.split_first() {
        match b {
            b'_' => bytes.push(b'/'),
            b'~' => {
                let hex = std::str::from_utf8(tail.get(..2)?).ok()?;
                bytes.push(u8::from_str_radix(hex, 16).ok()?);
                rest = &tail[2..];
                continue;
            }
            b => bytes.push(b),
        }
        rest = tail;
    }
    String::from_utf8(bytes).ok()
}

/// `t` as an RFC 3339 UTC timestamp with second resolution
/// (`2026-12-01T09:30:00Z`), for [`RunMetrics::started`].
pub fn rfc3339_utc(t: std::time::SystemTime) -> String {
    let secs = t
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::time::{Duration, UNIX_EPOCH};

    #[test]
    fn a_usual_flight_name_keeps_a_readable_file_name() {
        assert_eq!(
            telemetry_file("tracking/circle/lmpc/sigma=0.02/ff"),
            "telemetry/tracking_circle_lmpc_sigma=0.02_ff.csv"
        );
        assert_eq!(
            telemetry_file("attitude-thesis/step/fbl-lmpc"),
            "telemetry/attitude-thesis_step_fbl-lmpc.csv"
        );
    }

    #[test]
    fn names_that_differ_in_slash_or_underscore_get_their_own_files() {
        assert_ne!(
            telemetry_file("x/circle_fast/lmpc"),
            telemetry_file("x_circle/fast/lmpc")
        );
    }

    #[test]
    fn a_telemetry_file_name_is_one_plain_path_component() {
        for name in [
            "../../etc/passwd",
            ".hidden/x/lmpc",
            "a\0b/c",
            "a..b/c/d",
            "~/x",
        ] {
            let file = telemetry_file(name);
            let stem = file
                .strip_prefix("telemetry/")
                .and_then(|f| f.strip_suffix(".csv"))
                .unwrap();
            assert!(
                !stem.contains('/') && !stem.contains("..") && !stem.starts_with('.'),
                "{name:?} -> {file}"
            );
            assert!(
                stem.bytes().all(|b| b.is_ascii_graphic()),
                "{name:?} -> {file}"
            );
        }
    }

    proptest! {
        #[test]
        fn distinct_flight_names_give_distinct_telemetry_files(
            // A small alphabet of the characters that need care, so that
            // near-collisions ('_' against '/', escapes against literals) are common.
            a in r"[a_/]{1,4}|[a_/.~=\x00\u{e9}]{0,8}",
            b in r"[a_/]{1,4}|[a_/.~=\x00\u{e9}]{0,8}",
        ) {
            prop_assume!(a != b);
            prop_assert_ne!(telemetry_file(&a), telemetry_file(&b));
        }


        #[test]
        fn a_telemetry_file_decodes_back_to_its_flight_name(name in any::<String>()) {
            let file = telemetry_file(&name);
            let stem = file.strip_prefix("telemetry/").unwrap().strip_suffix(".csv").unwrap();
            prop_assert_eq!(flight_of_telemetry_stem(stem), Some(name));
        }
    }

    #[test]
    fn rfc3339_of_known_instants() {
        assert_eq!(rfc3339_utc(UNIX_EPOCH), "1970-01-01T00:00:00Z");
        // 2000-02-29 (leap day of a century leap year) 12:34:56 UTC.
        let t = UNIX_EPOCH + Duration::from_secs(951_827_696);
        assert_eq!(rfc3339_utc(t), "2000-02-29T12:34:56Z");
        let t = UNIX_EPOCH + Duration::from_secs(1_798_761_599);
        assert_eq!(rfc3339_utc(t), "2026-12-31T23:59:59Z");
    }
}
