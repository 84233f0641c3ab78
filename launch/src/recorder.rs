//! Records a flight from the launcher's own subscribers (buffers of
//! `RECORDER_BUFFER` samples, so it may fall behind the loop for a while):
//! one [`TelemetryRow`] per control tick, written to CSV as soon as the
//! tick is complete, and every service's compute time by process.
//!
//! Row k holds the state at tick k and the command applied over the interval
//! after it (the plant reports that with tick k + 1), as the in-process
//! runner does. A part that never came (a killed service) is held from the
//! previous row and counted as a gap.
//!
//! With a [`Sink`] it also hands it every message it receives, as
//! received: a [`FlightRecording`], which also gets the two loop topics the
//! CSV leaves out (ticks, sensor readings), or `quadmpc serve`'s live
//! Foxglove view.
//!
//! A recorder that writes files tells the plant how far it has drained
//! ([`RECORDER_PROGRESS`]): in lock-step the plant keeps within
//! `RECORDER_WINDOW` ticks of it, so a starved launcher loses nothing.

use crate::recording::{FlightRecording, Recorded, Sink};
use anyhow::{Context, Result};
use iceoryx2::prelude::Node;
use quadmpc_services::topic::{Ipc, Message, Outbox, Subscription};
use shared_types::graph;
use shared_types::outputs::{EventRecord, RecordingSummary};
use shared_types::outputs::{LateTick, MAX_LATE_TICKS, TelemetryRow};
use shared_types::services::{
    ACTUATOR_COMMAND, ATTITUDE_COMMAND, ESTIMATE, PARAMETERS, RECORDER_BUFFER, RECORDER_PROGRESS,
    SENSOR, SETPOINT, TICK, TRUE_STATE, Topic,
};
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControllerKind, Finite, ParameterEstimate, RecorderProgress,
    SensorReading, Setpoint, Stamp, StateEstimate, Tick, TrueState,
};
use std::collections::BTreeMap;
use std::fs::File;
use std::path::Path;
use std::time::Instant;

/// A row is written once the plant is this many ticks further, so that
/// answers still in flight on other topics have arrived.
const SLACK_TICKS: u64 = 2;

#[derive(Debug, Default, Clone)]
struct Parts {
    truth: Option<TrueState>,
    setpoint: Option<Setpoint>,
    attitude: Option<AttitudeCommand>,
    estimate: Option<StateEstimate>,
    parameters: Option<ParameterEstimate>,
    actuators: Vec<ActuatorCommand>,
    sent: SentAt,
}

/// When each part was sent (`monotonic_ns` of its sender), 0 if it did not come.
#[derive(Debug, Default, Clone)]
struct SentAt {
    truth: u64,
    setpoint: u64,
    attitude: u64,
    estimate: u64,
    /// By MPC instance id.
    actuators: Vec<(u32, u64)>,
}

impl SentAt {
    /// Each hop of tick k's chain, ms ([`LateTick::hops_ms`]); `answer`:
    /// the MPC instance whose answer counts.
    fn hops_ms(&self, answer: Option<u32>) -> [Option<f64>; 4] {
        let at = |ns: u64| (ns > 0).then_some(ns);
        let after =
            |end: Option<u64>, start: Option<u64>| Some(end?.saturating_sub(start?) as f64 / 1e6);
        let mpc = self
            .actuators
            .iter()
            .filter(|(id, _)| answer.is_none_or(|a| a == *id))
            .map(|(_, ns)| *ns)
            .max();
        // The plant publishes tick, sensor reading and true state at once.
        let sent = |topic: &Topic| match *topic {
            SETPOINT => at(self.setpoint),
            ESTIMATE => at(self.estimate),
            ATTITUDE_COMMAND => at(self.attitude),
            ACTUATOR_COMMAND => mpc,
            _ => at(self.truth),
        };
        let mut hops = [None; 4];
        for (hop, node) in hops.iter_mut().zip(graph::chain()) {
            let inputs = node.reads.iter().map(sent).max().flatten();
            *hop = after(sent(&node.writes[0]), inputs);
        }
        hops
    }
}

