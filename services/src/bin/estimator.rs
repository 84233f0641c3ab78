//! `estimator`: turns each sensor reading into the state estimate the
//! controllers act on (quadmpc_estimator: steady-state Kalman filter or
//! truth pass-through), echoing the applied command (bumpless swaps), and
//! into the online estimate of mass and inertia
//! (quadmpc_estimator::parameters).

use anyhow::Result;
use quadmpc_estimator::Estimator;
use quadmpc_estimator::parameters::ParameterEstimator;
use quadmpc_services::{GraphArgs, Service, timed};
use shared_types::services::{ESTIMATE, PARAMETERS, SENSOR};
use shared_types::{ParameterEstimate, SensorReading, ServiceKind, StateEstimate};
use std::process::ExitCode;

const KIND: ServiceKind = ServiceKind::Estimator;

fn main() -> ExitCode {
    quadmpc_services::serve(KIND, "State estimator of the quadmpc process graph", run)
}

fn run(args: &GraphArgs) -> Result<()> {
    let mut svc = Service::start(KIND, args, 0)?;
    let mut estimator = Estimator::for_flight(&svc.plan)?;
    let mut parameters = ParameterEstimator::for_flight(&svc.plan)?;
    let readings = svc.inbox::<SensorReading>(&SENSOR)?;
    let out = svc.outbox::<StateEstimate>(&ESTIMATE)?;
    let parameters_out = svc.outbox::<ParameterEstimate>(&PARAMETERS)?;
    svc.answer_each(&readings, |_, r| {
        let ((mut est, mut p), ns) = timed(|| {
            let est = estimator.step(&r);
            (est, parameters.step(&r, &est))
        });
        est.stamp.compute_ns = ns;
        est.stamp.pid = shared_types::messages::process_id();
        p.stamp.compute_ns = ns;
        // The parameters first: whoever has this tick's estimate finds them
        // here (shared_types::graph::Node::context).
        parameters_out.send(p)?;
        out.send(est)
    })
}
