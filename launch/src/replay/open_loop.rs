//! Open-loop replay: one service binary fed a flight's recorded inputs.
//!
//! The harness stands in for the rest of the graph, in a namespace of its
//! own: for each recorded tick it publishes that tick's inputs in the order
//! the graph sends them (the parameter estimate before the state estimate,
//! as the estimator does), waits for the service's answer, and goes on. The
//! service runs as in a flight (`plans/NNNN.json`, its own process), so
//! what it answers is what it would have answered then.

use super::Flight;
use super::compare::{self, Untimed};
use crate::graph::{Binaries, Graph};
use crate::recording::Recorded;
use anyhow::{Context, Result, bail};
use iceoryx2::prelude::Node;
use quadmpc_services::event_loop::{self, Next};
use quadmpc_services::namespace;
use quadmpc_services::topic::{Inbox, Ipc, Message, Outbox};
use shared_types::services::{
    ACTUATOR_COMMAND, ATTITUDE_COMMAND, CONTROL, ESTIMATE, LOOP_BUFFER, PARAMETERS,
    RECORDER_BUFFER, SENSOR, SETPOINT, STATUS, Topic,
};
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControlMessage, ControllerKind, LoopControl,
    ParameterEstimate, SensorReading, ServiceKind, ServiceState, ServiceStatus, Setpoint,
    StateEstimate,
};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Longest the service may take to start, or to answer one tick (an NMPC's
/// first solve on a loaded machine included).
const ANSWER_TIMEOUT: Duration = Duration::from_secs(30);

pub fn main(
    flight: &Flight,
    service: ServiceKind,
    controller: Option<ControllerKind>,
    id: Option<u32>,
) -> Result<()> {
    if controller.is_some() && service != ServiceKind::AttitudeMpc {
        bail!("--controller is for --service attitude-mpc");
    }
    if id.is_some() && service != ServiceKind::AttitudeMpc {
        bail!("--id is for --service attitude-mpc");
    }
    if flight.recording.truncated {
        eprintln!(
            "warning: {} ends early (its launcher stopped mid-flight): replaying what it holds",
            flight.recording.path.display()
        );
    }
    match service {
        ServiceKind::AttitudeMpc => attitude_mpc(flight, controller, id),
        ServiceKind::PositionPid => position_pid(flight),
        ServiceKind::Estimator => estimator(flight),
        ServiceKind::Trajectory | ServiceKind::Plant => bail!(
            "--service takes attitude-mpc, position-pid or estimator: the trajectory's only input is the clock, and the plant is the loop itself (re-fly the flight with --verify)"
        ),
    }
}

/// A recorded channel by tick; a tick recorded twice is not a recording
/// this replay understands.
fn by_tick<M: Recorded + Untimed>(
    flight: &Flight,
    keep: impl Fn(&M) -> bool,
) -> Result<BTreeMap<u64, M>> {
    let mut out = BTreeMap::new();
    for m in flight.recording.all::<M>()?.into_iter().filter(|m| keep(m)) {
        let tick = m.order().0;
        if out.insert(tick, m).is_some() {
            bail!(
                "{} holds two messages of tick {tick} on {}",
                flight.recording.path.display(),
                M::TOPIC
            );
        }
    }
    Ok(out)
}

/// The recorded answers to replay: all of them, or of a recording cut short,
/// those up to the first tick whose inputs it lost.
fn replayable<M>(
    flight: &Flight,
    mut recorded: BTreeMap<u64, M>,
    has_inputs: impl Fn(u64) -> bool,
) -> BTreeMap<u64, M> {
    if flight.recording.truncated
        && let Some(&cut) = recorded.keys().find(|&&k| !has_inputs(k))
    {
        recorded.split_off(&cut);
        eprintln!(
            "warning: replaying ticks before {cut} only: the recording lost the inputs of the later ones"
        );
    }
    recorded
}

fn input<'a, M>(inputs: &'a BTreeMap<u64, M>, tick: u64, topic: &Topic) -> Result<&'a M> {
    inputs
        .get(&tick)
        .with_context(|| format!("the recording has no {} of tick {tick}", topic.name))
}

