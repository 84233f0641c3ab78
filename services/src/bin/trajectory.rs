//! `trajectory`: answers each tick of the plant with the reference setpoint
//! (quadmpc_trajectory::Reference).

use anyhow::Result;
use quadmpc_services::checks::InputCheck;
use quadmpc_services::event_loop::{self, Next};
use quadmpc_services::topic::{Inbox, Outbox};
use quadmpc_services::{GraphArgs, Service, stop_requested, timed};
use quadmpc_trajectory::Reference;
use shared_types::services::{LOOP_BUFFER, SETPOINT, TICK};
use shared_types::{ServiceKind, ServiceState, Setpoint, Tick};
use std::process::ExitCode;

const KIND: ServiceKind = ServiceKind::Trajectory;

fn main() -> ExitCode {
    quadmpc_services::serve(
        KIND,
        "Reference generator of the quadmpc process graph",
        run,
    )
}

fn run(args: &GraphArgs) -> Result<()> {
    let mut svc = Service::start(KIND, args, 0)?;
    let reference = Reference::new(&svc.plan, &svc.scenario)?;
    let ticks = Inbox::<Tick>::open(&svc.node, &TICK, LOOP_BUFFER)?;
    let setpoints = Outbox::<Setpoint>::open(&svc.node, &SETPOINT)?;
    let control = svc.control()?;
    svc.report(ServiceState::Ready, 0, 0)?;

    let mut check = InputCheck::new(TICK.name);
    let (mut seq, mut last_tick) = (0, 0);
    event_loop::run(&[ticks.listener(), control.listener()], || {
        while let Some(tick) = ticks.receive()? {
            if let Err(why) = check.check(&tick) {
                svc.reject(&why)?;
                continue;
            }
            let (mut sp, ns) = timed(|| reference.setpoint(tick.stamp.tick, tick.stamp.sim_time_s));
            sp.stamp.compute_ns = ns;
            setpoints.send(sp)?;
            last_tick = tick.stamp.tick;
        }
        svc.count_lost(ticks.lost(), last_tick)?;
        Ok(if stop_requested(&control, &mut seq)? {
            Next::Done
        } else {
            Next::Wait
        })
    })?;
    svc.report(ServiceState::Done, last_tick, 0)
}
