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

use crate::graph::{Binaries, Graph, Memory, describe_exit};
use crate::placement::PinWatch;
use crate::recorder::{Gaps, Recorder};
use anyhow::{Context, Result, bail};
use iceoryx2::prelude::Node;
use indicatif::ProgressBar;
use quadmpc_services::authority::FALLBACK_ID;
use quadmpc_services::event_loop::{self, Ending, Next};
use quadmpc_services::namespace;
use quadmpc_services::topic::{Inbox, Ipc, Outbox};
use shared_types::api::{FlightKind, LIVE_FILE, LIVE_SCHEMA, LiveRun};
use shared_types::graph;
use shared_types::outputs::{
    EventRecord, FlightServices, ServiceMetrics, TelemetryRow, plan_file, telemetry_file,
};
use shared_types::scenario::{Event, FlightPlan, LoopMode};
use shared_types::services::{
    CONTROL, HANDOVER, LOOP_BUFFER, RECORDER_BUFFER, STATUS, SWAP_REPLY, SWAP_REQUEST,
};
use shared_types::{
    ControlMessage, ControllerKind, Handover, LoopControl, ServiceKind, ServiceState,
    ServiceStatus, SwapReply, SwapRequest, SwapVerdict,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Longest a service may take from spawn to Ready.
const READY_TIMEOUT: Duration = Duration::from_secs(30);
/// Children are reaped, events applied and telemetry written this often.
const SUPERVISION_PERIOD: Duration = Duration::from_millis(10);
/// Replacements per service and flight before the flight is given up.
const MAX_RESTARTS: u32 = 3;
/// After the plant is done, how long to wait for the rest of its messages.
const DRAIN_TIMEOUT: Duration = Duration::from_secs(2);
/// Missed ticks of an event are counted this far either side of it, s.
const EVENT_WINDOW_S: f64 = 0.5;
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

/// Everything one flight produced.
#[derive(Debug)]
pub struct FlightOutcome {
    pub rows: Vec<TelemetryRow>,
    pub services: FlightServices,
    pub events: Vec<EventRecord>,
    pub diverged: bool,
    /// What ended the flight early or went wrong on the way (with where).
    pub diagnosis: Option<String>,
    /// Ctrl-C / SIGTERM, or stopped because another flight ended the run.
    pub interrupted: bool,
    /// Stopped because another flight ended the run.
    pub cancelled: bool,
    /// The flight could not go on (plant lost, service restarted too often,
    /// graph stuck); the run ends after it.
    pub fatal: bool,
    pub wall_s: f64,
    pub gaps: Gaps,
    /// Shared memory of the namespace still present after cleanup.
    pub leftovers: Vec<PathBuf>,
    /// Resident memory of each process alive when the plant finished, by label.
    pub memory: BTreeMap<String, Memory>,
}

/// An event whose outcome is not known yet: it is resolved when the plant
/// applies `target` and the process `needs_ready` has reported Ready.
#[derive(Debug)]
struct OpenEvent {
    record: usize,
    target: u32,
    needs_ready: usize,
    since: Instant,
}

/// Lock-step event timing: the plant's clock held for an event.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Hold {
    None,
    /// Asked the plant to hold before this tick.
    Requested(u64),
    /// The plant holds before `tick`; `applied` once the events are applied.
    Held {
        tick: u64,
        since: Instant,
        applied: bool,
    },
}