/// Ticks whose parts were missing, by topic.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Gaps {
    /// Ticks for which no true state arrived (no row can be made).
    pub lost_ticks: u64,
    pub setpoint: u64,
    pub attitude_command: u64,
    pub estimate: u64,
    pub parameters: u64,
    /// Messages dropped because they held a non-finite number.
    pub rejected: u64,
    /// Messages overwritten in the recorder's buffers before it read them.
    pub overflowed: u64,
}

impl Gaps {
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }
}

impl std::fmt::Display for Gaps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ticks lost; held from the previous tick: setpoint {}, attitude command {}, estimate {}, parameters {}; {} non-finite messages dropped; {} messages lost to a full buffer",
            self.lost_ticks,
            self.setpoint,
            self.attitude_command,
            self.estimate,
            self.parameters,
            self.rejected,
            self.overflowed
        )
    }
}

/// The newest tick each loop service has answered, and when that answer
/// was drained (wall clock): what the launcher's liveness watch reads.
#[derive(Debug, Default, Clone)]
pub struct Answers {
    pub setpoint: Option<(u64, Instant)>,
    pub estimate: Option<(u64, Instant)>,
    pub attitude_command: Option<(u64, Instant)>,
    /// Actuator commands, by MPC instance id.
    pub actuator: BTreeMap<u32, (u64, Instant)>,
    /// When the topics were last read to the end: a silence is measured up
    /// to then, so that a launcher held up after reading (a slow disk, a
    /// starved CPU) does not blame a service for its own delay.
    pub read_at: Option<Instant>,
}

fn advance(slot: &mut Option<(u64, Instant)>, tick: u64) {
    if slot.is_none_or(|(t, _)| tick > t) {
        *slot = Some((tick, Instant::now()));
    }
}

/// The telemetry CSV. Rows are formatted into memory and written whole, one
/// write per pass: a launcher killed at any moment leaves only complete rows
/// on disk (a CSV writer straight on the file flushes when its buffer is
/// full, mid-row).
struct TelemetryFile {
    file: File,
    /// The header line is written before the first row.
    has_header: bool,
}

impl TelemetryFile {
    fn write_rows(&mut self, rows: &[TelemetryRow]) -> Result<()> {
        use std::io::Write as _;
        if rows.is_empty() {
            return Ok(());
        }
        let mut w = csv::WriterBuilder::new()
            .has_headers(!self.has_header)
            .from_writer(Vec::new());
        for r in rows {
            w.serialize(r).context("cannot write telemetry")?;
        }
        let bytes = w.into_inner().context("cannot write telemetry")?;
        self.file
            .write_all(&bytes)
            .context("cannot write telemetry")?;
        self.has_header = true;
        Ok(())
    }
}

/// Compute times (µs) and message count of one publishing process.
#[derive(Debug, Default, Clone)]
pub struct ProcessTiming {
    pub compute_us: Vec<f64>,
    pub messages: u64,
}

/// What the recorder tells the plant of its progress.
struct Progress {
    outbox: Outbox<RecorderProgress>,
    /// Newest true state drained.
    newest: Option<u64>,
    sent: Option<u64>,
}

impl Progress {
    /// After a drain: every message of the ticks before the newest true
    /// state is in, as the plant sends state k + 1 only once tick k's
    /// answers are in, and a drain reads the true states first. Sent only
    /// when it got further.
    fn report(&mut self) -> Result<()> {
        let Some(done) = self.newest.and_then(|t| t.checked_sub(1)) else {
            return Ok(());
        };
        if self.sent.is_some_and(|s| s >= done) {
            return Ok(());
        }
        self.sent = Some(done);
        self.outbox.send(RecorderProgress { tick: done })
    }
}

/// Where every message goes, and the subscriptions only the file needs.
struct Recording<S> {
    sink: S,
    loop_topics: Option<LoopTopics>,
}

/// The loop topics only a recording file reads (a reader that follows the
/// flight has no ports for them).
struct LoopTopics {
    ticks: Subscription<Tick>,
    sensor: Subscription<SensorReading>,
}

