//! The fixed-layout messages of the control loop.
//!
//! Every message is plain data (`#[repr(C)]`, `Copy`, no pointers) so it can
//! live in iceoryx2 shared memory, and carries an explicit type name because
//! iceoryx2 matches services across processes by name, size and alignment.
//! Each begins with a [`Stamp`]: the control tick it belongs to, its sim time,
//! and how long the publishing service computed to produce it.
//!
//! Vectors are `[f64; 3]` in the world frame (z up) unless the field says
//! body frame; angles are `[roll, pitch, yaw]` in rad.

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

/// Common header of every loop message.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("quadmpc::Stamp"))]
pub struct Stamp {
    /// Control tick this message answers (tick k is at `k * ts`).
    pub tick: u64,
    /// Simulated time of the tick, s.
    pub sim_time_s: f64,
    /// Wall-clock compute time of the publisher for this message, ns.
    pub compute_ns: u64,
    /// Process id of the publisher.
    pub pid: u32,
    pub _reserved: u32,
}

/// This process's id, read once: `std::process::id()` is a system call
/// each time, and the services stamp several messages a tick.
pub fn process_id() -> u32 {
    static PID: std::sync::OnceLock<u32> = std::sync::OnceLock::new();
    *PID.get_or_init(std::process::id)
}

impl Stamp {
    pub fn new(tick: u64, sim_time_s: f64) -> Self {
        Self {
            tick,
            sim_time_s,
            compute_ns: 0,
            pid: process_id(),
            _reserved: 0,
        }
    }
}

/// Tick of the plant: the clock of a lock-step flight.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("quadmpc::Tick"))]
pub struct Tick {
    pub stamp: Stamp,
    /// Set on the last tick of a flight: services finish and exit after it.
    pub last: u32,
    pub _reserved: u32,
}

/// What the position loop should follow at a tick, from the trajectory generator.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("quadmpc::Setpoint"))]
pub struct Setpoint {
    pub stamp: Stamp,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub acceleration: [f64; 3],
    pub yaw: f64,
    /// Attitude-only experiments: the attitude reference `[roll, pitch, yaw]`
    /// the position loop passes straight through. Ignored when `attitude_only == 0`.
    pub attitude: [f64; 3],
    pub attitude_only: u32,
    pub _reserved: u32,
}

/// Output of the position loop: collective thrust and attitude references.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::AttitudeCommand")
)]
pub struct AttitudeCommand {
    pub stamp: Stamp,
    /// Collective thrust U1, N.
    pub thrust: f64,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

/// Solve outcome an attitude controller reports with each command.
#[repr(u32)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum SolveStatus {
    #[default]
    Solved = 0,
    /// Iteration cap reached; the best iterate was used.
    MaxIterations = 1,
    /// The solver failed; the shifted previous plan was used.
    FellBack = 2,
}

/// U1..U4 from an attitude controller, tagged with the controller instance and
/// the tick it answers. The plant applies only the active instance's command.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::ActuatorCommand")
)]
pub struct ActuatorCommand {
    pub stamp: Stamp,
    /// Instance id of the controller process (0 = fallback inside the plant).
    pub controller_id: u32,
    /// [`crate::ControllerKind`] as `u32` (order of declaration).
    pub controller_kind: u32,
    /// `[U1 thrust N, U2 roll torque N·m, U3 pitch torque N·m, U4 yaw torque N·m]`.
    pub u: [f64; 4],
    /// [`SolveStatus`] as `u32`.
    pub status: u32,
    /// Solver iterations (SQP iterations for NMPC, interior-point iterations for QPs).
    pub iterations: u32,
}

/// Full kinematic state of the vehicle.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::VehicleState")
)]
pub struct VehicleState {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    /// `[roll, pitch, yaw]`, rad.
    pub attitude: [f64; 3],
    /// Euler-angle rates `[roll_rate, pitch_rate, yaw_rate]`, rad/s.
    pub euler_rates: [f64; 3],
    /// Body rates `[p, q, r]`, rad/s (body frame).
    pub body_rates: [f64; 3],
    /// Rotor speeds, rpm.
    pub rotor_rpm: [f64; 4],
}

