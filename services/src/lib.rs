//! The five services of the loop, each a thin iceoryx2 shell over one
//! library step, and the plumbing they share (written once, here):
//!
//! - [`namespace`]: the iceoryx2 `Config` of a flight's namespace, node
//!   creation, removal of what a namespace left in shared memory;
//! - [`topic`]: a topic = publish/subscribe + event service of the same name,
//!   opened with the settings of `shared_types::services`;
//! - [`event_loop`]: blocking in a WaitSet on inputs and deadlines, with
//!   termination handling;
//! - [`checks`]: what every service checks before using a message;
//! - [`context`]: latest-value inputs, read without waking;
//! - [`authority`]: which controller instance the plant applies;
//! - [`hop`]: one IPC hop between two processes, timed (`quadmpc bench`);
//! - [`cpu`]: where processes run (a flight's services on one CPU);
//! - [`Service`]: start-up of a service process (arguments, flight plan,
//!   node, status reports, optional real-time priority).

pub mod authority;
pub mod checks;
pub mod context;
pub mod cpu;
pub mod event_loop;
pub mod hop;
pub mod namespace;
pub mod plant;
pub mod topic;

use anyhow::{Context, Result};
use iceoryx2::prelude::*;
use shared_types::graph::{self, Wake};
use shared_types::scenario::FlightPlan;
use shared_types::services::{CONTROL, LOOP_BUFFER, STATUS, Topic};
use shared_types::{ControlMessage, LoopControl, ServiceKind, ServiceState, ServiceStatus};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use topic::{Inbox, Ipc, Outbox};

/// Arguments every service binary takes.
#[derive(Debug, Clone, clap::Args)]
pub struct GraphArgs {
    /// iceoryx2 namespace of the flight (the launcher makes a fresh one per flight).
    #[arg(long)]
    pub namespace: String,
    /// The flight's resolved plan, written by the launcher into the run
    /// directory (`plans/NNNN.json`).
    #[arg(long)]
    pub plan: PathBuf,
}

/// `main` of a service whose command line is [`GraphArgs`] only: parses it
/// (`--help` names the service and says what it is, `about`), runs `run`
/// and turns its result into the exit status ([`exit`]).
pub fn serve(
    kind: ServiceKind,
    about: &'static str,
    run: impl FnOnce(&GraphArgs) -> Result<()>,
) -> ExitCode {
    use clap::{Args, FromArgMatches};
    // `about` after the arguments: their doc comment would replace it.
    let matches = GraphArgs::augment_args(clap::Command::new(kind.name()))
        .about(about)
        .version(env!("CARGO_PKG_VERSION"))
        .get_matches();
    let args = GraphArgs::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    exit(kind, run(&args))
}

/// Reads a flight plan the launcher wrote.
pub fn load_plan(path: &std::path::Path) -> Result<FlightPlan> {
    let src = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read flight plan {}", path.display()))?;
    serde_json::from_str(&src).with_context(|| format!("{} is not a flight plan", path.display()))
}

/// A running service: its flight, its iceoryx2 node and its status reports.
pub struct Service {
    pub kind: ServiceKind,
    pub plan: FlightPlan,
    pub node: Node<Ipc>,
    status: Outbox<ServiceStatus>,
    controller_id: u32,
    rejected: u64,
    lost: u64,
}

impl Service {
    /// Loads the flight plan, creates the node and, if the plan asks for it,
    /// requests real-time priority.
    pub fn start(kind: ServiceKind, args: &GraphArgs, controller_id: u32) -> Result<Self> {
        let plan = load_plan(&args.plan)?;
        let node_name = match controller_id {
            0 => kind.name().to_string(),
            id => format!("{}-{id}", kind.name()),
        };
        let node = namespace::node(&args.namespace, &node_name)?;
        let status = Outbox::open(&node, &STATUS)?;
        if plan.graph.realtime_priority
            && let Err(e) = request_realtime_priority()
        {
            eprintln!(
                "{}: warning: running without real-time priority: {e}",
                kind.name()
            );
        }
        Ok(Self {
            kind,
            plan,
            node,
            status,
            controller_id,
            rejected: 0,
            lost: 0,
        })
    }

