//! `plant`: the simulated vehicle (quadmpc_model::Plant + Sensors) and the
//! clock of the graph. Each tick k it publishes TrueState(k),
//! SensorReading(k) and Tick(k), collects the active controller's
//! ActuatorCommand(k) (and the pending one's during a handover), applies it
//! over one sample with zero-order hold, and publishes tick k+1.
//!
//! - Lock-step (default): the next tick follows as soon as the answer is
//!   there; a wall-clock wait of `graph.tick_timeout_ms` without it is a
//!   missed tick and the plant's own fallback controller flies from then on.
//!   The launcher may hold the clock before a tick (`LoopControl::Hold`)
//!   while it applies a scenario event, so events land on the same tick on
//!   any machine.
//! - Real-time: ticks are paced by the wall clock; an answer that is not
//!   there by the next tick is a missed tick and the last command is held;
//!   after `tick_timeout_ms` of silence the fallback flies.
//!
//! The fallback (quadmpc_control, `fallback-pd`) acts on the plant's own
//! sensor readings and the last attitude command from the position loop.

use anyhow::{Result, bail};
use quadmpc_control::AttitudeController;
use quadmpc_estimator::Estimator;
use quadmpc_model::{Plant, Sensors, check_envelope};
use quadmpc_services::authority::{Authority, FALLBACK_ID};
use quadmpc_services::checks::{InputCheck, Rejection};
use quadmpc_services::event_loop::{self, Next};
use quadmpc_services::topic::{Inbox, Outbox};
use quadmpc_services::{GraphArgs, Service, new_controls, timed};
use shared_types::scenario::LoopMode;
use shared_types::services::{
    ACTUATOR_COMMAND, ATTITUDE_COMMAND, HANDOVER, LOOP_BUFFER, SENSOR, TICK, TRUE_STATE,
};
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControllerKind, Handover, LoopControl, SensorReading,
    ServiceKind, ServiceState, Stamp, StateEstimate, Tick, TrueState,
};
use std::collections::BTreeMap;
use std::process::ExitCode;
use std::time::{Duration, Instant};

const KIND: ServiceKind = ServiceKind::Plant;

fn main() -> ExitCode {
    quadmpc_services::serve(
        KIND,
        "Vehicle simulation and clock of the quadmpc process graph",
        run,
    )
}

#[derive(Debug, Clone, Copy)]
enum Phase {
    /// Ports open, waiting for the launcher's Go.
    Idle,
    /// Tick k published; collecting its answers until `deadline`.
    Collect { k: u64, deadline: Instant },
    /// Real-time: tick k is due at `at`.
    Pace { k: u64, at: Instant },
    /// Lock-step: tick k is held back until the launcher's Go.
    Held { k: u64 },
    /// The flight is over (last tick, divergence or Stop): wait for Stop.
    Finished,
}

struct Loop {
    svc: Service,
    plant: Plant,
    sensors: Sensors,
    fallback: Box<dyn AttitudeController>,
    /// What the fallback sees: the plant's own sensor readings, passed
    /// through (truth mode), independent of the estimator service.
    estimator: Estimator,
    estimate: StateEstimate,
    authority: Authority,
    /// First tick whose answer the pending instance is waited for.
    pending_from: u64,
    ts: f64,
    ticks: u64,
    real_time: bool,
    timeout: Duration,
    /// Answers for the tick being collected, one per controller instance
    /// (at most the topic's publishers, so the reserved room never grows:
    /// no allocation per tick).
    answers: Vec<ActuatorCommand>,
    command_checks: BTreeMap<u32, InputCheck>,
    attitude_check: InputCheck,
    attitude_cmd: Option<AttitudeCommand>,
    reading: SensorReading,
    /// Command held over the current interval and what the rotors made of it.
    held: [f64; 4],
    applied: [f64; 4],
    plant_ns: u64,
    missed: u64,
    /// Real-time: when the active controller last answered on time.
    last_on_time: Instant,
    flew_fallback: bool,
    diverged: bool,
    /// Lock-step: hold the clock before this tick (the launcher applies an event).
    hold_at: Option<u64>,
    /// Wall time spent held: not part of the loop's throughput.
    held_time: (Option<Instant>, Duration),
    started: Option<Instant>,
    phase: Phase,
    control_seq: u64,
}