/// The attitude over the plant's fine steps of one tick's interval (the
/// step samples after each step, the tick's own state last): what the
/// controller's samples miss between ticks (a peak, an excursion), for
/// step metrics that do not depend on the sample time.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::AttitudeTrace")
)]
pub struct AttitudeTrace {
    /// `[roll, pitch, yaw]` smallest over the interval, rad.
    pub min: [f64; 3],
    /// `[roll, pitch, yaw]` largest over the interval, rad.
    pub max: [f64; 3],
    /// `[roll, pitch, yaw]` mean over the interval, rad.
    pub mean: [f64; 3],
    /// `[roll, pitch, yaw]` mean of the square over the interval, rad².
    pub mean_sq: [f64; 3],
    /// Fine steps sampled (0: no interval behind this state).
    pub samples: u64,
    /// The fine step, s.
    pub step_s: f64,
}

impl AttitudeTrace {
    /// Adds the attitude after one fine step of `h`.
    pub fn sample(&mut self, attitude: [f64; 3], h: f64) {
        if self.samples == 0 {
            (self.min, self.max, self.step_s) = (attitude, attitude, h);
        }
        self.samples += 1;
        let n = self.samples as f64;
        for (i, a) in attitude.into_iter().enumerate() {
            self.min[i] = self.min[i].min(a);
            self.max[i] = self.max[i].max(a);
            self.mean[i] += (a - self.mean[i]) / n;
            self.mean_sq[i] += (a * a - self.mean_sq[i]) / n;
        }
    }
}

/// Ground truth from the plant at a tick, for recording and the dashboard.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("quadmpc::TrueState"))]
pub struct TrueState {
    pub stamp: Stamp,
    pub state: VehicleState,
    /// The command actually applied over the interval that ended at this tick
    /// (after mixer saturation), `[U1..U4]`.
    pub applied: [f64; 4],
    /// Instance id whose command was applied (0 = fallback).
    pub active_controller: u32,
    /// 1 when the fallback controller flew this interval.
    pub fallback: u32,
    /// Ticks so far whose active command missed its deadline.
    pub missed_ticks: u64,
    /// The attitude over the interval that ended at this tick.
    pub attitude_trace: AttitudeTrace,
}

/// Noisy measurements from the plant's sensors.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::SensorReading")
)]
pub struct SensorReading {
    pub stamp: Stamp,
    pub attitude: [f64; 3],
    /// Body rates `[p, q, r]`, rad/s.
    pub body_rates: [f64; 3],
    pub position: [f64; 3],
    /// The command applied over the last interval, `[U1..U4]` (known on board).
    pub applied: [f64; 4],
}

/// The estimator's state estimate, what the controllers act on.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::StateEstimate")
)]
pub struct StateEstimate {
    pub stamp: Stamp,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub attitude: [f64; 3],
    pub euler_rates: [f64; 3],
    /// Estimated input disturbance on the attitude, as Euler-angle
    /// accelerations `[roll, pitch, yaw]`, rad/s² (0 when the estimator has
    /// no disturbance state): what offset-free MPC predictions add.
    pub angular_accel_disturbance: [f64; 3],
    /// Estimated disturbance acceleration on the translation, world frame,
    /// m/s² (wind, pushes, payload, model error; 0 when not estimated):
    /// what an offset-free position loop subtracts from its demand.
    pub accel_disturbance: [f64; 3],
    /// Echo of [`SensorReading::applied`] so controllers can start bumpless.
    pub applied: [f64; 4],
}

/// The estimator's online estimate of the vehicle's uncertain parameters
/// (recursive least squares; quadmpc_estimator::parameters), what the
/// adaptive controller linearises with and its position loop's thrust uses.
/// Before any informative sample, and for a parameter never excited, the
/// nominal value.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::ParameterEstimate")
)]
pub struct ParameterEstimate {
    pub stamp: Stamp,
    pub mass_kg: f64,
    /// `[Ixx, Iyy, Izz]`, kg·m².
    pub inertia_kg_m2: [f64; 3],
    /// Standard deviations of the estimates relative to the values,
    /// `[mass, Ixx, Iyy, Izz]` (from the least-squares covariance).
    pub relative_sigma: [f64; 4],
    /// Samples so far that updated `[mass, Ixx, Iyy, Izz]` (the others
    /// carried too little excitation).
    pub updates: [u32; 4],
}

