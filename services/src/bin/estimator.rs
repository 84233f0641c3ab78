//! `estimator`: turns each sensor reading into the state estimate the
//! controllers act on (quadmpc_estimator: steady-state Kalman filter or
//! truth pass-through), echoing the applied command (bumpless swaps).

use anyhow::Result;
use quadmpc_estimator::Estimator;
use quadmpc_services::checks::InputCheck;
use quadmpc_services::event_loop::{self, Next};
use quadmpc_services::topic::{Inbox, Outbox};
use quadmpc_services::{GraphArgs, Service, stop_requested, timed};
use shared_types::services::{ESTIMATE, LOOP_BUFFER, SENSOR};
use shared_types::{SensorReading, ServiceKind, ServiceState, StateEstimate};
use std::process::ExitCode;

const KIND: ServiceKind = ServiceKind::Estimator;

fn main() -> ExitCode {
    quadmpc_services::serve(KIND, "State estimator of the quadmpc process graph", run)
}

fn run(args: &GraphArgs) -> Result<()> {
    let mut svc = Service::start(KIND, args, 0)?;
    let sc = &svc.scenario;
    let mut estimator = Estimator::new(
        &sc.estimator,
        &sc.sensors,
        &sc.vehicle,
        svc.plan.mpc.ts_s,
        svc.plan.disturbance_sigma_rad,
    )?;
    let readings = Inbox::<SensorReading>::open(&svc.node, &SENSOR, LOOP_BUFFER)?;
    let out = Outbox::<StateEstimate>::open(&svc.node, &ESTIMATE)?;
    let control = svc.control()?;
    svc.report(ServiceState::Ready, 0, 0)?;

    let mut check = InputCheck::new(SENSOR.name);
    let (mut seq, mut last_tick) = (0, 0);
    event_loop::run(&[readings.listener(), control.listener()], || {
        while let Some(r) = readings.receive()? {
            if let Err(why) = check.check(&r) {
                svc.reject(&why)?;
                continue;
            }
            let (mut est, ns) = timed(|| estimator.step(&r));
            est.stamp.compute_ns = ns;
            est.stamp.pid = shared_types::messages::process_id();
            out.send(est)?;
            last_tick = r.stamp.tick;
        }
        svc.count_lost(readings.lost(), last_tick)?;
        Ok(if stop_requested(&control, &mut seq)? {
            Next::Done
        } else {
            Next::Wait
        })
    })?;
    svc.report(ServiceState::Done, last_tick, 0)
}
