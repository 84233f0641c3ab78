//! `attitude-mpc`: one attitude controller instance (LMPC, FBL+LMPC, NMPC
//! or adaptive FBL+LMPC, from quadmpc_control::build) answering each
//! attitude command + state estimate pair with U1..U4, tagged with its
//! instance id; the latest parameter estimate of the tick goes to the
//! controller first (only the adaptive one uses it). Several instances
//! may run at once (shadow mode during a swap); the plant applies only the
//! active one's commands.

use anyhow::{Result, bail};
use clap::Parser;
use quadmpc_services::checks::Rejection;
use quadmpc_services::{GraphArgs, Service, exit, timed};
use shared_types::services::{ACTUATOR_COMMAND, ATTITUDE_COMMAND, ESTIMATE, PARAMETERS};
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControllerKind, Finite, ParameterEstimate, ServiceKind,
    StateEstimate,
};
use std::process::ExitCode;

const KIND: ServiceKind = ServiceKind::AttitudeMpc;

/// Attitude MPC of the quadmpc process graph.
#[derive(Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    graph: GraphArgs,
    /// Which controller to run: lmpc, fbl-lmpc, nmpc or adaptive-fbl-lmpc.
    #[arg(long)]
    controller: ControllerKind,
    /// Instance id tagged on every command (>= 1; 0 is the plant's fallback).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    id: u32,
}

fn main() -> ExitCode {
    exit(KIND, run(&Args::parse()))
}

fn run(args: &Args) -> Result<()> {
    if args.controller == ControllerKind::FallbackPd {
        bail!(
            "--controller fallback-pd: the fallback runs inside the plant; choose one of: {}",
            ControllerKind::mpc_names()
        );
    }
    let mut svc = Service::start(KIND, &args.graph, args.id)?;
    let mut controller = quadmpc_control::for_flight(&svc.plan, args.controller)?;
    let commands = svc.inbox::<AttitudeCommand>(&ATTITUDE_COMMAND)?;
    let estimates = svc.inbox::<StateEstimate>(&ESTIMATE)?;
    let mut parameters = svc.context::<ParameterEstimate>(&PARAMETERS)?;
    let out = svc.outbox::<ActuatorCommand>(&ACTUATOR_COMMAND)?;
    // The position loop's command for tick k is computed from estimate k.
    svc.answer_pairs(&commands, &estimates, |svc, cmd, est| {
        let p = parameters.at(est.stamp.tick, |why| svc.reject(why))?;
        let (y, ns) = timed(|| {
            if let Some(p) = p {
                controller.set_parameters(&p);
            }
            controller.step(&cmd, &est)
        });
        let mut stamp = est.stamp;
        stamp.compute_ns = ns;
        stamp.pid = shared_types::messages::process_id();
        let answer = ActuatorCommand {
            stamp,
            controller_id: args.id,
            controller_kind: args.controller as u32,
            u: y.u,
            status: y.status as u32,
            iterations: y.iterations,
        };
        // Never publish what the plant would have to reject.
        match answer.first_non_finite() {
            None => out.send(answer),
            Some(field) => svc.reject(&Rejection::NonFinite {
                topic: ACTUATOR_COMMAND.name,
                tick: stamp.tick,
                field,
            }),
        }
    })
}
