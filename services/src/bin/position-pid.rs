//! `position-pid`: the outer loop (quadmpc_control::position). Pairs each
//! tick's setpoint with its state estimate and answers with thrust and
//! attitude references.

use anyhow::Result;
use clap::Parser;
use quadmpc_control::position::PositionController;
use quadmpc_services::checks::{InputCheck, Join};
use quadmpc_services::event_loop::{self, Next};
use quadmpc_services::topic::{Inbox, Outbox};
use quadmpc_services::{GraphArgs, Service, exit, stop_requested, timed};
use shared_types::services::{ATTITUDE_COMMAND, ESTIMATE, LOOP_BUFFER, SETPOINT};
use shared_types::{AttitudeCommand, ServiceKind, ServiceState, Setpoint, StateEstimate};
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
    let control = svc.control()?;
    svc.report(ServiceState::Ready, 0, 0)?;

    let (mut check_sp, mut check_est) = (
        InputCheck::new(SETPOINT.name),
        InputCheck::new(ESTIMATE.name),
    );
    let mut join = Join::<Setpoint, StateEstimate>::default();
    let (mut seq, mut last_tick) = (0, 0);
    event_loop::run(
        &[
            setpoints.listener(),
            estimates.listener(),
            control.listener(),
        ],
        || {
            while let Some(sp) = setpoints.receive()? {
                match check_sp.check(&sp) {
                    Ok(()) => join.put_a(sp),
                    Err(why) => svc.reject(&why)?,
                }
            }
            while let Some(e) = estimates.receive()? {
                match check_est.check(&e) {
                    Ok(()) => join.put_b(e),
                    Err(why) => svc.reject(&why)?,
                }
            }
            if let Some((sp, est)) = join.take() {
                let (mut cmd, ns) = timed(|| position.step(&sp, &est));
                cmd.stamp.compute_ns = ns;
                out.send(cmd)?;
                last_tick = sp.stamp.tick;
            }
            Ok(if stop_requested(&control, &mut seq)? {
                Next::Done
            } else {
                Next::Wait
            })
        },
    )?;
    svc.report(ServiceState::Done, last_tick, 0)
}