fn attitude_mpc(
    flight: &Flight,
    controller: Option<ControllerKind>,
    id: Option<u32>,
) -> Result<()> {
    let recorded_all = flight.recording.all::<ActuatorCommand>()?;
    let id = id.unwrap_or(1);
    let Some(first) = recorded_all.iter().find(|a| a.controller_id == id) else {
        let ids: std::collections::BTreeSet<u32> =
            recorded_all.iter().map(|a| a.controller_id).collect();
        bail!("the flight has no answers of MPC instance {id}; its instances: {ids:?}");
    };
    let flew = ControllerKind::from_u32(first.controller_kind).with_context(|| {
        format!(
            "instance {id} has an unknown controller kind {}",
            first.controller_kind
        )
    })?;
    let kind = controller.unwrap_or(flew);
    if !ControllerKind::MPC.contains(&kind) {
        bail!(
            "--controller {}: not an MPC; choose one of: {}",
            kind.name(),
            ControllerKind::mpc_names()
        );
    }
    let Some(settings) = flight.plan.settings_for(kind) else {
        bail!("the flight's plan has no settings for {}", kind.name());
    };
    if (settings.ts_s - flight.plan.ts_s()).abs() > 1e-12 {
        bail!(
            "{} runs at Ts = {} s, the flight at {} s: its answers cannot be set against the recorded ticks",
            kind.name(),
            settings.ts_s,
            flight.plan.ts_s()
        );
    }
    let commands = by_tick::<AttitudeCommand>(flight, |_| true)?;
    let estimates = by_tick::<StateEstimate>(flight, |_| true)?;
    let parameters = by_tick::<ParameterEstimate>(flight, |_| true)?;
    let recorded = replayable(
        flight,
        by_tick::<ActuatorCommand>(flight, |a| a.controller_id == id)?,
        |k| commands.contains_key(&k) && estimates.contains_key(&k),
    );
    let h = Harness::start(flight, ServiceKind::AttitudeMpc, Some((kind, id)))?;
    // The position loop's command for tick k is computed from estimate k:
    // the estimate goes first.
    let replayed = h.replay_pair(
        recorded.keys().copied(),
        &parameters,
        (&estimates, &ESTIMATE),
        (&commands, &ATTITUDE_COMMAND),
        &ACTUATOR_COMMAND,
    )?;
    let recorded: Vec<ActuatorCommand> = recorded.into_values().collect();
    let what = format!("attitude-mpc ({} #{id})", kind.name());
    if kind == flew {
        return same(&what, &recorded, &replayed);
    }
    crate::say!(
        "{what} replayed on the inputs {} #{id} answered ({}):",
        flew.name(),
        crate::count(recorded.len(), "tick")
    );
    print_differences(flew, kind, &recorded, &replayed);
    Ok(())
}

fn position_pid(flight: &Flight) -> Result<()> {
    let setpoints = by_tick::<Setpoint>(flight, |_| true)?;
    let estimates = by_tick::<StateEstimate>(flight, |_| true)?;
    let parameters = by_tick::<ParameterEstimate>(flight, |_| true)?;
    let recorded = replayable(flight, by_tick::<AttitudeCommand>(flight, |_| true)?, |k| {
        setpoints.contains_key(&k) && estimates.contains_key(&k)
    });
    let h = Harness::start(flight, ServiceKind::PositionPid, None)?;
    let replayed = h.replay_pair(
        recorded.keys().copied(),
        &parameters,
        (&setpoints, &SETPOINT),
        (&estimates, &ESTIMATE),
        &ATTITUDE_COMMAND,
    )?;
    same(
        "position-pid",
        &recorded.into_values().collect::<Vec<_>>(),
        &replayed,
    )
}

fn estimator(flight: &Flight) -> Result<()> {
    let readings = by_tick::<SensorReading>(flight, |_| true)?;
    let mut recorded_parameters = by_tick::<ParameterEstimate>(flight, |_| true)?;
    let recorded = replayable(flight, by_tick::<StateEstimate>(flight, |_| true)?, |k| {
        readings.contains_key(&k) && recorded_parameters.contains_key(&k)
    });
    // The parameter estimates of the ticks replayed.
    recorded_parameters.retain(|k, _| recorded.contains_key(k));
    let mut h = Harness::start(flight, ServiceKind::Estimator, None)?;
    let to_readings = h.outbox::<SensorReading>(&SENSOR)?;
    let estimates = h.inbox::<StateEstimate>(&ESTIMATE)?;
    let parameters = h.inbox::<ParameterEstimate>(&PARAMETERS)?;
    h.wait_ready()?;
    let (mut replayed, mut replayed_parameters) = (Vec::new(), Vec::new());
    for &tick in recorded.keys() {
        to_readings.send(*input(&readings, tick, &SENSOR)?)?;
        // The estimator sends the parameters first: they are in once the estimate is.
        replayed.push(h.answer(&estimates, tick)?);
        replayed_parameters.push(h.answer(&parameters, tick)?);
    }
    h.stop()?;
    same(
        "estimator (state estimate)",
        &recorded.into_values().collect::<Vec<_>>(),
        &replayed,
    )?;
    same(
        "estimator (parameter estimate)",
        &recorded_parameters.into_values().collect::<Vec<_>>(),
        &replayed_parameters,
    )
}