fn run(args: &GraphArgs) -> Result<()> {
    let svc = Service::start(KIND, args, 0)?;
    let plan = svc.plan.clone();
    let fallback = quadmpc_control::for_flight(&plan, ControllerKind::FallbackPd)?;
    let tick_out = Outbox::<Tick>::open(&svc.node, &TICK)?;
    let state_out = Outbox::<TrueState>::open(&svc.node, &TRUE_STATE)?;
    let sensor_out = Outbox::<SensorReading>::open(&svc.node, &SENSOR)?;
    let commands = Inbox::<ActuatorCommand>::open(&svc.node, &ACTUATOR_COMMAND, LOOP_BUFFER)?;
    let attitude = Inbox::<AttitudeCommand>::open(&svc.node, &ATTITUDE_COMMAND, LOOP_BUFFER)?;
    let handovers = Inbox::<Handover>::open(&svc.node, &HANDOVER, LOOP_BUFFER)?;
    let control = svc.control()?;
    svc.report(ServiceState::Ready, 0, 0)?;

    let mut lp = Loop {
        plant: Plant::for_flight(&plan),
        sensors: Sensors::for_flight(&plan),
        fallback,
        estimator: Estimator::truth_for_flight(&plan)?,
        estimate: StateEstimate::default(),
        authority: Authority::new(),
        pending_from: 0,
        ts: plan.ts_s(),
        ticks: plan.ticks(),
        real_time: plan.graph.mode == LoopMode::RealTime,
        timeout: Duration::from_secs_f64(plan.graph.tick_timeout_ms / 1000.0),
        answers: Vec::with_capacity(ACTUATOR_COMMAND.max_publishers),
        command_checks: BTreeMap::new(),
        attitude_check: InputCheck::new(ATTITUDE_COMMAND.name),
        attitude_cmd: None,
        reading: SensorReading::default(),
        held: [0.0; 4],
        applied: [0.0; 4],
        plant_ns: 0,
        missed: 0,
        last_on_time: Instant::now(),
        flew_fallback: false,
        diverged: false,
        hold_at: None,
        held_time: (None, Duration::ZERO),
        started: None,
        phase: Phase::Idle,
        control_seq: 0,
        svc,
    };
    let listeners = [
        commands.listener(),
        attitude.listener(),
        handovers.listener(),
        control.listener(),
    ];
    const ATTITUDE: usize = 1;
    event_loop::run_watching(&listeners, |watched| {
        while let Some(h) = handovers.receive()? {
            let before = lp.authority.pending();
            if let Err(why) = lp.authority.request(&h) {
                lp.svc.reject(&why)?;
            }
            if lp.authority.pending() != before {
                // The new instance subscribed before this request was sent,
                // so it answers every tick published from now on.
                lp.pending_from = match lp.phase {
                    Phase::Collect { k, .. } => k + 1,
                    Phase::Pace { k, .. } | Phase::Held { k } => k,
                    Phase::Idle | Phase::Finished => 0,
                };
            }
        }
        while let Some(c) = attitude.receive()? {
            lp.take_attitude_command(c)?;
        }
        while let Some(c) = commands.receive()? {
            lp.take_answer(c)?;
        }
        let lost = commands.lost() + attitude.lost() + handovers.lost();
        lp.svc.count_lost(lost, lp.current_tick().unwrap_or(0))?;
        for (command, message) in new_controls(&control, &mut lp.control_seq)? {
            match (command, lp.phase) {
                (LoopControl::Stop, phase) => {
                    if let Phase::Collect { k, .. } | Phase::Pace { k, .. } | Phase::Held { k } =
                        phase
                    {
                        lp.finish(ServiceState::Done, k)?;
                    }
                    return Ok(Next::Done);
                }
                (LoopControl::Go, Phase::Idle) => {
                    let now = Instant::now();
                    lp.started = Some(now);
                    lp.last_on_time = now;
                    lp.next_tick(0, &tick_out, &state_out, &sensor_out)?;
                }
                (LoopControl::Go, Phase::Held { k }) => {
                    // Only the hold just served: a later one may have come with this Go.
                    lp.hold_at = lp.hold_at.filter(|h| *h > k);
                    if let Some(since) = lp.held_time.0.take() {
                        lp.held_time.1 += since.elapsed();
                    }
                    lp.publish(k, &tick_out, &state_out, &sensor_out)?;
                }
                // Real-time: the wall clock cannot be held.
                (LoopControl::Hold, _) if !lp.real_time => lp.hold_at = Some(message.at_tick),
                _ => {}
            }
        }
        let next = lp.advance(&tick_out, &state_out, &sensor_out);
        // An MPC's answer comes after the attitude command it answers, so
        // the command need wake the plant only while the fallback flies.
        watched[ATTITUDE] = lp.authority.active() == FALLBACK_ID;
        next
    })?;
    Ok(())
}

