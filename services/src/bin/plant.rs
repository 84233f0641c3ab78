//! `plant`: the simulated vehicle and the clock of the graph. Each tick k it
//! publishes TrueState(k), SensorReading(k) and Tick(k), collects the active
//! controller's ActuatorCommand(k) (and the pending one's during a
//! handover), applies it over one sample with zero-order hold, and
//! publishes tick k+1. When the MPC does not answer in time the plant's own
//! fallback flies, on its own sensor readings and the last attitude command
//! from the position loop. In lock-step it keeps within a window of the
//! launcher's recorder, whose progress it reads.
//!
//! The parts are in `quadmpc_services::plant`: the clock (lock-step or
//! real-time, held ticks), the arbiter (whose answer counts), the fallback
//! and the physics; this shell wires them to the ports.

use anyhow::Result;
use quadmpc_services::authority::FALLBACK_ID;
use quadmpc_services::event_loop::{self, Next};
use quadmpc_services::plant::arbiter::{Arbiter, Verdict};
use quadmpc_services::plant::clock::{Action, Clock};
use quadmpc_services::plant::fallback::Fallback;
use quadmpc_services::plant::physics::Physics;
use quadmpc_services::topic::{Inbox, Outbox};
use quadmpc_services::{GraphArgs, Service, new_controls};
use shared_types::services::{
    ACTUATOR_COMMAND, ATTITUDE_COMMAND, HANDOVER, RECORDER_PROGRESS, SENSOR, TICK, TRUE_STATE,
};
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControlMessage, Handover, LoopControl, RecorderProgress,
    SensorReading, ServiceKind, ServiceState, Stamp, Tick, TrueState,
};
use std::process::ExitCode;
use std::time::Instant;

const KIND: ServiceKind = ServiceKind::Plant;

fn main() -> ExitCode {
    quadmpc_services::serve(
        KIND,
        "Vehicle simulation and clock of the quadmpc process graph",
        run,
    )
}

struct Inputs {
    commands: Inbox<ActuatorCommand>,
    attitude: Inbox<AttitudeCommand>,
    handovers: Inbox<Handover>,
    recorder: Inbox<RecorderProgress>,
    control: Inbox<ControlMessage>,
}

struct Outputs {
    tick: Outbox<Tick>,
    state: Outbox<TrueState>,
    sensor: Outbox<SensorReading>,
}

struct Loop {
    svc: Service,
    out: Outputs,
    clock: Clock,
    arbiter: Arbiter,
    fallback: Fallback,
    physics: Physics,
    control_seq: u64,
}

fn run(args: &GraphArgs) -> Result<()> {
    let svc = Service::start(KIND, args, 0)?;
    let plan = svc.plan.clone();
    let fallback = Fallback::for_flight(&plan)?;
    let out = Outputs {
        tick: svc.outbox(&TICK)?,
        state: svc.outbox(&TRUE_STATE)?,
        sensor: svc.outbox(&SENSOR)?,
    };
    let inputs = Inputs {
        commands: svc.inbox(&ACTUATOR_COMMAND)?,
        attitude: svc.inbox(&ATTITUDE_COMMAND)?,
        handovers: svc.inbox(&HANDOVER)?,
        recorder: svc.inbox(&RECORDER_PROGRESS)?,
        control: svc.control()?,
    };
    svc.report(ServiceState::Ready, 0, 0)?;
    let mut lp = Loop {
        out,
        clock: Clock::for_flight(&plan),
        arbiter: Arbiter::for_flight(&plan),
        fallback,
        physics: Physics::for_flight(&plan),
        control_seq: 0,
        svc,
    };
    let listeners = [
        inputs.commands.listener(),
        inputs.attitude.listener(),
        inputs.handovers.listener(),
        inputs.recorder.listener(),
        inputs.control.listener(),
    ];
    const ATTITUDE: usize = 1;
    const RECORDER: usize = 3;
    event_loop::run_watching(&listeners, |watched| {
        lp.receive(&inputs)?;
        if let Some(done) = lp.obey(&inputs.control)? {
            return Ok(done);
        }
        let next = lp.advance();
        // An MPC's answer comes after the attitude command it answers, so
        // the command need wake the plant only while the fallback flies.
        watched[ATTITUDE] = lp.arbiter.active() == FALLBACK_ID;
        // The recorder reports every supervision pass: a wake-up only
        // while the clock waits for it.
        watched[RECORDER] = lp.clock.is_behind_recorder();
        next
    })?;
    Ok(())
}

