//! `position-pid`: the outer loop (quadmpc_control::position). Pairs each
//! tick's setpoint with its state estimate and answers with thrust and
//! attitude references.

use anyhow::Result;
use quadmpc_control::position::PositionController;
use quadmpc_services::topic::{Inbox, Outbox};
use quadmpc_services::{GraphArgs, PairWake, Service, timed};
use shared_types::services::{ATTITUDE_COMMAND, ESTIMATE, LOOP_BUFFER, SETPOINT};
use shared_types::{AttitudeCommand, ServiceKind, Setpoint, StateEstimate};
use std::process::ExitCode;

const KIND: ServiceKind = ServiceKind::PositionPid;

fn main() -> ExitCode {
    quadmpc_services::serve(KIND, "Position loop of the quadmpc process graph", run)
}

fn run(args: &GraphArgs) -> Result<()> {
    let mut svc = Service::start(KIND, args, 0)?;
    let mut position = PositionController::for_flight(&svc.plan)?;
    let setpoints = Inbox::<Setpoint>::open(&svc.node, &SETPOINT, LOOP_BUFFER)?;
    let estimates = Inbox::<StateEstimate>::open(&svc.node, &ESTIMATE, LOOP_BUFFER)?;
    let out = Outbox::<AttitudeCommand>::open(&svc.node, &ATTITUDE_COMMAND)?;
    svc.answer_pairs(&setpoints, &estimates, PairWake::Either, |_, sp, est| {
        let (mut cmd, ns) = timed(|| position.step(&sp, &est));
        cmd.stamp.compute_ns = ns;
        out.send(cmd)
    })
}
