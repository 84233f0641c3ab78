//! `position-pid`: the outer loop (quadmpc_control::position). Pairs each
//! tick's setpoint with its state estimate and answers with thrust and
//! attitude references; in a flight that starts with the adaptive
//! controller the thrust is for the estimated mass (the latest parameter
//! estimate of the tick).

use anyhow::Result;
use quadmpc_control::position::PositionController;
use quadmpc_services::{GraphArgs, Service, timed};
use shared_types::services::{ATTITUDE_COMMAND, ESTIMATE, PARAMETERS, SETPOINT};
use shared_types::{AttitudeCommand, ParameterEstimate, ServiceKind, Setpoint, StateEstimate};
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
    let mut parameters = svc.context::<ParameterEstimate>(&PARAMETERS)?;
    let uses_mass = quadmpc_control::position_uses_parameter_estimate(svc.plan.controller);
    let out = svc.outbox::<AttitudeCommand>(&ATTITUDE_COMMAND)?;
    svc.answer_pairs(&setpoints, &estimates, |svc, sp, est| {
        let p = parameters.at(est.stamp.tick, |why| svc.reject(why))?;
        let (mut cmd, ns) = timed(|| {
            if let Some(p) = p.filter(|_| uses_mass) {
                position.set_mass(p.mass_kg);
            }
            position.step(&sp, &est)
        });
        cmd.stamp.compute_ns = ns;
        out.send(cmd)
    })
}