/// The same service and build must answer as recorded, to the bit.
fn same<M: Untimed + std::fmt::Debug>(what: &str, recorded: &[M], replayed: &[M]) -> Result<()> {
    let untimed = |ms: &[M]| ms.iter().map(Untimed::untimed).collect::<Vec<_>>();
    let (count, first) = compare::differences(&untimed(recorded), &untimed(replayed));
    match first {
        None => {
            crate::say!(
                "{what}: {} replayed, identical to the recording (every field but compute time and pid)",
                crate::count(replayed.len(), "answer")
            );
            Ok(())
        }
        Some(d) => bail!(
            "{what}: {count} of {} answers differ from the recording; the first, answer {}:\n  recorded: {}\n  replayed: {}",
            recorded.len(),
            d.index,
            d.expected.unwrap_or_else(|| "nothing".into()),
            d.got.unwrap_or_else(|| "nothing".into())
        ),
    }
}

fn print_differences(
    flew: ControllerKind,
    kind: ControllerKind,
    recorded: &[ActuatorCommand],
    replayed: &[ActuatorCommand],
) {
    const INPUTS: [&str; 4] = [
        "U1 thrust, N",
        "U2 roll torque, N·m",
        "U3 pitch torque, N·m",
        "U4 yaw torque, N·m",
    ];
    crate::say!(
        "{:<22} {:>12} {:>12} {:>10}",
        "",
        "max |Δ|",
        "RMS Δ",
        "at t, s"
    );
    for (i, name) in INPUTS.iter().enumerate() {
        let deltas: Vec<(f64, f64)> = recorded
            .iter()
            .zip(replayed)
            .map(|(a, b)| ((b.u[i] - a.u[i]).abs(), a.stamp.sim_time_s))
            .collect();
        let (max, at) = deltas
            .iter()
            .copied()
            .fold((0.0, 0.0), |m, d| if d.0 > m.0 { d } else { m });
        let rms =
            (deltas.iter().map(|d| d.0 * d.0).sum::<f64>() / deltas.len().max(1) as f64).sqrt();
        crate::say!("{name:<22} {max:>12.4e} {rms:>12.4e} {at:>10.2}");
    }
    let solve = |ms: &[ActuatorCommand]| {
        quadmpc_metrics::percentiles(
            &ms.iter()
                .map(|m| m.stamp.compute_ns as f64 / 1e3)
                .collect::<Vec<_>>(),
        )
    };
    let (a, b) = (solve(recorded), solve(replayed));
    crate::say!(
        "compute per tick, µs (median / p99): {} recorded {:.1} / {:.1}, {} here {:.1} / {:.1}",
        flew.name(),
        a.median,
        a.p99,
        kind.name(),
        b.median,
        b.p99
    );
    let iterations = |ms: &[ActuatorCommand]| {
        ms.iter().map(|m| f64::from(m.iterations)).sum::<f64>() / ms.len().max(1) as f64
    };
    crate::say!(
        "solver iterations per tick (mean): {} {:.2}, {} {:.2}",
        flew.name(),
        iterations(recorded),
        kind.name(),
        iterations(replayed)
    );
}

/// The replayed service, its namespace and the harness's own ports.
struct Harness {
    // Dropped first: the ports, then the node, then the graph (which
    // kills what is left and removes the namespace).
    status: Inbox<ServiceStatus>,
    control: Outbox<ControlMessage>,
    node: Node<Ipc>,
    graph: Graph,
    grace: Duration,
}

impl Harness {
    fn start(
        flight: &Flight,
        kind: ServiceKind,
        mpc: Option<(ControllerKind, u32)>,
    ) -> Result<Self> {
        let namespace = format!("q{}replay", std::process::id());
        let bins = Binaries::locate()?;
        let logs = flight
            .run
            .join("logs")
            .join("replay")
            .join(shared_types::outputs::flight_stem(&flight.name));
        let mut graph = Graph::new(&namespace, &bins, &flight.plan_file, &logs, None)?;
        // The harness creates the topics before the service opens them.
        let node = namespace::node(&namespace, "replay")?;
        let status = Inbox::open(&node, &STATUS, RECORDER_BUFFER)?;
        let control = Outbox::open(&node, &CONTROL)?;
        if let Some((_, id)) = mpc {
            graph.number_mpcs_from(id);
        }
        graph.spawn(kind, mpc.map(|(k, _)| k))?;
        Ok(Self {
            status,
            control,
            node,
            graph,
            grace: Duration::from_millis(flight.plan.graph.stop_grace_ms),
        })
    }