pub struct Recorder<S = FlightRecording> {
    /// Control ticks of the flight.
    ticks: u64,
    recording: Option<Recording<S>>,
    truth: Subscription<TrueState>,
    setpoints: Subscription<Setpoint>,
    attitude: Subscription<AttitudeCommand>,
    estimates: Subscription<StateEstimate>,
    parameters: Subscription<ParameterEstimate>,
    actuators: Subscription<ActuatorCommand>,
    parts: BTreeMap<u64, Parts>,
    /// `None` for a reader that only follows the flight (`quadmpc serve`).
    writer: Option<TelemetryFile>,
    /// `None` for such a reader too: the loop never waits for it.
    progress: Option<Progress>,
    pub rows: Vec<TelemetryRow>,
    next_row: u64,
    held: Parts,
    pub gaps: Gaps,
    /// By publisher pid.
    pub timing: BTreeMap<u32, ProcessTiming>,
    pub latest: Option<TrueState>,
    pub answers: Answers,
    /// Per row: from the plant's publish to the flying MPC's answer, µs.
    pub answer_latency_us: Vec<f64>,
    /// The first [`MAX_LATE_TICKS`] missed ticks, with their hops.
    pub late_ticks: Vec<LateTick>,
}

/// The part if it came, else the last one that did (counted as a gap).
fn hold<T: Copy + Default>(held: &mut Option<T>, got: Option<T>, gaps: &mut u64) -> T {
    match got {
        Some(v) => *held = Some(v),
        None => *gaps += 1,
    }
    held.unwrap_or_default()
}