impl Loop {
    fn current_tick(&self) -> Option<u64> {
        match self.phase {
            Phase::Collect { k, .. } => Some(k),
            _ => None,
        }
    }

    fn take_attitude_command(&mut self, c: AttitudeCommand) -> Result<()> {
        if let Err(why) = self.attitude_check.check(&c) {
            return self.svc.reject(&why);
        }
        self.attitude_cmd = Some(c);
        Ok(())
    }

    fn take_answer(&mut self, c: ActuatorCommand) -> Result<()> {
        if c.controller_id == FALLBACK_ID {
            return self
                .svc
                .reject(&Rejection::ReservedControllerId { tick: c.stamp.tick });
        }
        let check = self
            .command_checks
            .entry(c.controller_id)
            .or_insert_with(|| InputCheck::new(ACTUATOR_COMMAND.name));
        if let Err(why) = check.check(&c) {
            return self.svc.reject(&why);
        }
        let current = self.current_tick();
        match current {
            Some(k) if c.stamp.tick == k => {
                match self
                    .answers
                    .iter_mut()
                    .find(|a| a.controller_id == c.controller_id)
                {
                    Some(a) => *a = c,
                    None => self.answers.push(c),
                }
            }
            Some(k) if c.stamp.tick > k => {
                return self.svc.reject(&Rejection::FromTheFuture {
                    topic: ACTUATOR_COMMAND.name,
                    tick: c.stamp.tick,
                    current: k,
                });
            }
            // Late (already counted as missed) or between ticks: not applied.
            _ => {}
        }
        Ok(())
    }

    /// The answer of controller instance `id` for the tick being collected.
    fn answer(&self, id: u32) -> Option<ActuatorCommand> {
        self.answers.iter().find(|a| a.controller_id == id).copied()
    }

    /// Every answer tick k waits for has come.
    fn complete(&self, k: u64) -> bool {
        let active = self.authority.active();
        let active_in = if active == FALLBACK_ID {
            self.attitude_cmd.is_some_and(|c| c.stamp.tick == k)
        } else {
            self.answer(active).is_some()
        };
        active_in
            && self
                .authority
                .pending()
                .is_none_or(|p| k < self.pending_from || self.answer(p.to).is_some())
    }

    fn advance(
        &mut self,
        tick_out: &Outbox<Tick>,
        state_out: &Outbox<TrueState>,
        sensor_out: &Outbox<SensorReading>,
    ) -> Result<Next> {
        loop {
            match self.phase {
                Phase::Idle | Phase::Finished | Phase::Held { .. } => return Ok(Next::Wait),
                Phase::Collect { k, deadline } => {
                    if !self.complete(k) && Instant::now() < deadline {
                        return Ok(Next::WaitUntil(deadline));
                    }
                    self.diverged = !self.conclude(k)?;
                    if self.real_time && !self.diverged {
                        self.phase = Phase::Pace {
                            k: k + 1,
                            at: self.due(k + 1),
                        };
                    } else {
                        self.next_tick(k + 1, tick_out, state_out, sensor_out)?;
                    }
                }
                Phase::Pace { k, at } => {
                    if Instant::now() < at {
                        return Ok(Next::WaitUntil(at));
                    }
                    self.publish(k, tick_out, state_out, sensor_out)?;
                }
            }
        }
    }

    /// Wall-clock time tick k is due in real-time mode.
    fn due(&self, k: u64) -> Instant {
        self.started.unwrap_or_else(Instant::now) + Duration::from_secs_f64(k as f64 * self.ts)
    }

