//! `position-pid`: the outer loop (quadmpc_control::position). Pairs each
//! tick's setpoint with its state estimate and answers with thrust and
//! attitude references.

use anyhow::Result;
use quadmpc_control::position::PositionController;
use quadmpc_services::{GraphArgs, Service, timed};
use shared_types::services::{ATTITUDE_COMMAND, ESTIMATE, SETPOINT};
use shared_types::{AttitudeCommand, ServiceKind, Setpoint, StateEstimate};
use std::process::ExitCode;

const KIND: ServiceKind = ServiceKind::PositionPid;

fn main() -> ExitCode {
    quadmpc_services::serve(KIND, "Position loop of the quadmpc process graph", run)
}

fn run(args: &GraphArgs) -> Result<()> {
    let mut svc = Service::start(KIND, args, 0)?;
    let mut position = PositionController::for_flight(&svc.plan)?;
    let setpoints = svc.inbox::<Setpoint>(&SETPOINT)?;
    let estimates = svc.inbox::<StateEstimate>(&ESTIMATE)?;
    let out = svc.outbox::<AttitudeCommand>(&ATTITUDE_COMMAND)?;
    svc.answer_pairs(&setpoints, &estimates, |_, sp, est| {
        let (mut cmd, ns) = timed(|| position.step(&sp, &est));
        cmd.stamp.compute_ns = ns;
        out.send(cmd)
    })
}