/// Services of the graph, as carried in [`ServiceStatus`].
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ServiceKind {
    Trajectory = 0,
    PositionPid = 1,
    AttitudeMpc = 2,
    Plant = 3,
    Estimator = 4,
}

impl ServiceKind {
    pub const ALL: [ServiceKind; 5] = [
        Self::Trajectory,
        Self::PositionPid,
        Self::AttitudeMpc,
        Self::Plant,
        Self::Estimator,
    ];

    /// Binary name and the name used in `metrics.json`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trajectory => "trajectory",
            Self::PositionPid => "position-pid",
            Self::AttitudeMpc => "attitude-mpc",
            Self::Plant => "plant",
            Self::Estimator => "estimator",
        }
    }

    pub fn from_u32(v: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| *k as u32 == v)
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Life-cycle state a service reports.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServiceState {
    /// All ports are open; the service waits for [`LoopControl::Go`].
    Ready = 0,
    /// Finished the flight normally.
    Done = 1,
    /// Stopped with an error; `detail` names the tick.
    Failed = 2,
    /// A received message was rejected (non-finite, out of order, wrong id).
    Rejected = 3,
    /// The plant detected a state outside the flight envelope.
    Diverged = 4,
    /// Lock-step: the plant holds the clock before publishing `tick` (after
    /// [`LoopControl::Hold`]) until the next [`LoopControl::Go`].
    Held = 5,
    /// Samples lost to a full inbox (overwritten unread); `detail` carries
    /// the running count of this process.
    Overflowed = 6,
}

impl ServiceState {
    pub const ALL: [ServiceState; 7] = [
        Self::Ready,
        Self::Done,
        Self::Failed,
        Self::Rejected,
        Self::Diverged,
        Self::Held,
        Self::Overflowed,
    ];

    pub fn from_u32(v: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| *s as u32 == v)
    }
}

/// Transport header of every sample (iceoryx2's user header): the
/// publisher's running count of samples it sent on the topic, and when it
/// sent this one. A subscriber whose buffer overflowed sees a gap in the
/// count, so a sample overwritten unread is counted as lost instead of
/// vanishing; the send times say which hop of a late tick was late.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::SampleHeader")
)]
pub struct SampleHeader {
    pub seq: u64,
    /// `CLOCK_MONOTONIC` at the send, ns: one clock for every process of
    /// the machine.
    pub sent_ns: u64,
}

/// Status reports from services to the launcher.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::ServiceStatus")
)]
pub struct ServiceStatus {
    pub service: u32,
    pub state: u32,
    pub pid: u32,
    /// Controller instance id for `attitude-mpc`, else 0.
    pub controller_id: u32,
    pub tick: u64,
    /// `Rejected` / `Overflowed`: rejected / lost samples so far by this
    /// process; `Done` from the plant:
    /// wall-clock ns from its first to its last tick, holds not counted.
    /// The words of a failure or divergence go to the service's stderr (the
    /// launcher keeps a log).
    pub detail: u64,
}

/// Commands from the launcher to the whole graph (topic with history 1).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopControl {
    /// Start ticking (the plant) / start answering (everyone else).
    Go = 1,
    /// Finish now: the plant publishes its last tick, every service exits.
    Stop = 2,
    /// Lock-step: the plant holds the clock before it publishes tick
    /// `at_tick` (or its next tick, if that is later) and reports
    /// `ServiceState::Held`; `Go` resumes. The launcher applies scenario
    /// events there, so they happen at the same tick on any machine.
    Hold = 3,
}

impl LoopControl {
    pub fn from_u32(v: u32) -> Option<Self> {
        [Self::Go, Self::Stop, Self::Hold]
            .into_iter()
            .find(|c| *c as u32 == v)
    }
}

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::ControlMessage")
)]
pub struct ControlMessage {
    /// Increasing per message, so a late subscriber can tell old from new.
    pub seq: u64,
    /// [`LoopControl`] as `u32`.
    pub command: u32,
    pub _reserved: u32,
    /// `Hold`: the tick to hold before.
    pub at_tick: u64,
}