impl Loop {
    /// Takes everything pending on the loop's inputs but the launcher's.
    fn receive(&mut self, inputs: &Inputs) -> Result<()> {
        while let Some(h) = inputs.handovers.receive()? {
            let from = self.clock.first_unpublished();
            if let Err(why) = self.arbiter.handover(&h, from) {
                self.svc.reject(&why)?;
            }
        }
        while let Some(c) = inputs.attitude.receive()? {
            if let Err(why) = self.fallback.take(c) {
                self.svc.reject(&why)?;
            }
        }
        while let Some(c) = inputs.commands.receive()? {
            if let Err(why) = self.arbiter.take(c, self.clock.collecting()) {
                self.svc.reject(&why)?;
            }
        }
        while let Some(p) = inputs.recorder.receive()? {
            self.clock.recorded(p.tick);
        }
        // Progress overwritten unread is not a loss: only the newest counts.
        let lost = inputs.commands.lost() + inputs.attitude.lost() + inputs.handovers.lost();
        self.svc
            .count_lost(lost, self.clock.collecting().unwrap_or(0))
    }

    /// Follows the launcher's new commands; `Some` when it said Stop.
    fn obey(&mut self, control: &Inbox<ControlMessage>) -> Result<Option<Next>> {
        for (command, message) in new_controls(control, &mut self.control_seq)? {
            match command {
                LoopControl::Stop => {
                    if let Some(k) = self.clock.in_flight() {
                        self.finish(ServiceState::Done, k)?;
                    }
                    return Ok(Some(Next::Done));
                }
                LoopControl::Go => {
                    let now = Instant::now();
                    if self.clock.is_idle() {
                        self.arbiter.start(now);
                    }
                    if let Some(action) = self.clock.go(now) {
                        self.act(action)?;
                    }
                }
                LoopControl::Hold => self.clock.hold_before(message.at_tick),
            }
        }
        Ok(None)
    }

    /// Does what the clock asks until it waits.
    fn advance(&mut self) -> Result<Next> {
        loop {
            let now = Instant::now();
            let action = self
                .clock
                .poll(now, |k| self.arbiter.complete(k, self.fallback.ready(k)));
            match action {
                Action::Wait(None) => return Ok(Next::Wait),
                Action::Wait(Some(at)) => return Ok(Next::WaitUntil(at)),
                action => self.act(action)?,
            }
        }
    }

    fn act(&mut self, action: Action) -> Result<()> {
        match action {
            Action::Publish(k) => self.publish(k),
            Action::Held(k) => self.svc.report(ServiceState::Held, k, 0),
            Action::Conclude(k) => {
                self.conclude(k)?;
                let diverged = self.physics.diverged();
                match self.clock.concluded(k, diverged, Instant::now()) {
                    Some(next) => self.act(next),
                    None => Ok(()),
                }
            }
            Action::Wait(_) => Ok(()),
        }
    }

    /// Decides what flies over tick k's interval and integrates it.
    fn conclude(&mut self, k: u64) -> Result<()> {
        let ready = self.fallback.ready(k);
        let u = match self.arbiter.conclude(k, Instant::now(), ready) {
            Verdict::Apply(u) => u,
            Verdict::Hold => self.physics.held(),
            Verdict::Fallback => self.fallback.fly(),
            Verdict::FellBack(id) => {
                eprintln!("plant: tick {k}: no command from controller {id}: the fallback flies");
                self.fallback.fly()
            }
        };
        self.physics.fly(k, u)?;
        if let Some(d) = self.physics.divergence() {
            eprintln!("quadmpc-diagnosis: plant: tick {}: {d}", k + 1);
        }
        Ok(())
    }

    fn publish(&mut self, k: u64) -> Result<()> {
        let t = self.clock.time(k);
        let state = self.physics.state();
        let mut stamp = Stamp::new(k, t);
        stamp.compute_ns = self.physics.plant_ns();
        self.out.state.send(TrueState {
            stamp,
            state,
            applied: self.physics.applied(),
            active_controller: self.arbiter.active(),
            fallback: self.arbiter.flew_fallback() as u32,
            missed_ticks: self.arbiter.missed(),
            attitude_trace: self.physics.trace(),
        })?;
        let reading = self.physics.measure(k, t, &state);
        self.fallback.observe(&reading);
        self.out.sensor.send(reading)?;
        let diverged = self.physics.diverged();
        let last = self.clock.is_last(k, diverged);
        self.out.tick.send(Tick {
            stamp: Stamp::new(k, t),
            last: last as u32,
            _reserved: 0,
        })?;
        if !last {
            self.clock.published(k, Instant::now());
            return Ok(());
        }
        let end = if diverged {
            ServiceState::Diverged
        } else {
            ServiceState::Done
        };
        self.finish(end, k)
    }

    /// Reports the end of the flight; the process stays until Stop so the
    /// launcher can read everything it published.
    fn finish(&mut self, state: ServiceState, tick: u64) -> Result<()> {
        let wall_ns = self.clock.finish(Instant::now());
        self.svc.report(state, tick, wall_ns)
    }
}
