//! One flight through the process graph.
//!
//! Start the five services in a fresh namespace, wait until each reports
//! Ready, hand control to the first MPC and send Go; then record, apply the
//! scenario's timed events by sim time, supervise the children (an exit is
//! noticed on the next supervision pass, every 10 ms), and when the plant
//! is done send Stop, stop the children and remove the namespace.
//!
//! Which MPC instance should fly (`want`) is the launcher's decision; the
//! plant applies it only after a Handover, once the instance has answered on
//! time for `graph.handover_on_time_ticks` ticks. The same path serves a
//! swap (new instance in shadow mode), the restart of a killed MPC, and the
//! return from the fallback after any other service was restarted.
//!
//! The parts, each with the state it owns:
//! - `life`: `fly`, the stages from start to stop, and the pass that runs
//!   the others;
//! - `supervise`: what the processes report, and their exits (crash,
//!   restart, the end of the flight);
//! - `watch`: a silent service, a stuck graph, the progress bar, the load
//!   on a pinned CPU;
//! - `swaps`: which MPC flies, live requests, the queued swap, handover;
//! - `events`: the scenario's timed events, and the lock-step clock held
//!   for them;
//! - `logbook`: the flight's event records and what went wrong;
//! - `outcome`: what the flight hands the run — services' metrics,
//!   throughput, checkpoints, `live.json`.

mod events;
mod life;
mod logbook;
mod outcome;
mod supervise;
mod swaps;
mod watch;

pub use life::fly;
pub use outcome::{FlightOutcome, throughput};

use crate::graph::{Binaries, Graph};
use crate::recorder::Recorder;
use anyhow::Result;
use events::Schedule;
use iceoryx2::prelude::Node;
use indicatif::ProgressBar;
use life::Stage;
use logbook::Logbook;
use outcome::Tally;
use quadmpc_services::topic::{Ipc, Outbox, monotonic_ns};
use shared_types::scenario::{FlightPlan, LoopMode};
use shared_types::services::CONTROL;
use shared_types::{ControlMessage, LoopControl};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use supervise::Supervision;
use swaps::Swaps;
use watch::Watch;

/// Longest a service may take from spawn to Ready.
const READY_TIMEOUT: Duration = Duration::from_secs(30);
/// How often a flight in the air hands the run what it has so far.
pub const CHECKPOINT_PERIOD: Duration = Duration::from_secs(1);

pub struct FlightContext<'a> {
    pub plan: &'a FlightPlan,
    pub run_dir: &'a Path,
    pub namespace: &'a str,
    pub bins: &'a Binaries,
    pub progress: &'a ProgressBar,
    /// `mode` and `started` of the run, for `live.json`.
    pub mode: &'a str,
    pub started: &'a str,
    /// Set when the run ends early (another flight failed or was
    /// interrupted): this flight stops as if interrupted.
    pub cancel: &'a AtomicBool,
    /// The CPU its services are pinned to (`graph.one_cpu_per_flight`).
    pub cpu: Option<usize>,
    /// Takes what the flight has so far: at its start, then every
    /// [`CHECKPOINT_PERIOD`] (the run keeps metrics.json current with it).
    pub checkpoint: &'a dyn Fn(&FlightOutcome),
}

struct Flight<'a> {
    ctx: &'a FlightContext<'a>,
    // Dropped in this order: the ports, then the node, then the graph
    // (which removes the namespace).
    recorder: Recorder,
    control: Control,
    swaps: Swaps,
    _node: Node<Ipc>,
    graph: Graph,
    stage: Stage,
    schedule: Schedule,
    supervision: Supervision,
    watch: Watch,
    logbook: Logbook,
    tally: Tally,
}

impl Flight<'_> {
    /// The controller instance the plant applies, as of the newest tick.
    fn active(&self) -> Option<u32> {
        self.recorder.latest.map(|t| t.active_controller)
    }

    fn tick(&self) -> u64 {
        self.recorder.latest.map_or(0, |t| t.stamp.tick)
    }

    fn sim_time(&self) -> f64 {
        self.recorder.latest.map_or(0.0, |t| t.stamp.sim_time_s)
    }

    fn lock_step(&self) -> bool {
        self.ctx.plan.graph.mode == LoopMode::LockStep
    }
}

/// The plant's clock, from the launcher: Go, Hold (before a tick), Stop.
struct Control {
    port: Outbox<ControlMessage>,
    seq: u64,
}

impl Control {
    fn open(node: &Node<Ipc>) -> Result<Self> {
        Ok(Self {
            port: Outbox::open(node, &CONTROL)?,
            seq: 0,
        })
    }

    fn send(&mut self, command: LoopControl, at_tick: u64) -> Result<ControlMessage> {
        self.seq += 1;
        let message = ControlMessage {
            seq: self.seq,
            command: command as u32,
            _reserved: 0,
            at_tick,
        };
        self.port.send(message)?;
        Ok(message)
    }
}

impl Flight<'_> {
    /// Sends the graph a command (`at_tick`: of a Hold), and records it.
    fn command(&mut self, command: LoopControl, at_tick: u64) -> Result<()> {
        let message = self.control.send(command, at_tick)?;
        self.recorder.record_untimed(&message, monotonic_ns())
    }

    /// Asks the plant to hand over to the wanted MPC ([`Swaps::send_handover`]),
    /// and records it.
    fn send_handover(&mut self, on_time_ticks: u32) -> Result<()> {
        let handover = self.swaps.send_handover(on_time_ticks)?;
        self.recorder.record_untimed(&handover, monotonic_ns())
    }
}