/// Asks the plant to hand control to another controller instance once that
/// instance has answered on time for `on_time_ticks` consecutive ticks.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("quadmpc::Handover"))]
pub struct Handover {
    pub seq: u64,
    /// Instance id to hand control to (never 0).
    pub to_controller: u32,
    pub on_time_ticks: u32,
}

/// How far the launcher's recorder has got: it has drained every message
/// of every tick up to `tick` from its buffers. A lock-step plant keeps
/// its clock within a window of it (`services::RECORDER_WINDOW`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::RecorderProgress")
)]
pub struct RecorderProgress {
    pub tick: u64,
}

/// Asks the launcher of a live flight to swap its MPC (from `quadmpc serve`'s
/// `/api/swap`); the launcher treats it like a scenario `swap` event at the
/// current sim time, or refuses it, and answers with a [`SwapReply`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("quadmpc::SwapRequest")
)]
pub struct SwapRequest {
    /// Increasing per request of one requester.
    pub seq: u64,
    /// [`crate::ControllerKind`] as `u32` (order of declaration); one of the MPCs.
    pub controller_kind: u32,
    /// Process id of the requester: whose `seq` a reply answers.
    pub requester: u32,
}

/// The launcher's answer to a [`SwapRequest`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name("quadmpc::SwapReply"))]
pub struct SwapReply {
    /// The request's `seq` and `requester`.
    pub seq: u64,
    pub requester: u32,
    /// [`SwapVerdict`] as `u32`.
    pub verdict: u32,
}

/// What the launcher did with a swap request.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SwapVerdict {
    /// The new MPC is starting; it takes over after its handover.
    Accepted = 0,
    /// That controller flies already (or is being swapped to).
    AlreadyFlying = 1,
    /// Another swap (or the return from the fallback) is under way: one at a time.
    InProgress = 2,
    /// The flight is not in the air.
    NotFlying = 3,
    /// That controller runs at another sample time than the flight.
    OtherSampleTime = 4,
    /// Not one of the MPCs.
    NotAnMpc = 5,
}

impl SwapVerdict {
    pub const ALL: [SwapVerdict; 6] = [
        Self::Accepted,
        Self::AlreadyFlying,
        Self::InProgress,
        Self::NotFlying,
        Self::OtherSampleTime,
        Self::NotAnMpc,
    ];

    pub fn from_u32(v: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| *s as u32 == v)
    }

    /// In words, for the requester.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Accepted => {
                "accepted: the new controller starts and takes over after its handover"
            }
            Self::AlreadyFlying => {
                "refused: that controller flies already (or is being swapped to)"
            }
            Self::InProgress => {
                "refused: another swap is under way; try again once it has taken over"
            }
            Self::NotFlying => "refused: the flight is not in the air",
            Self::OtherSampleTime => {
                "refused: that controller runs at another sample time than this flight"
            }
            Self::NotAnMpc => {
                "refused: not one of the MPCs (lmpc, fbl-lmpc, nmpc, adaptive-fbl-lmpc)"
            }
        }
    }
}

/// Anything that can be checked for finite numbers before it is used.
pub trait Finite {
    /// `None` if every number is finite, else the name of the first bad field.
    fn first_non_finite(&self) -> Option<&'static str>;
}

fn bad(name: &'static str, values: &[f64]) -> Option<&'static str> {
    values.iter().any(|v| !v.is_finite()).then_some(name)
}

impl Finite for Stamp {
    fn first_non_finite(&self) -> Option<&'static str> {
        bad("sim_time_s", &[self.sim_time_s])
    }
}

impl Finite for Setpoint {
    fn first_non_finite(&self) -> Option<&'static str> {
        self.stamp
            .first_non_finite()
            .or_else(|| bad("position", &self.position))
            .or_else(|| bad("velocity", &self.velocity))
            .or_else(|| bad("acceleration", &self.acceleration))
            .or_else(|| bad("yaw", &[self.yaw]))
            .or_else(|| bad("attitude", &self.attitude))
    }
}