/// A subscription to a topic the graph table says is recorded.
fn recorded<T: Message>(node: &Node<Ipc>, topic: &Topic) -> Result<Subscription<T>> {
    if !graph::RECORDED.contains(topic) {
        anyhow::bail!(
            "{} is not among the graph table's recorded topics",
            topic.name
        );
    }
    Subscription::open(node, topic, RECORDER_BUFFER)
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

impl Recorder {
    /// Records a flight of `ticks` control ticks into `csv_path`, and
    /// every message into `recording`.
    pub fn open(
        node: &Node<Ipc>,
        csv_path: &Path,
        ticks: u64,
        recording: Option<FlightRecording>,
    ) -> Result<Self> {
        let file = File::create(csv_path)
            .with_context(|| format!("cannot create {}", csv_path.display()))?;
        let mut recorder = Self::with_writer(
            node,
            Some(TelemetryFile {
                file,
                has_header: false,
            }),
            ticks,
        )?;
        recorder.progress = Some(Progress {
            outbox: Outbox::open(node, &RECORDER_PROGRESS)?,
            newest: None,
            sent: None,
        });
        recorder.recording = recording
            .map(|sink| {
                Ok::<_, anyhow::Error>(Recording {
                    sink,
                    loop_topics: Some(LoopTopics {
                        ticks: recorded(node, &TICK)?,
                        sensor: recorded(node, &SENSOR)?,
                    }),
                })
            })
            .transpose()?;
        Ok(recorder)
    }

    /// Records a message that has no tick of its own (a status report, a
    /// command of the launcher), sent at `sent_ns`.
    pub fn record_untimed<M: Recorded>(&mut self, m: &M, sent_ns: u64) -> Result<()> {
        match &mut self.recording {
            Some(r) => r.sink.untimed(m, sent_ns),
            None => Ok(()),
        }
    }

    /// Makes what is recorded so far readable in the file.
    pub fn flush_recording(&mut self) -> Result<()> {
        match &mut self.recording {
            Some(r) => r.sink.flush(),
            None => Ok(()),
        }
    }

    /// Ends the recording with the flight's event records.
    pub fn finish_recording(&mut self, events: &[EventRecord]) -> Result<Option<RecordingSummary>> {
        let lost = self.lost();
        self.recording
            .take()
            .map(|r| r.sink.finish(events, &lost))
            .transpose()
    }
}

impl<S: Sink> Recorder<S> {
    /// Assembles rows into [`Self::rows`] without writing a file, for a
    /// flight of any length, and hands every message to `sink`.
    pub fn following(node: &Node<Ipc>, sink: Option<S>) -> Result<Self> {
        let mut recorder = Self::with_writer(node, None, u64::MAX)?;
        recorder.recording = sink.map(|sink| Recording {
            sink,
            loop_topics: None,
        });
        Ok(recorder)
    }

    fn with_writer(node: &Node<Ipc>, writer: Option<TelemetryFile>, ticks: u64) -> Result<Self> {
        Ok(Self {
            ticks,
            recording: None,
            truth: recorded(node, &TRUE_STATE)?,
            setpoints: recorded(node, &SETPOINT)?,
            attitude: recorded(node, &ATTITUDE_COMMAND)?,
            estimates: recorded(node, &ESTIMATE)?,
            parameters: recorded(node, &PARAMETERS)?,
            actuators: recorded(node, &ACTUATOR_COMMAND)?,
            parts: BTreeMap::new(),
            writer,
            progress: None,
            rows: Vec::new(),
            next_row: 0,
            held: Parts::default(),
            gaps: Gaps::default(),
            timing: BTreeMap::new(),
            latest: None,
            answers: Answers::default(),
            answer_latency_us: Vec::new(),
            late_ticks: Vec::new(),
        })
    }

    /// Counts an answer to one of the flight's ticks. The plant's state
    /// after the last tick is answered too, but no interval follows it, and
    /// whether those answers come before the stop is a race: not counted,
    /// so a flight's counts do not depend on it.
    fn count_answer(&mut self, stamp: &Stamp) {
        if stamp.tick < self.ticks {
            self.count(stamp.pid, stamp.compute_ns);
        }
    }

    fn count(&mut self, pid: u32, compute_ns: u64) {
        let t = self.timing.entry(pid).or_default();
        t.messages += 1;
        t.compute_us.push(us(compute_ns));
    }

    /// Takes everything that has arrived. The true state goes first: what
    /// the plant waited for before publishing it is then already queued on
    /// the other topics.
    pub fn drain(&mut self) -> Result<()> {
        while let Some((m, sent)) = self.truth.receive_sent()? {
            if let Some(p) = &mut self.progress {
                p.newest = p.newest.max(Some(m.stamp.tick));
            }
            if let Some(r) = &mut self.recording {
                r.sink.true_state(&m, sent)?;
            }
            if !self.fit(&m) {
                continue;
            }
            // The plant's first state has no interval behind it to time.
            if m.stamp.tick > 0 {
                self.count(m.stamp.pid, m.stamp.compute_ns);
            }
            if self.latest.is_none_or(|l| m.stamp.tick >= l.stamp.tick) {
                self.latest = Some(m);
            }
            let part = self.parts.entry(m.stamp.tick).or_default();
            part.truth = Some(m);
            part.sent.truth = sent;
        }
        if let Some(Recording {
            sink,
            loop_topics: Some(l),
        }) = &mut self.recording
        {
            while let Some((m, sent)) = l.ticks.receive_sent()? {
                sink.ticked(&m, m.stamp.sim_time_s, sent)?;
            }
            while let Some((m, sent)) = l.sensor.receive_sent()? {
                sink.ticked(&m, m.stamp.sim_time_s, sent)?;
            }
        }
        while let Some((m, sent)) = self.setpoints.receive_sent()? {
            if let Some(r) = &mut self.recording {
                r.sink.setpoint(&m, sent)?;
            }
            if self.fit(&m) {
                self.count_answer(&m.stamp);
                advance(&mut self.answers.setpoint, m.stamp.tick);
                let part = self.parts.entry(m.stamp.tick).or_default();
                part.setpoint = Some(m);
                part.sent.setpoint = sent;
            }
        }
        while let Some((m, sent)) = self.attitude.receive_sent()? {
            self.record(&m, &m.stamp, sent)?;
            if self.fit(&m) {
                self.count_answer(&m.stamp);
                advance(&mut self.answers.attitude_command, m.stamp.tick);
                let part = self.parts.entry(m.stamp.tick).or_default();
                part.attitude = Some(m);
                part.sent.attitude = sent;
            }
        }
        while let Some((m, sent)) = self.estimates.receive_sent()? {
            self.record(&m, &m.stamp, sent)?;
            if self.fit(&m) {
                self.count_answer(&m.stamp);
                advance(&mut self.answers.estimate, m.stamp.tick);
                let part = self.parts.entry(m.stamp.tick).or_default();
                part.estimate = Some(m);
                part.sent.estimate = sent;
            }
        }
        // The estimator's second answer: its compute is counted with the estimate.
        while let Some((m, sent)) = self.parameters.receive_sent()? {
            self.record(&m, &m.stamp, sent)?;
            if self.fit(&m) {
                self.parts.entry(m.stamp.tick).or_default().parameters = Some(m);
            }
        }
        while let Some((m, sent)) = self.actuators.receive_sent()? {
            self.record(&m, &m.stamp, sent)?;
            // Id 0 is the plant's own fallback, which publishes no commands.
            if self.fit(&m) && m.controller_id != 0 {
                self.count_answer(&m.stamp);
                let mut slot = self.answers.actuator.get(&m.controller_id).copied();
                advance(&mut slot, m.stamp.tick);
                self.answers
                    .actuator
                    .extend(slot.map(|s| (m.controller_id, s)));
                let part = self.parts.entry(m.stamp.tick).or_default();
                part.actuators.push(m);
                part.sent.actuators.push((m.controller_id, sent));
            }
        }
        self.gaps.overflowed = self.lost().values().sum();
        self.answers.read_at = Some(Instant::now());
        match &mut self.progress {
            Some(p) => p.report(),
            None => Ok(()),
        }
    }

    /// Samples overwritten unread in the recorder's buffers, by topic.
    fn lost(&self) -> BTreeMap<String, u64> {
        let mut lost = BTreeMap::from([
            (TRUE_STATE.name.to_string(), self.truth.lost()),
            (SETPOINT.name.to_string(), self.setpoints.lost()),
            (ATTITUDE_COMMAND.name.to_string(), self.attitude.lost()),
            (ESTIMATE.name.to_string(), self.estimates.lost()),
            (PARAMETERS.name.to_string(), self.parameters.lost()),
            (ACTUATOR_COMMAND.name.to_string(), self.actuators.lost()),
        ]);
        if let Some(l) = self.recording.as_ref().and_then(|r| r.loop_topics.as_ref()) {
            lost.insert(TICK.name.to_string(), l.ticks.lost());
            lost.insert(SENSOR.name.to_string(), l.sensor.lost());
        }
        lost
    }

    fn record<M: Recorded>(&mut self, m: &M, stamp: &Stamp, sent_ns: u64) -> Result<()> {
        match &mut self.recording {
            Some(r) => r.sink.ticked(m, stamp.sim_time_s, sent_ns),
            None => Ok(()),
        }
    }

    /// The recorder checks what it receives like every service: a message
    /// with a non-finite number is dropped from the telemetry (and counted);
    /// the recording keeps it, as it came.
    fn fit(&mut self, m: &impl Finite) -> bool {
        let ok = m.first_non_finite().is_none();
        self.gaps.rejected += u64::from(!ok);
        ok
    }

    /// Writes every row whose tick is complete: the plant has published
    /// the next state (with the command applied after tick k) and is
    /// `SLACK_TICKS` ahead. With `end`, every row that can still be made.
    pub fn emit(&mut self, names: &BTreeMap<u32, ControllerKind>, end: bool) -> Result<()> {
        let Some(newest) = self.latest.map(|l| l.stamp.tick) else {
            return Ok(());
        };
        let ahead = if end { 1 } else { SLACK_TICKS };
        let first_new = self.rows.len();
        while self.next_row + ahead <= newest {
            let k = self.next_row;
            self.next_row += 1;
            let parts = self.parts.remove(&k).unwrap_or_default();
            match (parts.truth, self.parts.get(&(k + 1)).and_then(|p| p.truth)) {
                (Some(truth), Some(after)) => {
                    self.time_tick(k, &truth, &parts, &after);
                    let row = self.row(&truth, &parts, &after, names);
                    self.rows.push(row);
                }
                _ => self.gaps.lost_ticks += 1,
            }
        }
        // Answers for ticks already written came late and were not applied either.
        self.parts = self.parts.split_off(&self.next_row);
        if let Some(w) = &mut self.writer {
            w.write_rows(&self.rows[first_new..])?;
        }
        Ok(())
    }

    /// The chain's latency of tick k, and where a missed tick's time went.
    fn time_tick(&mut self, k: u64, truth: &TrueState, parts: &Parts, after: &TrueState) {
        let flew = after.active_controller;
        let hops = parts.sent.hops_ms((flew != 0).then_some(flew));
        if flew != 0
            && let Some(ns) = parts
                .sent
                .actuators
                .iter()
                .find(|(id, _)| *id == flew)
                .map(|(_, ns)| ns.saturating_sub(parts.sent.truth))
        {
            self.answer_latency_us.push(ns as f64 / 1000.0);
        }
        let missed_here = after.missed_ticks > truth.missed_ticks;
        if !missed_here || self.late_ticks.len() >= MAX_LATE_TICKS {
            return;
        }
        let silent = hops.iter().position(Option::is_none);
        let slowest = hops
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.unwrap_or(0.0).total_cmp(&b.1.unwrap_or(0.0)))
            .map_or(0, |(i, _)| i);
        self.late_ticks.push(LateTick {
            tick: k,
            t_s: truth.stamp.sim_time_s,
            service: graph::chain()
                .nth(silent.unwrap_or(slowest))
                .map_or("", |n| n.service.name())
                .to_string(),
            hops_ms: hops,
        });
    }

    fn row(
        &mut self,
        truth: &TrueState,
        parts: &Parts,
        after: &TrueState,
        names: &BTreeMap<u32, ControllerKind>,
    ) -> TelemetryRow {
        let (held, gaps) = (&mut self.held, &mut self.gaps);
        let sp = hold(&mut held.setpoint, parts.setpoint, &mut gaps.setpoint);
        let cmd = hold(
            &mut held.attitude,
            parts.attitude,
            &mut gaps.attitude_command,
        );
        let est = hold(&mut held.estimate, parts.estimate, &mut gaps.estimate);
        let parameters = hold(&mut held.parameters, parts.parameters, &mut gaps.parameters);
        let flew = after.active_controller;
        let answer = parts.actuators.iter().find(|a| a.controller_id == flew);
        // A reader that did not start the processes learns kinds from their answers.
        let controller = names
            .get(&flew)
            .copied()
            .or_else(|| answer.and_then(|a| ControllerKind::from_u32(a.controller_kind)))
            .unwrap_or(ControllerKind::FallbackPd);
        TickMessages {
            truth,
            after,
            setpoint: &sp,
            attitude: &cmd,
            estimate: &est,
            parameters: &parameters,
            answer,
        }
        .row(controller)
    }
}