    /// Feeds a service that answers pairs (position loop, attitude MPC)
    /// each of `ticks`: the tick's parameter estimate if there is one, then
    /// its two inputs in this order; returns its answers on `answers`.
    fn replay_pair<A: Message, B: Message, T: Message + Untimed>(
        mut self,
        ticks: impl Iterator<Item = u64>,
        parameters: &BTreeMap<u64, ParameterEstimate>,
        (first, first_topic): (&BTreeMap<u64, A>, &Topic),
        (second, second_topic): (&BTreeMap<u64, B>, &Topic),
        answers: &Topic,
    ) -> Result<Vec<T>> {
        let to_parameters = self.outbox::<ParameterEstimate>(&PARAMETERS)?;
        let to_first = self.outbox::<A>(first_topic)?;
        let to_second = self.outbox::<B>(second_topic)?;
        let answers = self.inbox::<T>(answers)?;
        self.wait_ready()?;
        let mut replayed = Vec::new();
        for tick in ticks {
            if let Some(p) = parameters.get(&tick) {
                to_parameters.send(*p)?;
            }
            to_first.send(*input(first, tick, first_topic)?)?;
            to_second.send(*input(second, tick, second_topic)?)?;
            replayed.push(self.answer(&answers, tick)?);
        }
        self.stop()?;
        Ok(replayed)
    }

    fn outbox<T: Message>(&self, topic: &Topic) -> Result<Outbox<T>> {
        Outbox::open(&self.node, topic)
    }

    fn inbox<T: Message>(&self, topic: &Topic) -> Result<Inbox<T>> {
        Inbox::open(&self.node, topic, LOOP_BUFFER)
    }

    fn wait_ready(&mut self) -> Result<()> {
        let until = Instant::now() + ANSWER_TIMEOUT;
        let pid = self.graph.procs[0].pid;
        let status = &self.status;
        let mut ready = false;
        let mut failure = None;
        event_loop::run(&[status.listener()], || {
            while let Some(s) = status.receive()? {
                ready |= s.pid == pid && s.state == ServiceState::Ready as u32;
            }
            if ready {
                return Ok(Next::Done);
            }
            if let Err(e) = alive(&mut self.graph, until, "report ready") {
                failure = Some(e);
                return Ok(Next::Done);
            }
            Ok(Next::WaitUntil(
                (Instant::now() + Duration::from_millis(20)).min(until),
            ))
        })?;
        failure.map_or(Ok(()), Err)
    }

    /// The service's answer of `tick` on `inbox`.
    fn answer<T: Message + Untimed>(&mut self, inbox: &Inbox<T>, tick: u64) -> Result<T> {
        let until = Instant::now() + ANSWER_TIMEOUT;
        let mut got = None;
        let mut failure = None;
        event_loop::run(&[inbox.listener()], || {
            while let Some(m) = inbox.receive()? {
                if m.order().0 == tick {
                    got = Some(m);
                }
            }
            if got.is_some() {
                return Ok(Next::Done);
            }
            if let Err(e) = alive(&mut self.graph, until, &format!("answer tick {tick}")) {
                failure = Some(e);
                return Ok(Next::Done);
            }
            Ok(Next::WaitUntil(
                (Instant::now() + Duration::from_millis(20)).min(until),
            ))
        })?;
        match (got, failure) {
            (Some(m), _) => Ok(m),
            (None, Some(e)) => Err(e),
            (None, None) => bail!("the replay was interrupted"),
        }
    }

    /// Asks the service to stop and waits for it.
    fn stop(&mut self) -> Result<()> {
        self.control.send(ControlMessage {
            seq: 1,
            command: LoopControl::Stop as u32,
            _reserved: 0,
            at_tick: 0,
        })?;
        let forced = self.graph.shutdown(self.grace);
        if !forced.is_empty() {
            bail!("had to stop {} by signal", forced.join(", "));
        }
        Ok(())
    }
}

/// Fails with the service's last words if it has exited, or once `until`
/// has passed without it doing `what`.
fn alive(graph: &mut Graph, until: Instant, what: &str) -> Result<()> {
    graph.reap();
    let p = &graph.procs[0];
    if let Some(status) = &p.exit {
        bail!(
            "{} {} before it did {what}; its log ({}):\n{}",
            p.label(),
            crate::graph::describe_exit(status),
            p.log.display(),
            graph.log_tail(0, 10)
        );
    }
    if Instant::now() > until {
        bail!(
            "{} did not {what} within {} s",
            p.label(),
            ANSWER_TIMEOUT.as_secs()
        );
    }
    Ok(())
}