    /// Decides what flies over tick k's interval and integrates it. Returns
    /// `false` when the vehicle left the flight envelope.
    fn conclude(&mut self, k: u64) -> Result<bool> {
        let now = Instant::now();
        if let Some(p) = self.authority.pending().filter(|_| k >= self.pending_from) {
            let on_time = self.answer(p.to).is_some();
            self.authority.pending_answered(on_time);
        }
        let active = self.authority.active();
        let answer = self.answer(active);
        let u = match (active, answer) {
            (FALLBACK_ID, _) => {
                if self.attitude_cmd.is_none_or(|c| c.stamp.tick != k) {
                    self.missed += 1;
                }
                self.fly_fallback()
            }
            (_, Some(a)) => {
                self.last_on_time = now;
                a.u
            }
            (id, None) => {
                self.missed += 1;
                if !self.real_time || now.duration_since(self.last_on_time) >= self.timeout {
                    eprintln!(
                        "plant: tick {k}: no command from controller {id}: the fallback flies"
                    );
                    self.authority.fall_back();
                    self.fly_fallback()
                } else {
                    self.held
                }
            }
        };
        self.flew_fallback = self.authority.active() == FALLBACK_ID;
        self.answers.clear();
        if u.iter().any(|v| !v.is_finite()) {
            bail!("tick {k}: non-finite command {u:?} (this is a bug: inputs are checked)");
        }
        self.held = u;
        let (applied, ns) = timed(|| self.plant.advance(u, self.ts));
        self.applied = applied;
        self.plant_ns = ns;
        if let Err(d) = check_envelope(&self.plant.state(), self.plant_is_attitude_only()) {
            eprintln!("quadmpc-diagnosis: plant: tick {}: {d}", k + 1);
            return Ok(false);
        }
        Ok(true)
    }

    fn plant_is_attitude_only(&self) -> bool {
        self.svc.plan.is_attitude_only()
    }

    /// The fallback on the plant's own sensor reading and the last attitude
    /// command; with no attitude command yet it levels the vehicle at hover
    /// thrust, holding its yaw.
    fn fly_fallback(&mut self) -> [f64; 4] {
        let cmd = self.attitude_cmd.unwrap_or(AttitudeCommand {
            stamp: self.reading.stamp,
            thrust: self.svc.plan.vehicle.weight_n(),
            roll: 0.0,
            pitch: 0.0,
            yaw: self.reading.attitude[2],
        });
        self.fallback.step(&cmd, &self.estimate).u
    }

    /// Publishes tick k, unless the launcher asked to hold the clock before it.
    fn next_tick(
        &mut self,
        k: u64,
        tick_out: &Outbox<Tick>,
        state_out: &Outbox<TrueState>,
        sensor_out: &Outbox<SensorReading>,
    ) -> Result<()> {
        if self.hold_at.is_some_and(|h| h <= k) && !self.diverged && k < self.ticks {
            self.phase = Phase::Held { k };
            self.held_time.0 = Some(Instant::now());
            return self.svc.report(ServiceState::Held, k, 0);
        }
        self.publish(k, tick_out, state_out, sensor_out)
    }

    fn publish(
        &mut self,
        k: u64,
        tick_out: &Outbox<Tick>,
        state_out: &Outbox<TrueState>,
        sensor_out: &Outbox<SensorReading>,
    ) -> Result<()> {
        let t = k as f64 * self.ts;
        let state = self.plant.state();
        let mut stamp = Stamp::new(k, t);
        stamp.compute_ns = self.plant_ns;
        state_out.send(TrueState {
            stamp,
            state,
            applied: self.applied,
            active_controller: self.authority.active(),
            fallback: self.flew_fallback as u32,
            missed_ticks: self.missed,
        })?;
        let (mut reading, ns) = timed(|| self.sensors.measure(k, t, &state, self.applied));
        reading.stamp.compute_ns = ns;
        self.reading = reading;
        self.estimate = self.estimator.step(&reading);
        sensor_out.send(reading)?;
        let last = k >= self.ticks || self.diverged;
        tick_out.send(Tick {
            stamp: Stamp::new(k, t),
            last: last as u32,
            _reserved: 0,
        })?;
        if last {
            let end = if self.diverged {
                ServiceState::Diverged
            } else {
                ServiceState::Done
            };
            self.finish(end, k)?;
        } else {
            let deadline = if self.real_time {
                self.due(k + 1)
            } else {
                Instant::now() + self.timeout
            };
            self.phase = Phase::Collect { k, deadline };
        }
        Ok(())
    }

    /// Reports the end of the flight; the process stays until Stop so the
    /// launcher can read everything it published.
    fn finish(&mut self, state: ServiceState, tick: u64) -> Result<()> {
        let wall_ns = self.started.map_or(0, |s| {
            s.elapsed().saturating_sub(self.held_time.1).as_nanos() as u64
        });
        self.phase = Phase::Finished;
        self.svc.report(state, tick, wall_ns)
    }
}