impl Hold {
    fn requested(&self) -> Option<u64> {
        match self {
            Hold::Requested(k) => Some(*k),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Resume {
    /// The process reported Ready (or died: then it is a crash to handle).
    Ready(usize),
    /// The process has exited and was reaped.
    Reaped(usize),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    Starting {
        since: Instant,
    },
    Flying,
    /// The plant is done at `tick`; waiting for the rest of its messages.
    Draining {
        since: Instant,
        tick: u64,
    },
    Over,
}

struct Flight<'a> {
    ctx: &'a FlightContext<'a>,
    // Dropped in this order: the ports, then the node, then the graph
    // (which removes the namespace).
    recorder: Recorder,
    control: Outbox<ControlMessage>,
    handover: Outbox<Handover>,
    swap_replies: Outbox<SwapReply>,
    _node: Node<Ipc>,
    graph: Graph,
    control_seq: u64,
    handover_seq: u64,
    stage: Stage,
    /// Controller kind of every MPC instance id.
    names: BTreeMap<u32, ControllerKind>,
    /// The MPC instance that should fly.
    want: u32,
    /// The instance a Handover is outstanding for.
    handing_over: Option<u32>,
    /// When the last Handover for each instance was sent.
    handover_sent: BTreeMap<u32, Instant>,
    events: Vec<EventRecord>,
    open: Vec<OpenEvent>,
    /// Scenario events still to come, latest first.
    schedule: Vec<Event>,
    /// Lock-step: where the plant's clock is held for the next event.
    hold: Hold,
    /// A swap waiting for the one under way to finish.
    queued_swap: Option<ControllerKind>,
    /// Lock-step: a swap from the queue is on the schedule, not applied yet.
    swap_scheduled: bool,
    /// What must have happened before a held clock may go on.
    resume_after: Vec<Resume>,
    restarts: BTreeMap<ServiceKind, u32>,
    /// Running counts by pid, as the processes report them.
    rejected: BTreeMap<u32, u64>,
    lost: BTreeMap<u32, u64>,
    plant_wall_ns: u64,
    memory: BTreeMap<String, Memory>,
    diverged: bool,
    diagnosis: Option<String>,
    fatal: bool,
    /// Newest tick seen and when it changed (stall watchdog, progress).
    progress: (u64, Instant),
    shown: Instant,
    /// While the services are pinned: the load on their CPU.
    pin_watch: Option<PinWatch>,
    /// Where the services ran, in words (metrics.json).
    placement: String,
    started: Instant,
    checkpointed: Instant,
}

/// Flies one flight. Errors are problems of the setup (a binary that does
/// not start, a service that never gets ready); what happens during the
/// flight is in the outcome.
pub fn fly(ctx: &FlightContext) -> Result<FlightOutcome> {
    let started = Instant::now();
    let plan = ctx.plan;
    let file = telemetry_file(&plan.name);
    let stem = Path::new(&file)
        .file_stem()
        .expect("file name")
        .to_string_lossy()
        .to_string();
    let graph = Graph::new(
        ctx.namespace,
        ctx.bins,
        &write_plan(ctx.run_dir, plan)?,
        &ctx.run_dir.join("logs").join(&stem),
        ctx.cpu,
    )?;
    // The launcher creates every service before the children open them.
    let node = namespace::node(ctx.namespace, "launcher")?;
    let status = Inbox::<ServiceStatus>::open(&node, &STATUS, RECORDER_BUFFER)?;
    let swaps = Inbox::<SwapRequest>::open(&node, &SWAP_REQUEST, LOOP_BUFFER)?;
    let mut schedule = plan.events.clone();
    schedule.sort_by(|a, b| b.at.total_cmp(&a.at));
    let mut f = Flight {
        ctx,
        recorder: Recorder::open(&node, &ctx.run_dir.join(&file), plan.ticks())?,
        control: Outbox::open(&node, &CONTROL)?,
        handover: Outbox::open(&node, &HANDOVER)?,
        swap_replies: Outbox::open(&node, &SWAP_REPLY)?,
        _node: node,
        graph,
        control_seq: 0,
        handover_seq: 0,
        stage: Stage::Starting {
            since: Instant::now(),
        },
        names: BTreeMap::new(),
        want: 0,
        handing_over: None,
        handover_sent: BTreeMap::new(),
        events: Vec::new(),
        open: Vec::new(),
        schedule,
        hold: Hold::None,
        queued_swap: None,
        swap_scheduled: false,
        resume_after: Vec::new(),
        restarts: BTreeMap::new(),
        rejected: BTreeMap::new(),
        lost: BTreeMap::new(),
        plant_wall_ns: 0,
        memory: BTreeMap::new(),
        diverged: false,
        diagnosis: None,
        fatal: false,
        progress: (0, Instant::now()),
        shown: Instant::now(),
        pin_watch: None,
        placement: ctx.cpu.map_or("not pinned".into(), |c| format!("CPU {c}")),
        started,
        checkpointed: Instant::now(),
    };
    for kind in ServiceKind::ALL {
        let i = f.graph.spawn(
            kind,
            (kind == ServiceKind::AttitudeMpc).then_some(plan.controller),
        )?;
        if let Some((c, id)) = f.graph.procs[i].controller {
            f.names.insert(id, c);
            f.want = id;
        }
    }
    f.pin_watch = ctx
        .cpu
        .and_then(|c| PinWatch::new(c, f.graph.procs.iter().map(|p| p.pid)));
    ctx.progress.set_length(plan.ticks());
    ctx.progress.set_position(0);
    (ctx.checkpoint)(&f.snapshot());
    write_live(ctx)?;

    let ending = event_loop::run(&[status.listener(), swaps.listener()], || {
        f.wake(&status, &swaps)
    });
    drop((status, swaps));
    let (interrupted, cancelled) = match ending {
        Ok(Ending::Terminated) => {
            // Flights in parallel: the signal reached only this one's wait.
            ctx.cancel.store(true, Ordering::Relaxed);
            f.note("interrupted (Ctrl-C / SIGTERM): the flight was stopped".to_string());
            (true, false)
        }
        Ok(Ending::Done) if ctx.cancel.load(Ordering::Relaxed) && f.stage != Stage::Over => {
            f.note("stopped: another flight ended the run".to_string());
            (true, true)
        }
        Ok(Ending::Done) => (false, false),
        Err(e) => {
            remove_live(ctx);
            f.graph
                .shutdown(Duration::from_millis(ctx.plan.graph.stop_grace_ms));
            return Err(e);
        }
    };
    f.finish(started, interrupted, cancelled)
}

impl Flight<'_> {
    fn note(&mut self, text: String) {
        match &mut self.diagnosis {
            Some(d) => {
                d.push_str("; ");
                d.push_str(&text);
            }
            None => self.diagnosis = Some(text),
        }
    }

    fn send_control(&mut self, command: LoopControl) -> Result<()> {
        self.send_control_at(command, 0)
    }

    fn send_control_at(&mut self, command: LoopControl, at_tick: u64) -> Result<()> {
        self.control_seq += 1;
        self.control.send(ControlMessage {
            seq: self.control_seq,
            command: command as u32,
            _reserved: 0,
            at_tick,
        })
    }

    fn send_handover(&mut self, to: u32, on_time_ticks: u32) -> Result<()> {
        self.handover_seq += 1;
        self.handover.send(Handover {
            seq: self.handover_seq,
            to_controller: to,
            on_time_ticks,
        })?;
        self.handing_over = Some(to);
        self.handover_sent.insert(to, Instant::now());
        Ok(())
    }

    fn active(&self) -> Option<u32> {
        self.recorder.latest.map(|t| t.active_controller)
    }

    fn tick(&self) -> u64 {
        self.recorder.latest.map_or(0, |t| t.stamp.tick)
    }

    fn sim_time(&self) -> f64 {
        self.recorder.latest.map_or(0.0, |t| t.stamp.sim_time_s)
    }

    /// One pass: statuses, children, telemetry, events, handover.
    fn wake(&mut self, status: &Inbox<ServiceStatus>, swaps: &Inbox<SwapRequest>) -> Result<Next> {
        if self.ctx.cancel.load(Ordering::Relaxed) {
            return Ok(Next::Done);
        }
        self.read_statuses(status)?;
        self.read_swap_requests(swaps)?;
        self.recorder.drain()?;
        self.supervise()?;
        self.watch_cpu()?;
        let next_pass = Next::WaitUntil(Instant::now() + SUPERVISION_PERIOD);
        match self.stage {
            Stage::Starting { since } => {
                if self.graph.procs.iter().all(|p| p.ready) {
                    self.send_handover(self.want, 0)?;
                    self.go()?;
                    self.stage = Stage::Flying;
                    self.progress = (0, Instant::now());
                } else if since.elapsed() > READY_TIMEOUT {
                    let waiting: Vec<String> = self
                        .graph
                        .procs
                        .iter()
                        .filter(|p| !p.ready)
                        .map(|p| p.label())
                        .collect();
                    bail!(
                        "{} did not report ready within {} s",
                        waiting.join(", "),
                        READY_TIMEOUT.as_secs()
                    );
                }
                Ok(next_pass)
            }
            Stage::Flying => {
                self.recorder.emit(&self.names, false)?;
                self.apply_events()?;
                self.start_queued_swap()?;
                self.hand_over()?;
                self.resolve_events();
                self.watch_liveness();
                self.watch_progress();
                if self.checkpointed.elapsed() >= CHECKPOINT_PERIOD {
                    self.checkpointed = Instant::now();
                    (self.ctx.checkpoint)(&self.snapshot());
                }
                if self.stage == Stage::Over {
                    self.stop()
                } else {
                    Ok(next_pass)
                }
            }
            Stage::Draining { since, tick } => {
                let got_last = self.tick() >= tick;
                if got_last || since.elapsed() > DRAIN_TIMEOUT {
                    if !got_last {
                        self.note(format!(
                            "the plant's messages up to tick {tick} did not all arrive"
                        ));
                    }
                    self.resolve_events();
                    return self.stop();
                }
                Ok(next_pass)
            }
            Stage::Over => self.stop(),
        }
    }

    /// A pinned flight whose CPU other work fills moves off it: pinned, it
    /// would get only what is left of that CPU, however idle the others are.
    fn watch_cpu(&mut self) -> Result<()> {
        let Some(watch) = &mut self.pin_watch else {
            return Ok(());
        };
        let pids = self.graph.procs.iter().filter(|p| p.alive()).map(|p| p.pid);
        if let Some(share) = watch.saturated(pids) {
            let cpu = self.graph.cpu().map_or(String::new(), |c| c.to_string());
            self.graph.unpin()?;
            self.pin_watch = None;
            self.placement = format!(
                "CPU {cpu}, moved off at tick {} (other work took {:.0} % of it)",
                self.tick(),
                100.0 * share
            );
            eprintln!("flight {}: {}", self.ctx.plan.name, self.placement);
        }
        Ok(())
    }

    fn stop(&mut self) -> Result<Next> {
        self.stage = Stage::Over;
        self.send_control(LoopControl::Stop)?;
        Ok(Next::Done)
    }

    fn read_statuses(&mut self, status: &Inbox<ServiceStatus>) -> Result<()> {
        while let Some(s) = status.receive()? {
            let Some(state) = ServiceState::from_u32(s.state) else {
                continue;
            };
            let proc = self.graph.by_pid(s.pid);
            match state {
                ServiceState::Ready => {
                    if let Some(i) = proc {
                        self.graph.procs[i].ready = true;
                        self.graph.procs[i].ready_at = Some(Instant::now());
                    }
                }
                ServiceState::Rejected => {
                    let n = self.rejected.entry(s.pid).or_default();
                    *n = (*n).max(s.detail);
                }
                ServiceState::Overflowed => {
                    let n = self.lost.entry(s.pid).or_default();
                    *n = (*n).max(s.detail);
                }
                ServiceState::Done | ServiceState::Diverged
                    if s.service == ServiceKind::Plant as u32 =>
                {
                    self.plant_wall_ns = s.detail;
                    // While every process still waits for Stop.
                    self.memory = self
                        .graph
                        .procs
                        .iter()
                        .filter(|p| p.alive())
                        .filter_map(|p| Some((p.label(), Memory::of(p.pid)?)))
                        .collect();
                    if state == ServiceState::Diverged {
                        self.diverged = true;
                        let why = proc
                            .and_then(|i| self.diagnosis_line(i))
                            .unwrap_or_else(|| {
                                format!(
                                    "plant: tick {}: the vehicle left the flight envelope",
                                    s.tick
                                )
                            });
                        self.note(why);
                    }
                    if matches!(self.stage, Stage::Flying) {
                        self.stage = Stage::Draining {
                            since: Instant::now(),
                            tick: s.tick,
                        };
                    }
                }
                ServiceState::Held if s.service == ServiceKind::Plant as u32 => {
                    if matches!(self.hold, Hold::Requested(_)) {
                        self.hold = Hold::Held {
                            tick: s.tick,
                            since: Instant::now(),
                            applied: false,
                        };
                    }
                }
                ServiceState::Done
                | ServiceState::Diverged
                | ServiceState::Failed
                | ServiceState::Held => {}
            }
        }
        Ok(())
    }

    /// The plant's own words on a divergence, from its log.
    fn diagnosis_line(&self, i: usize) -> Option<String> {
        let tail = self.graph.log_tail(i, 20);
        tail.lines()
            .rev()
            .find_map(|l| l.strip_prefix("quadmpc-diagnosis: "))
            .map(str::to_string)
    }

    /// Reacts to children that exited: expected, recoverable, or the end.
    fn supervise(&mut self) -> Result<()> {
        for i in self.graph.reap() {
            let p = &self.graph.procs[i];
            if p.retiring {
                continue;
            }
            let (kind, label, pid, controller) = (p.kind, p.describe(), p.pid, p.controller);
            let how = describe_exit(p.exit.as_ref().expect("reaped"));
            let tick = self.tick();
            if matches!(self.stage, Stage::Starting { .. }) {
                bail!(
                    "{label} (pid {pid}) {how} before the flight started; its log ends:\n{}",
                    self.graph.log_tail(i, 8)
                );
            }
            let record = if let Some(record) = p.kill_record {
                record
            } else {
                self.events.push(EventRecord {
                    flight: self.ctx.plan.name.clone(),
                    at_s: self.sim_time(),
                    kind: "crash".into(),
                    from: label.clone(),
                    detail: match self.graph.log_tail(i, 1) {
                        last if last.is_empty() => format!("pid {pid} {how} at tick {tick}"),
                        last => format!("pid {pid} {how} at tick {tick}; its log ends: {last}"),
                    },
                    ..Default::default()
                });
                self.events.len() - 1
            };
            if self.stage != Stage::Flying {
                continue;
            }
            if kind == ServiceKind::Plant {
                self.fatal = true;
                self.note(format!(
                    "the plant (pid {pid}) {how} at tick {tick}: the flight cannot go on without it"
                ));
                self.stage = Stage::Over;
                return Ok(());
            }
            if kind == ServiceKind::AttitudeMpc && controller.is_none_or(|(_, id)| id != self.want)
            {
                // An instance on its way out: the wanted one flies on.
                self.events[record].recovered = true;
                continue;
            }
            let n = self.restarts.entry(kind).or_default();
            *n += 1;
            let n = *n;
            if n > MAX_RESTARTS {
                self.fatal = true;
                self.note(format!(
                    "{} failed {n} times; given up at tick {tick}",
                    kind.name()
                ));
                self.stage = Stage::Over;
                return Ok(());
            }
            // The dead process's node: its ports still hold places on the
            // services (publishers, subscribers) the replacement needs.
            match namespace::cleanup_dead_nodes(self.ctx.namespace) {
                Ok(0) => {}
                Ok(n) => push_detail(
                    &mut self.events[record],
                    format!("{n} dead iceoryx2 node(s) cleaned up"),
                ),
                Err(e) => push_detail(
                    &mut self.events[record],
                    format!("dead-node cleanup failed: {e:#}"),
                ),
            }
            let new = self.graph.spawn(kind, controller.map(|c| c.0))?;
            if let Some((c, id)) = self.graph.procs[new].controller {
                self.names.insert(id, c);
                self.want = id;
            }
            self.events[record].to = self.graph.procs[new].describe();
            if self.lock_step() {
                // Hold the clock until the replacement is ready: the
                // fallback then flies the same ticks on any machine.
                self.resume_after.push(Resume::Ready(new));
                if !matches!(self.hold, Hold::Held { .. }) {
                    self.send_control_at(LoopControl::Hold, 0)?;
                    self.hold = Hold::Requested(0);
                }
            }
            self.open.push(OpenEvent {
                record,
                target: self.want,
                needs_ready: new,
                since: Instant::now(),
            });
        }
        Ok(())
    }

    /// Live swap requests (`quadmpc serve`'s `/api/swap`): each is answered,
    /// and one that is accepted becomes a swap at the current sim time. One
    /// swap at a time: a request while one is under way is refused (the
    /// viewer may ask again), so no burst of requests can start more MPC
    /// processes than the topics have ports for.
    fn read_swap_requests(&mut self, swaps: &Inbox<SwapRequest>) -> Result<()> {
        while let Some(r) = swaps.receive()? {
            let verdict = self.judge_swap(r.controller_kind);
            if verdict == SwapVerdict::Accepted {
                let kind = ControllerKind::from_u32(r.controller_kind).expect("judged");
                self.queued_swap = Some(kind);
            } else {
                eprintln!("launcher: swap request {r:?}: {}", verdict.describe());
            }
            self.swap_replies.send(SwapReply {
                seq: r.seq,
                requester: r.requester,
                verdict: verdict as u32,
            })?;
        }
        Ok(())
    }

    fn judge_swap(&self, kind: u32) -> SwapVerdict {
        let Some(kind) = ControllerKind::from_u32(kind).filter(|k| ControllerKind::MPC.contains(k))
        else {
            return SwapVerdict::NotAnMpc;
        };
        if self.stage != Stage::Flying {
            return SwapVerdict::NotFlying;
        }
        let same_rate = self
            .ctx
            .plan
            .settings_for(kind)
            .is_some_and(|s| s.ts_s == self.ctx.plan.ts_s());
        if !same_rate {
            return SwapVerdict::OtherSampleTime;
        }
        if self.swap_target() == Some(kind) {
            return SwapVerdict::AlreadyFlying;
        }
        if self.swap_in_progress() || self.queued_swap.is_some() {
            return SwapVerdict::InProgress;
        }
        SwapVerdict::Accepted
    }

    /// What flies once the swaps under way and waiting are done.
    fn swap_target(&self) -> Option<ControllerKind> {
        self.queued_swap.or(self.names.get(&self.want).copied())
    }

    /// A new MPC instance has not taken over yet, or an old one has not
    /// exited yet (the fallback flying after a crash counts too).
    fn swap_in_progress(&self) -> bool {
        self.swap_scheduled
            || self.active() != Some(self.want)
            || self
                .graph
                .procs
                .iter()
                .any(|p| p.alive() && p.controller.is_some_and(|(_, id)| id != self.want))
    }

    /// Starts the swap that waited for the one before it. Lock-step: as a
    /// scenario event on the next tick, so the clock holds for it.
    fn start_queued_swap(&mut self) -> Result<()> {
        if self.swap_in_progress() {
            return Ok(());
        }
        let Some(to) = self.queued_swap.take() else {
            return Ok(());
        };
        let event = Event {
            at: self.sim_time(),
            swap: Some(to),
            kill: None,
            freeze: None,
        };
        if !self.lock_step() {
            return self.apply(&event, self.sim_time());
        }
        let at = (self.tick() + 1) as f64 * self.ctx.plan.ts_s();
        let later = self.schedule.partition_point(|e| e.at > at);
        self.schedule.insert(later, Event { at, ..event });
        self.swap_scheduled = true;
        self.request_hold()
    }

    /// Scenario events. Lock-step: the plant is asked to hold the clock
    /// before the event's tick, the event is applied while it holds (a new
    /// MPC started and ready, a killed process reaped), then the clock goes
    /// on — so events happen at the same tick on any machine. Real-time:
    /// applied when the sim time has come.
    fn apply_events(&mut self) -> Result<()> {
        if !self.lock_step() {
            while self
                .schedule
                .last()
                .is_some_and(|e| e.at <= self.sim_time())
            {
                let e = self.schedule.pop().expect("checked");
                self.apply(&e, self.sim_time())?;
            }
            return Ok(());
        }
        let ts = self.ctx.plan.ts_s();
        match self.hold {
            // Set before the clock runs (see `go`); a live swap request is
            // earlier and moves the hold forward.
            Hold::None | Hold::Requested(_) => self.request_hold()?,
            Hold::Held {
                tick,
                since,
                applied,
            } => {
                if !applied {
                    while self
                        .schedule
                        .last()
                        .is_some_and(|e| ((e.at / ts).round() as u64) <= tick)
                    {
                        let e = self.schedule.pop().expect("checked");
                        // The clock stands before `tick`: that is when it happens.
                        self.apply(&e, tick as f64 * ts)?;
                    }
                    self.hold = Hold::Held {
                        tick,
                        since,
                        applied: true,
                    };
                }
                let done = |r: &Resume| match *r {
                    Resume::Ready(i) => self.graph.procs[i].ready || !self.graph.procs[i].alive(),
                    Resume::Reaped(i) => !self.graph.procs[i].alive(),
                };
                if self.resume_after.iter().all(done) {
                    self.resume_after.clear();
                    self.hold = Hold::None;
                    // The handover is registered before the clock moves on.
                    self.hand_over()?;
                    self.go()?;
                } else if since.elapsed() > READY_TIMEOUT {
                    self.fatal = true;
                    self.note(format!(
                        "held at tick {tick} for {} s: the event's process never got ready",
                        READY_TIMEOUT.as_secs()
                    ));
                    self.stage = Stage::Over;
                }
            }
        }
        Ok(())
    }

    fn lock_step(&self) -> bool {
        self.ctx.plan.graph.mode == LoopMode::LockStep
    }

    /// Lock-step: asks the plant to hold before the next event's tick, if
    /// that is earlier than a hold already asked for.
    fn request_hold(&mut self) -> Result<()> {
        if !self.lock_step() {
            return Ok(());
        }
        let next = self
            .schedule
            .last()
            .map(|e| (e.at / self.ctx.plan.ts_s()).round() as u64);
        if let Some(k) = next.filter(|k| self.hold.requested().is_none_or(|h| *k < h)) {
            self.send_control_at(LoopControl::Hold, k)?;
            self.hold = Hold::Requested(k);
        }
        Ok(())
    }

    /// Starts or resumes the clock, with the hold for the next event set first.
    fn go(&mut self) -> Result<()> {
        self.request_hold()?;
        self.send_control(LoopControl::Go)
    }

    /// Applies one event: a swap starts the new MPC (in shadow mode until
    /// the handover), a kill sends SIGKILL (the exit is handled as a crash).
    fn apply(&mut self, e: &Event, at_s: f64) -> Result<()> {
        let flight = self.ctx.plan.name.clone();
        if let Some(to) = e.swap {
            // Whichever swap comes now, the scheduled one is among them.
            self.swap_scheduled = false;
            if self.swap_target() == Some(to) {
                self.events.push(EventRecord {
                    flight,
                    at_s,
                    kind: "swap".into(),
                    to: to.name().into(),
                    detail: format!("not started: {to} flies already (or is next)"),
                    ..Default::default()
                });
                return Ok(());
            }
            if self.swap_in_progress() {
                // One swap at a time; of several waiting, the latest wins.
                if let Some(before) = self.queued_swap.replace(to) {
                    self.events.push(EventRecord {
                        flight,
                        at_s,
                        kind: "swap".into(),
                        to: before.name().into(),
                        detail: format!(
                            "not started: replaced by the swap to {to} while another swap was under way"
                        ),
                        ..Default::default()
                    });
                }
                return Ok(());
            }
            let from = self
                .graph
                .living(ServiceKind::AttitudeMpc, Some(self.want))
                .map(|i| self.graph.procs[i].describe());
            let new = self.graph.spawn(ServiceKind::AttitudeMpc, Some(to))?;
            let (_, id) = self.graph.procs[new].controller.expect("an MPC");
            self.names.insert(id, to);
            self.want = id;
            self.events.push(EventRecord {
                flight,
                at_s,
                kind: "swap".into(),
                from: from.unwrap_or_else(|| "fallback-pd".into()),
                to: self.graph.procs[new].describe(),
                ..Default::default()
            });
            self.open.push(OpenEvent {
                record: self.events.len() - 1,
                target: id,
                needs_ready: new,
                since: Instant::now(),
            });
            self.resume_after.push(Resume::Ready(new));
        } else if let Some((service, kill)) = e
            .kill
            .as_deref()
            .map(|s| (s, true))
            .or(e.freeze.as_deref().map(|s| (s, false)))
            .and_then(|(s, kill)| Some((ServiceKind::from_name(s)?, kill)))
        {
            let (kind, signal) = if kill {
                ("kill", "SIGKILL")
            } else {
                ("freeze", "SIGSTOP")
            };
            let mpc = (service == ServiceKind::AttitudeMpc).then_some(self.want);
            let Some(i) = self.graph.living(service, mpc) else {
                self.note(format!(
                    "{kind} {} at {at_s:.2} s: no such process alive",
                    service.name()
                ));
                return Ok(());
            };
            let tick = (at_s / self.ctx.plan.ts_s()).round() as u64;
            let p = &mut self.graph.procs[i];
            self.events.push(EventRecord {
                flight,
                at_s,
                kind: kind.into(),
                from: p.describe(),
                detail: format!("{signal} to pid {} at tick {tick}", p.pid),
                ..Default::default()
            });
            if kill {
                // Its exit is this event's, not a crash.
                p.kill_record = Some(self.events.len() - 1);
                self.graph.kill(i);
                self.resume_after.push(Resume::Reaped(i));
            } else {
                self.graph.freeze(i);
            }
        }
        Ok(())
    }

    /// A loop service that has not answered for `graph.dead_after_s` of
    /// wall time while the plant's fallback flies is declared dead: killed,
    /// and then restarted as a crash is. Without this a hung process makes
    /// every lock-step tick wait its full timeout, for ever. Upstream
    /// services go first: a silent estimator silences the controllers too.
    fn watch_liveness(&mut self) {
        let fallback_flies = self.active() == Some(FALLBACK_ID) && self.tick() > 0;
        if !fallback_flies || matches!(self.hold, Hold::Held { .. }) {
            return;
        }
        let dead_after = Duration::from_secs_f64(self.ctx.plan.graph.dead_after_s);
        let a = &self.recorder.answers;
        for node in graph::chain() {
            let kind = node.service;
            let (mpc, answer) = match kind {
                ServiceKind::Trajectory => (None, a.setpoint),
                ServiceKind::Estimator => (None, a.estimate),
                ServiceKind::PositionPid => (None, a.attitude_command),
                ServiceKind::AttitudeMpc => (Some(self.want), a.actuator.get(&self.want).copied()),
                ServiceKind::Plant => continue,
            };
            let Some(i) = self.graph.living(kind, mpc) else {
                continue;
            };
            let p = &self.graph.procs[i];
            let Some(ready_at) = p.ready_at.filter(|_| p.kill_record.is_none()) else {
                continue;
            };
            let last = answer.map_or(ready_at, |(_, at)| at.max(ready_at));
            if last.elapsed() < dead_after {
                continue;
            }
            let record = self.events.len();
            self.events.push(EventRecord {
                flight: self.ctx.plan.name.clone(),
                at_s: self.sim_time(),
                kind: "unresponsive".into(),
                from: p.describe(),
                detail: format!(
                    "no answer for {:.1} s of wall time while the fallback flew (last answered tick {}); SIGKILL to pid {} at tick {}",
                    last.elapsed().as_secs_f64(),
                    answer.map_or("none".to_string(), |(t, _)| t.to_string()),
                    p.pid,
                    self.tick()
                ),
                ..Default::default()
            });
            self.graph.procs[i].kill_record = Some(record);
            self.graph.kill(i);
            return;
        }
    }

    /// Asks the plant to apply the wanted MPC once it is ready; retires the
    /// others once it flies.
    fn hand_over(&mut self) -> Result<()> {
        let Some(active) = self.active() else {
            return Ok(());
        };
        if active == self.want {
            self.handing_over = None;
            for i in 0..self.graph.procs.len() {
                let p = &self.graph.procs[i];
                if p.alive() && !p.retiring && p.controller.is_some_and(|(_, id)| id != self.want) {
                    self.graph.retire(i);
                }
            }
            return Ok(());
        }
        let ready = self
            .graph
            .living(ServiceKind::AttitudeMpc, Some(self.want))
            .is_some_and(|i| self.graph.procs[i].ready);
        if ready && self.handing_over != Some(self.want) {
            self.send_handover(self.want, self.ctx.plan.graph.handover_on_time_ticks)?;
        }
        Ok(())
    }

    fn resolve_events(&mut self) {
        let active = self.active();
        for o in std::mem::take(&mut self.open) {
            if !(self.graph.procs[o.needs_ready].ready && active == Some(o.target)) {
                self.open.push(o);
                continue;
            }
            let total_ms = o.since.elapsed().as_secs_f64() * 1000.0;
            // Only a handover the event caused (a restarted estimator may
            // leave the MPC flying without one).
            let handover_ms = self
                .handover_sent
                .get(&o.target)
                .filter(|t| **t >= o.since)
                .map(|t| t.elapsed().as_secs_f64() * 1000.0);
            let name = self.names.get(&o.target).map_or("?", |c| c.name());
            let e = &mut self.events[o.record];
            e.recovered = true;
            e.handover_ms = handover_ms;
            push_detail(
                e,
                format!(
                    "{name} #{} flying {total_ms:.0} ms after the event",
                    o.target
                ),
            );
        }
    }

    /// Progress display and the stall watchdog: with no new tick for a
    /// long time the graph is stuck, which must end the flight, not hang it.
    fn watch_progress(&mut self) {
        let tick = self.tick();
        if tick != self.progress.0 || matches!(self.hold, Hold::Held { .. }) {
            self.progress = (tick, Instant::now());
        }
        let timeout_s = self.ctx.plan.graph.tick_timeout_ms / 1000.0;
        let limit = Duration::from_secs_f64((20.0 * timeout_s).max(10.0));
        if self.progress.1.elapsed() > limit && !matches!(self.hold, Hold::Held { .. }) {
            self.fatal = true;
            let waiting: Vec<String> = self
                .graph
                .procs
                .iter()
                .filter(|p| p.alive())
                .map(|p| p.label())
                .collect();
            self.note(format!(
                "no new tick for {:.0} s: the graph is stuck at tick {tick} (alive: {})",
                limit.as_secs_f64(),
                waiting.join(", ")
            ));
            self.stage = Stage::Over;
        }
        if self.shown.elapsed() > Duration::from_millis(100) {
            self.shown = Instant::now();
            let flying = self
                .active()
                .map_or("-".to_string(), |id| match self.names.get(&id) {
                    Some(c) => format!("{c} #{id}"),
                    None => "fallback-pd".to_string(),
                });
            self.ctx.progress.set_position(tick);
            self.ctx
                .progress
                .set_message(format!("t = {:.1} s, {flying}", self.sim_time()));
        }
    }

    fn finish(
        mut self,
        started: Instant,
        interrupted: bool,
        cancelled: bool,
    ) -> Result<FlightOutcome> {
        // Before the namespace goes: a live viewer leaves it on seeing this.
        remove_live(self.ctx);
        // While the publishers live: their samples go with them.
        self.recorder.drain()?;
        if self.stage != Stage::Over {
            self.stage = Stage::Over;
            // Best effort: the children are stopped by signal anyway.
            let _ = self.send_control(LoopControl::Stop);
        }
        let forced = self
            .graph
            .shutdown(Duration::from_millis(self.ctx.plan.graph.stop_grace_ms));
        if !forced.is_empty() && !interrupted {
            self.note(format!("had to stop {} by signal", forced.join(", ")));
        }
        self.recorder.emit(&self.names, true)?;
        self.resolve_events();
        for o in &self.open {
            let e = &mut self.events[o.record];
            push_detail(e, "not recovered before the flight ended".to_string());
        }
        let rows = std::mem::take(&mut self.recorder.rows);
        self.events
            .extend(fallback_episodes(&self.ctx.plan.name, &rows, &self.names));
        for e in &mut self.events {
            let until = e.until_s.unwrap_or(e.at_s);
            e.missed_ticks = missed_at(&rows, until + EVENT_WINDOW_S)
                .saturating_sub(missed_at(&rows, e.at_s - EVENT_WINDOW_S));
        }
        let services = self.services(&rows);
        let namespace = self.ctx.namespace.to_string();
        let outcome = FlightOutcome {
            services,
            events: std::mem::take(&mut self.events),
            diverged: self.diverged,
            diagnosis: self.diagnosis.take(),
            interrupted,
            cancelled,
            fatal: self.fatal,
            wall_s: started.elapsed().as_secs_f64(),
            gaps: self.recorder.gaps.clone(),
            leftovers: Vec::new(),
            memory: std::mem::take(&mut self.memory),
            rows,
        };
        drop(self);
        Ok(FlightOutcome {
            leftovers: namespace::leftovers(&namespace),
            ..outcome
        })
    }

    /// What the flight has so far, as the outcome of a flight that has not
    /// finished: what a killed launcher leaves in metrics.json.
    fn snapshot(&self) -> FlightOutcome {
        let rows = self.recorder.rows.clone();
        let mut diagnosis = self.diagnosis.clone().map_or(String::new(), |d| d + "; ");
        diagnosis.push_str(&format!(
            "in the air at tick {} of {} when this was written (the telemetry CSV may hold more)",
            self.tick(),
            self.ctx.plan.ticks()
        ));
        FlightOutcome {
            services: self.services(&rows),
            events: self.events.clone(),
            diverged: self.diverged,
            diagnosis: Some(diagnosis),
            interrupted: false,
            cancelled: false,
            fatal: false,
            wall_s: self.started.elapsed().as_secs_f64(),
            gaps: self.recorder.gaps.clone(),
            leftovers: Vec::new(),
            memory: self.memory.clone(),
            rows,
        }
    }

    /// Per process: pid, messages, compute time, rejections; and the
    /// throughput of the graph from the plant's own clock.
    fn services(&self, rows: &[TelemetryRow]) -> FlightServices {
        let mut services = BTreeMap::new();
        for p in &self.graph.procs {
            let timing = self
                .recorder
                .timing
                .get(&p.pid)
                .cloned()
                .unwrap_or_default();
            services.insert(
                p.label(),
                ServiceMetrics {
                    pid: p.pid,
                    messages: timing.messages,
                    compute_us: quadmpc_metrics::percentiles(&timing.compute_us),
                    rejected: self.rejected.get(&p.pid).copied().unwrap_or(0),
                    lost: self.lost.get(&p.pid).copied().unwrap_or(0),
                },
            );
        }
        let (ticks_per_s, ipc_share) = throughput(rows, self.plant_wall_ns);
        FlightServices {
            flight: self.ctx.plan.name.clone(),
            services,
            ticks_per_s,
            ipc_share,
            placement: self.placement.clone(),
            answer_latency_us: quadmpc_metrics::percentiles(&self.recorder.answer_latency_us),
            late_ticks: self.recorder.late_ticks.clone(),
        }
    }
}

fn push_detail(e: &mut EventRecord, text: String) {
    if !e.detail.is_empty() {
        e.detail.push_str("; ");
    }
    e.detail.push_str(&text);
}

/// Writes the flight's plan where its services read it.
fn write_plan(run_dir: &Path, plan: &FlightPlan) -> Result<PathBuf> {
    let path = run_dir.join(plan_file(plan.index));
    std::fs::create_dir_all(path.parent().expect("plans/ of the run"))?;
    let json = serde_json::to_string_pretty(plan).expect("a plan serialises");
    std::fs::write(&path, json).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// Announces the flight to a live viewer (temporary file, then rename).
fn write_live(ctx: &FlightContext) -> Result<()> {
    let live = LiveRun {
        schema: LIVE_SCHEMA.to_string(),
        scenario: ctx.plan.scenario.clone(),
        mode: ctx.mode.to_string(),
        started: ctx.started.to_string(),
        launcher_pid: std::process::id(),
        flight: ctx.plan.name.clone(),
        kind: if ctx.plan.is_attitude_only() {
            FlightKind::Attitude
        } else {
            FlightKind::Tracking
        },
        namespace: ctx.namespace.to_string(),
        ts_s: ctx.plan.ts_s(),
    };
    // One temporary file per flight: flights in parallel write at once.
    let (tmp, path) = (
        ctx.run_dir.join(format!("live.json.{}.tmp", ctx.namespace)),
        ctx.run_dir.join(LIVE_FILE),
    );
    std::fs::write(&tmp, serde_json::to_string_pretty(&live)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))
}

/// Removes `live.json` if it still names this flight (with flights in
/// parallel, the newest flight owns it).
fn remove_live(ctx: &FlightContext) {
    let path = ctx.run_dir.join(LIVE_FILE);
    let live: Option<LiveRun> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    if live.is_some_and(|l| l.namespace == ctx.namespace) {
        let _ = std::fs::remove_file(path);
    }
}

/// The runs of ticks the plant's fallback flew, each as a "fallback" event:
/// from the controller before it to the one after it (nothing after it:
/// the flight ended in the fallback).
fn fallback_episodes(
    flight: &str,
    rows: &[TelemetryRow],
    names: &BTreeMap<u32, ControllerKind>,
) -> Vec<EventRecord> {
    let describe = |r: Option<&TelemetryRow>| {
        r.map_or(String::new(), |r| match names.get(&r.controller_id) {
            Some(c) => format!("attitude-mpc ({c} #{})", r.controller_id),
            None => r.controller.clone(),
        })
    };
    let mut episodes = Vec::new();
    let mut k = 0;
    while k < rows.len() {
        if rows[k].controller_id != FALLBACK_ID {
            k += 1;
            continue;
        }
        let start = k;
        while k < rows.len() && rows[k].controller_id == FALLBACK_ID {
            k += 1;
        }
        let (first, last) = (&rows[start], &rows[k - 1]);
        episodes.push(EventRecord {
            flight: flight.to_string(),
            at_s: first.t_s,
            kind: "fallback".into(),
            from: describe(start.checked_sub(1).map(|i| &rows[i])),
            to: describe(rows.get(k)),
            recovered: k < rows.len(),
            detail: format!(
                "fallback-pd flew ticks {}..={} ({} ticks)",
                first.tick,
                last.tick,
                k - start
            ),
            until_s: Some(last.t_s),
            ticks: Some((k - start) as u64),
            ..Default::default()
        });
    }
    episodes
}

/// Cumulative missed ticks at sim time `t` (0 before the first row).
fn missed_at(rows: &[TelemetryRow], t: f64) -> u64 {
    rows.iter()
        .take_while(|r| r.t_s <= t)
        .last()
        .map_or(0, |r| r.missed_ticks)
}

/// Ticks per wall second, and the share of that wall time not spent
/// computing on a tick's critical path ([`graph::critical_path_us`]): what the
/// messages and the waiting between the processes cost.
pub fn throughput(rows: &[TelemetryRow], plant_wall_ns: u64) -> (f64, f64) {
    if rows.is_empty() || plant_wall_ns == 0 {
        return (0.0, 0.0);
    }
    let wall_us = plant_wall_ns as f64 / 1000.0;
    let compute_us: f64 = rows.iter().map(graph::critical_path_us).sum();
    (
        rows.len() as f64 / (wall_us / 1e6),
        (1.0 - compute_us / wall_us).clamp(0.0, 1.0),
    )
}