    /// A subscriber to `topic`, which the graph table must list among this
    /// service's inputs: a shell cannot wire what the table does not say.
    pub fn inbox<T: topic::Message>(&self, topic: &Topic) -> Result<Inbox<T>> {
        self.declared(topic, |n| n.reads, "read")?;
        Inbox::open(&self.node, topic, LOOP_BUFFER)
    }

    /// The latest value of `topic`, which the graph table must list among
    /// this service's context inputs: read without waking the service.
    pub fn context<T>(&self, topic: &Topic) -> Result<context::Latest<T>>
    where
        T: topic::Message + shared_types::Finite + checks::Ticked,
    {
        self.declared(topic, |n| n.context, "read the latest of")?;
        context::Latest::open(&self.node, topic)
    }

    /// A publisher on `topic`, which the graph table must list among this
    /// service's outputs.
    pub fn outbox<T: topic::Message>(&self, topic: &Topic) -> Result<Outbox<T>> {
        self.declared(topic, |n| n.writes, "write")?;
        Outbox::open(&self.node, topic)
    }

    fn declared(
        &self,
        topic: &Topic,
        side: fn(&graph::Node) -> &[Topic],
        verb: &str,
    ) -> Result<()> {
        if side(graph::node(self.kind)).contains(topic) {
            return Ok(());
        }
        anyhow::bail!(
            "{} does not {verb} {} in the graph table (shared_types::graph::LOOP)",
            self.kind.name(),
            topic.name
        )
    }

    /// The launcher's control topic (history 1: a late starter sees the last command).
    pub fn control(&self) -> Result<Inbox<ControlMessage>> {
        Inbox::open(&self.node, &CONTROL, LOOP_BUFFER)
    }

    pub fn report(&self, state: ServiceState, tick: u64, detail: u64) -> Result<()> {
        self.status.send(ServiceStatus {
            service: self.kind as u32,
            state: state as u32,
            pid: shared_types::messages::process_id(),
            controller_id: self.controller_id,
            tick,
            detail,
        })
    }

    /// Counts, logs and reports a rejected message; `detail` carries the
    /// running count of rejections.
    pub fn reject(&mut self, why: &checks::Rejection) -> Result<()> {
        self.rejected += 1;
        eprintln!("{}: rejected: {why}", self.kind.name());
        self.report(ServiceState::Rejected, why.tick(), self.rejected)
    }

    /// Reports samples lost to full inboxes when `lost`, the inboxes'
    /// total so far ([`topic::Subscription::lost`]), has grown.
    pub fn count_lost(&mut self, lost: u64, tick: u64) -> Result<()> {
        if lost <= self.lost {
            return Ok(());
        }
        eprintln!(
            "{}: {} sample(s) lost to a full inbox by tick {tick}",
            self.kind.name(),
            lost - self.lost
        );
        self.lost = lost;
        self.report(ServiceState::Overflowed, tick, lost)
    }
}

impl Service {
    /// The loop of a service that answers each tick once both of its inputs
    /// for that tick have come (position loop: setpoint + estimate; attitude
    /// MPC: attitude command + estimate). Every message is checked first; a
    /// bad one is counted and rejected, never answered. Blocks on the inputs'
    /// events (as the graph table's [`Wake`] says; an unwatched input is
    /// still read at least every [`event_loop::UNWATCHED_READ_PERIOD`])
    /// until the launcher says stop, then reports Done with the last tick
    /// answered.
    pub fn answer_pairs<A, B>(
        &mut self,
        first: &Inbox<A>,
        second: &Inbox<B>,
        mut answer: impl FnMut(&mut Self, A, B) -> Result<()>,
    ) -> Result<()>
    where
        A: topic::Message + shared_types::Finite + checks::Ticked,
        B: topic::Message + shared_types::Finite + checks::Ticked,
    {
        let wake = graph::node(self.kind).wake;
        let control = self.control()?;
        self.report(ServiceState::Ready, 0, 0)?;
        let (mut check_a, mut check_b) = (
            checks::InputCheck::new(first.name()),
            checks::InputCheck::new(second.name()),
        );
        let mut join = checks::Join::<A, B>::default();
        let (mut seq, mut last_tick) = (0, 0);
        let listeners = [first.listener(), second.listener(), control.listener()];
        event_loop::run_watching(&listeners, |watched| {
            watched[1] = wake == Wake::PairEither;
            while let Some(a) = first.receive()? {
                match check_a.check(&a) {
                    Ok(()) => join.put_a(a),
                    Err(why) => self.reject(&why)?,
                }
            }
            while let Some(b) = second.receive()? {
                match check_b.check(&b) {
                    Ok(()) => join.put_b(b),
                    Err(why) => self.reject(&why)?,
                }
            }
            self.count_lost(first.lost() + second.lost(), last_tick)?;
            if let Some((a, b)) = join.take() {
                last_tick = a.tick();
                answer(self, a, b)?;
            }
            until_stopped(&control, &mut seq)
        })?;
        self.report(ServiceState::Done, last_tick, 0)
    }