impl Finite for AttitudeCommand {
    fn first_non_finite(&self) -> Option<&'static str> {
        self.stamp
            .first_non_finite()
            .or_else(|| bad("thrust", &[self.thrust]))
            .or_else(|| bad("roll", &[self.roll]))
            .or_else(|| bad("pitch", &[self.pitch]))
            .or_else(|| bad("yaw", &[self.yaw]))
    }
}

impl Finite for ActuatorCommand {
    fn first_non_finite(&self) -> Option<&'static str> {
        self.stamp.first_non_finite().or_else(|| bad("u", &self.u))
    }
}

impl Finite for SensorReading {
    fn first_non_finite(&self) -> Option<&'static str> {
        self.stamp
            .first_non_finite()
            .or_else(|| bad("attitude", &self.attitude))
            .or_else(|| bad("body_rates", &self.body_rates))
            .or_else(|| bad("position", &self.position))
            .or_else(|| bad("applied", &self.applied))
    }
}

impl Finite for Tick {
    fn first_non_finite(&self) -> Option<&'static str> {
        self.stamp.first_non_finite()
    }
}

impl Finite for VehicleState {
    fn first_non_finite(&self) -> Option<&'static str> {
        bad("position", &self.position)
            .or_else(|| bad("velocity", &self.velocity))
            .or_else(|| bad("attitude", &self.attitude))
            .or_else(|| bad("euler_rates", &self.euler_rates))
            .or_else(|| bad("body_rates", &self.body_rates))
            .or_else(|| bad("rotor_rpm", &self.rotor_rpm))
    }
}

impl Finite for AttitudeTrace {
    fn first_non_finite(&self) -> Option<&'static str> {
        bad("attitude_trace.min", &self.min)
            .or_else(|| bad("attitude_trace.max", &self.max))
            .or_else(|| bad("attitude_trace.mean", &self.mean))
            .or_else(|| bad("attitude_trace.mean_sq", &self.mean_sq))
            .or_else(|| bad("attitude_trace.step_s", &[self.step_s]))
    }
}

impl Finite for TrueState {
    fn first_non_finite(&self) -> Option<&'static str> {
        self.stamp
            .first_non_finite()
            .or_else(|| self.state.first_non_finite())
            .or_else(|| bad("applied", &self.applied))
            .or_else(|| self.attitude_trace.first_non_finite())
    }
}

impl Finite for StateEstimate {
    fn first_non_finite(&self) -> Option<&'static str> {
        self.stamp
            .first_non_finite()
            .or_else(|| bad("position", &self.position))
            .or_else(|| bad("velocity", &self.velocity))
            .or_else(|| bad("attitude", &self.attitude))
            .or_else(|| bad("euler_rates", &self.euler_rates))
            .or_else(|| bad("angular_accel_disturbance", &self.angular_accel_disturbance))
            .or_else(|| bad("accel_disturbance", &self.accel_disturbance))
            .or_else(|| bad("applied", &self.applied))
    }
}

impl Finite for ParameterEstimate {
    fn first_non_finite(&self) -> Option<&'static str> {
        self.stamp
            .first_non_finite()
            .or_else(|| bad("mass_kg", &[self.mass_kg]))
            .or_else(|| bad("inertia_kg_m2", &self.inertia_kg_m2))
            .or_else(|| bad("relative_sigma", &self.relative_sigma))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_check_names_the_bad_field() {
        let mut cmd = ActuatorCommand::default();
        assert_eq!(cmd.first_non_finite(), None);
        cmd.u[2] = f64::NAN;
        assert_eq!(cmd.first_non_finite(), Some("u"));
        let mut est = StateEstimate::default();
        est.velocity[1] = f64::INFINITY;
        assert_eq!(est.first_non_finite(), Some("velocity"));
        let mut p = ParameterEstimate::default();
        assert_eq!(p.first_non_finite(), None);
        p.inertia_kg_m2[2] = f64::NAN;
        assert_eq!(p.first_non_finite(), Some("inertia_kg_m2"));
    }

    #[test]
    fn service_kinds_round_trip() {
        for k in ServiceKind::ALL {
            assert_eq!(ServiceKind::from_u32(k as u32), Some(k));
            assert_eq!(ServiceKind::from_name(k.name()), Some(k));
        }
    }
}
