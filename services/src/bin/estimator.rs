//! `estimator`: turns each sensor reading into the state estimate the
//! controllers act on (quadmpc_estimator: steady-state Kalman filter or
//! truth pass-through), echoing the applied command (bumpless swaps).

use anyhow::Result;
use quadmpc_estimator::Estimator;
use quadmpc_services::{GraphArgs, Service, timed};
use shared_types::services::{ESTIMATE, SENSOR};
use shared_types::{SensorReading, ServiceKind, StateEstimate};
use std::process::ExitCode;

const KIND: ServiceKind = ServiceKind::Estimator;

fn main() -> ExitCode {
    quadmpc_services::serve(KIND, "State estimator of the quadmpc process graph", run)
}

fn run(args: &GraphArgs) -> Result<()> {
    let mut svc = Service::start(KIND, args, 0)?;
    let mut estimator = Estimator::for_flight(&svc.plan)?;
    let readings = svc.inbox::<SensorReading>(&SENSOR)?;
    let out = svc.outbox::<StateEstimate>(&ESTIMATE)?;
    svc.answer_each(&readings, |_, r| {
        let (mut est, ns) = timed(|| estimator.step(&r));
        est.stamp.compute_ns = ns;
        est.stamp.pid = shared_types::messages::process_id();
        out.send(est)
    })
}