    /// The loop of a service that answers each message of its one input
    /// (trajectory: ticks; estimator: sensor readings). Every message is
    /// checked first; a bad one is counted and rejected, never answered.
    /// Blocks on the input's event until the launcher says stop, then
    /// reports Done with the last tick answered.
    pub fn answer_each<A>(
        &mut self,
        input: &Inbox<A>,
        mut answer: impl FnMut(&mut Self, A) -> Result<()>,
    ) -> Result<()>
    where
        A: topic::Message + shared_types::Finite + checks::Ticked,
    {
        let control = self.control()?;
        self.report(ServiceState::Ready, 0, 0)?;
        let mut check = checks::InputCheck::new(input.name());
        let (mut seq, mut last_tick) = (0, 0);
        event_loop::run(&[input.listener(), control.listener()], || {
            while let Some(m) = input.receive()? {
                if let Err(why) = check.check(&m) {
                    self.reject(&why)?;
                    continue;
                }
                answer(self, m)?;
                last_tick = m.tick();
            }
            self.count_lost(input.lost(), last_tick)?;
            until_stopped(&control, &mut seq)
        })?;
        self.report(ServiceState::Done, last_tick, 0)
    }
}

/// Control commands from the launcher not seen before, in order.
pub fn new_controls(
    inbox: &Inbox<ControlMessage>,
    last_seq: &mut u64,
) -> Result<Vec<(LoopControl, ControlMessage)>> {
    let mut out = Vec::new();
    while let Some(m) = inbox.receive()? {
        if m.seq > *last_seq {
            *last_seq = m.seq;
            if let Some(c) = LoopControl::from_u32(m.command) {
                out.push((c, m));
            }
        }
    }
    Ok(out)
}

/// Whether the launcher asked the graph to stop (all a service other than
/// the plant needs to know).
pub fn stop_requested(inbox: &Inbox<ControlMessage>, last_seq: &mut u64) -> Result<bool> {
    Ok(new_controls(inbox, last_seq)?
        .iter()
        .any(|(c, _)| *c == LoopControl::Stop))
}

/// A loop's next step: done once the launcher asked the graph to stop,
/// else wait for the next message.
fn until_stopped(inbox: &Inbox<ControlMessage>, last_seq: &mut u64) -> Result<event_loop::Next> {
    Ok(if stop_requested(inbox, last_seq)? {
        event_loop::Next::Done
    } else {
        event_loop::Next::Wait
    })
}

/// Runs `f` and measures its wall-clock time in ns.
pub fn timed<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let start = Instant::now();
    let r = f();
    (r, start.elapsed().as_nanos() as u64)
}

/// SCHED_FIFO at a middle priority; needs CAP_SYS_NICE (or root).
fn request_realtime_priority() -> std::io::Result<()> {
    let param = libc::sched_param { sched_priority: 50 };
    // SAFETY: plain syscall on this process with a valid parameter struct.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Exit status of a service binary: errors are printed with their causes
/// so the launcher's log of the service says what went wrong.
pub fn exit(kind: ServiceKind, result: Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{}: error: {e:#}", kind.name());
            ExitCode::FAILURE
        }
    }
}
