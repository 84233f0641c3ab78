//! `position-pid`: the outer loop (quadmpc_control::position). Pairs each
//! tick's setpoint with its state estimate and answers with thrust and
//! attitude references.

use anyhow::Result;
use clap::Parser;
use quadmpc_control::position::PositionController;
use quadmpc_services::topic::{Inbox, Outbox};
use quadmpc_services::{GraphArgs, Service, exit, timed};
use shared_types::services::{ATTITUDE_COMMAND, ESTIMATE, LOOP_BUFFER, SETPOINT};
use shared_types::{AttitudeCommand, ServiceKind, Setpoint, StateEstimate};
use std::process::ExitCode;

const KIND: ServiceKind = ServiceKind::PositionPid;

/// Position loop of the quadmpc process graph.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    graph: GraphArgs,
}

fn main() -> ExitCode {
    exit(KIND, run(&Args::parse()))
}

fn run(args: &Args) -> Result<()> {
    let mut svc = Service::start(KIND, &args.graph, 0)?;
    let mut position = PositionController::new(
        &svc.plan.position_gains,
        &svc.scenario.position,
        svc.plan.position_feedforward,
        &svc.scenario.vehicle,
        svc.plan.mpc.ts_s,
    )?;
    let setpoints = Inbox::<Setpoint>::open(&svc.node, &SETPOINT, LOOP_BUFFER)?;
    let estimates = Inbox::<StateEstimate>::open(&svc.node, &ESTIMATE, LOOP_BUFFER)?;
    let out = Outbox::<AttitudeCommand>::open(&svc.node, &ATTITUDE_COMMAND)?;
    svc.answer_pairs(&setpoints, &estimates, |_, sp, est| {
        let (mut cmd, ns) = timed(|| position.step(&sp, &est));
        cmd.stamp.compute_ns = ns;
        out.send(cmd)
    })
}
