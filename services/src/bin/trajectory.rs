//! `trajectory`: answers each tick of the plant with the reference setpoint
//! (quadmpc_trajectory::Reference).

use anyhow::Result;
use quadmpc_services::{GraphArgs, Service, timed};
use quadmpc_trajectory::Reference;
use shared_types::services::{SETPOINT, TICK};
use shared_types::{ServiceKind, Setpoint, Tick};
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
    let reference = Reference::new(&svc.plan)?;
    let ticks = svc.inbox::<Tick>(&TICK)?;
    let setpoints = svc.outbox::<Setpoint>(&SETPOINT)?;
    svc.answer_each(&ticks, |_, tick| {
        let (mut sp, ns) = timed(|| reference.setpoint(tick.stamp.tick, tick.stamp.sim_time_s));
        sp.stamp.compute_ns = ns;
        setpoints.send(sp)
    })
}
