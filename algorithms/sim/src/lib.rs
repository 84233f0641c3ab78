//! The in-process closed loop: one flight of a scenario with the same step
//! functions the services run (reference, estimator, position loop, attitude
//! controller, plant and sensors), without IPC. Fast checks, sweeps, and the
//! proof that the flight core flies.
//!
//! Timing of one control tick k (t = k·Ts, Ts = the attitude controller's
//! sample time): the sensors measure the plant, the estimate is formed, the
//! reference gives the setpoint, the position loop and the attitude
//! controller answer, and the plant integrates the command under zero-order
//! hold for Ts at its own RK4 step. The telemetry row of tick k holds the
//! state at t and the command applied over [t, t + Ts).

use quadmpc_control::position::PositionController;
use quadmpc_control::{AttitudeController, ControlError};
use quadmpc_estimator::{Estimator, EstimatorError};
use quadmpc_model::{Plant, Sensors, check_envelope};
use quadmpc_trajectory::{Reference, TrajectoryError};
use shared_types::ControllerKind;
use shared_types::outputs::{AttitudeMetrics, TelemetryRow, TrackingMetrics};
use shared_types::scenario::FlightPlan;
use std::time::Instant;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("flight {flight}: {source}")]
    Trajectory {
        flight: String,
        source: TrajectoryError,
    },
    #[error("flight {flight}: {source}")]
    Control {
        flight: String,
        source: ControlError,
    },
    #[error("flight {flight}: {source}")]
    Estimator {
        flight: String,
        source: EstimatorError,
    },
    #[error("flight {flight}: {message}")]
    Plan { flight: String, message: String },
}

/// Where and why a flight left the envelope.
#[derive(Debug, Clone, PartialEq)]
pub struct DivergenceRecord {
    pub tick: u64,
    pub t_s: f64,
    pub quantity: &'static str,
    pub value: f64,
    pub limit: f64,
}

impl std::fmt::Display for DivergenceRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "plant: {} = {:.4} outside the envelope (limit {:.4}) at tick {} (t = {:.2} s)",
            self.quantity, self.value, self.limit, self.tick, self.t_s
        )
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum FlightMetrics {
    Tracking(TrackingMetrics),
    Attitude(AttitudeMetrics),
}

/// Everything one flight produced.
#[derive(Debug, Clone)]
pub struct FlightResult {
    pub flight: String,
    /// The attitude controller that flew (the plan's, or the override).
    pub controller: ControllerKind,
    pub telemetry: Vec<TelemetryRow>,
    pub metrics: FlightMetrics,
    pub divergence: Option<DivergenceRecord>,
    pub wall_s: f64,
}

/// Flies one flight in this process. `attitude` overrides the
/// plan's attitude controller (e.g. the fallback PD before the MPCs exist);
/// swap events then do not apply. Kill events concern processes and are
/// ignored here.
pub fn fly(plan: &FlightPlan, attitude: Option<ControllerKind>) -> Result<FlightResult, SimError> {
    let flight = plan.name.clone();
    let started = Instant::now();
    let ts = plan.ts_s();
    let step = plan.plant.step_s;
    let substeps = ts / step;
    if !(ts > 0.0 && (substeps - substeps.round()).abs() < 1e-6 && substeps.round() >= 1.0) {
        return Err(SimError::Plan {
            flight,
            message: format!(
                "the control sample time {ts} s is not a whole multiple of the plant step {step} s"
            ),
        });
    }
    let attitude_only = plan.is_attitude_only();
    let reference = Reference::new(plan).map_err(|source| SimError::Trajectory {
        flight: flight.clone(),
        source,
    })?;
    let control_err = |source| SimError::Control {
        flight: flight.clone(),
        source,
    };
    let mut position = PositionController::for_flight(plan).map_err(control_err)?;
    let first = attitude.unwrap_or(plan.controller);
    let make = |kind: ControllerKind| -> Result<Box<dyn AttitudeController>, SimError> {
        quadmpc_control::for_flight(plan, kind).map_err(control_err)
    };
    let mut controller = make(first)?;
    // Instance ids as the plant sees them: 0 is the fallback.
    let mut controller_id = u32::from(first != ControllerKind::FallbackPd);
    let mut swaps: Vec<(f64, ControllerKind)> = if attitude.is_some() {
        Vec::new()
    } else {
        plan.events
            .iter()
            .filter_map(|e| e.swap.map(|to| (e.at, to)))
            .collect()
    };
    swaps.sort_by(|a, b| b.0.total_cmp(&a.0));

    let mut plant = Plant::for_flight(plan);
    let mut sensors = Sensors::for_flight(plan);
    let ticks = plan.ticks();
    let mut telemetry = Vec::with_capacity(ticks as usize);
    let mut estimator = Estimator::for_flight(plan).map_err(|source| SimError::Estimator {
        flight: flight.clone(),
        source,
    })?;
    let mut applied = [0.0; 4];
    let mut divergence = None;

    for tick in 0..ticks {
        let t = tick as f64 * ts;
        if swaps.last().is_some_and(|(at, _)| *at <= t) {
            let (_, to) = swaps.pop().expect("checked");
            controller = make(to)?;
            controller_id += 1;
        }
        let truth = plant.state();
        let reading = sensors.measure(tick, t, &truth, applied);

        let clock = Instant::now();
        let est = estimator.step(&reading);
        let estimator_us = micros(clock);

        let clock = Instant::now();
        let sp = reference.setpoint(tick, t);
        let trajectory_us = micros(clock);

        let clock = Instant::now();
        let cmd = position.step(&sp, &est);
        let position_pid_us = micros(clock);

        let clock = Instant::now();
        let out = controller.step(&cmd, &est);
        let attitude_mpc_us = micros(clock);

        let clock = Instant::now();
        applied = plant.advance(out.u, ts);
        let plant_us = micros(clock);
        let rotors = plant.state().rotor_rpm;

        telemetry.push(TelemetryRow {
            tick,
            t_s: t,
            controller: controller.kind().name().to_string(),
            controller_id,
            missed_ticks: 0,
            solver_iterations: out.iterations,
            solve_status: out.status as u32,
            trajectory_us,
            position_pid_us,
            attitude_mpc_us,
            plant_us,
            estimator_us,
            ..TelemetryRow::signals(&sp, &cmd, &truth, &est, applied, rotors)
        });

        if let Err(d) = check_envelope(&plant.state(), attitude_only) {
            divergence = Some(DivergenceRecord {
                tick: tick + 1,
                t_s: t + ts,
                quantity: d.quantity,
                value: d.value,
                limit: d.limit,
            });
            break;
        }
    }

    let wall_s = started.elapsed().as_secs_f64();
    let diagnosis = divergence.as_ref().map(|d| d.to_string());
    let metrics = if attitude_only {
        let mut m = quadmpc_metrics::attitude(plan, &telemetry);
        m.controller = first.name().to_string();
        m.diverged = divergence.is_some();
        m.diagnosis = diagnosis;
        m.complete = true;
        FlightMetrics::Attitude(m)
    } else {
        let mut m = quadmpc_metrics::tracking(plan, &telemetry);
        m.controller = first.name().to_string();
        m.diverged = divergence.is_some();
        m.diagnosis = diagnosis;
        m.wall_s = wall_s;
        m.complete = true;
        FlightMetrics::Tracking(m)
    };
    Ok(FlightResult {
        flight: plan.name.clone(),
        controller: first,
        telemetry,
        metrics,
        divergence,
        wall_s,
    })
}

fn micros(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e6
}