/// The messages row k of the telemetry is made of.
pub struct TickMessages<'a> {
    /// The plant's state at tick k.
    pub truth: &'a TrueState,
    /// Its state at tick k + 1: who flew over tick k, and what it applied.
    pub after: &'a TrueState,
    pub setpoint: &'a Setpoint,
    pub attitude: &'a AttitudeCommand,
    pub estimate: &'a StateEstimate,
    pub parameters: &'a ParameterEstimate,
    /// The answer of the MPC that flew (none when the fallback did).
    pub answer: Option<&'a ActuatorCommand>,
}

impl TickMessages<'_> {
    /// The row, `controller` having flown.
    pub fn row(&self, controller: ControllerKind) -> TelemetryRow {
        let (truth, after, answer) = (self.truth, self.after, self.answer);
        TelemetryRow {
            tick: truth.stamp.tick,
            t_s: truth.stamp.sim_time_s,
            controller: controller.name().to_string(),
            controller_id: after.active_controller,
            missed_ticks: after.missed_ticks,
            solver_iterations: answer.map_or(0, |a| a.iterations),
            solve_status: answer.map_or(0, |a| a.status),
            trajectory_us: us(self.setpoint.stamp.compute_ns),
            position_pid_us: us(self.attitude.stamp.compute_ns),
            attitude_mpc_us: answer.map_or(0.0, |a| us(a.stamp.compute_ns)),
            plant_us: us(after.stamp.compute_ns),
            estimator_us: us(self.estimate.stamp.compute_ns),
            ..TelemetryRow::signals(
                self.setpoint,
                self.attitude,
                &truth.state,
                self.estimate,
                after.applied,
                after.state.rotor_rpm,
            )
            .with_parameters(self.parameters)
            .with_command(answer.map_or(after.applied, |a| a.u))
            .with_trace(&truth.attitude_trace)
        }
    }
}
