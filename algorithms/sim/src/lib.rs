//! The in-process closed loop: one flight of a scenario with the same step
//! functions the services run (reference, estimator, position loop, attitude
//! controller, plant and sensors), without IPC. Fast checks, sweeps, and the
//! proof that the flight core flies.
//!
//! Timing of one control tick k (t = k·Ts, Ts = the attitude controller's
//! sample time): the sensors measure the plant, the estimate is formed, the
//! reference gives the setpoint, the position loop and the attitude
//! controller answer, and the plant integrates the command under zero-order
//! hold for Ts at its own RK4 step. The parameter estimate of tick k (from
//! reading k and estimate k) reaches the position loop and the attitude
//! controller before their steps of tick k, as the context input does in
//! the process graph (`shared_types::graph::Node::context`). The telemetry row of tick k holds the
//! state at t and the command applied over [t, t + Ts).

use quadmpc_control::position::PositionController;
use quadmpc_control::{AttitudeController, ControlError};
use quadmpc_estimator::parameters::ParameterEstimator;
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
    let started = Instant::now();
    check_sample_time(plan)?;
    let first = attitude.unwrap_or(plan.controller);
    let mut lp = Loop::new(plan, first, attitude.is_none())?;
    let ticks = plan.ticks();
    let mut telemetry = Vec::with_capacity(ticks as usize);
    let mut divergence = None;
    for tick in 0..ticks {
        telemetry.push(lp.tick(tick)?);
        if let Err(d) = check_envelope(&lp.plant.state(), plan.is_attitude_only()) {
            let ts = plan.ts_s();
            divergence = Some(DivergenceRecord {
                tick: tick + 1,
                t_s: tick as f64 * ts + ts,
                quantity: d.quantity,
                value: d.value,
                limit: d.limit,
            });
            break;
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let metrics = metrics(plan, first, &telemetry, divergence.as_ref(), wall_s);
    Ok(FlightResult {
        flight: plan.name.clone(),
        controller: first,
        telemetry,
        metrics,
        divergence,
        wall_s,
    })
}

/// The plant steps a whole number of times per control tick.
fn check_sample_time(plan: &FlightPlan) -> Result<(), SimError> {
    let (ts, step) = (plan.ts_s(), plan.plant.step_s);
    let substeps = ts / step;
    if ts > 0.0 && (substeps - substeps.round()).abs() < 1e-6 && substeps.round() >= 1.0 {
        return Ok(());
    }
    Err(SimError::Plan {
        flight: plan.name.clone(),
        message: format!(
            "the control sample time {ts} s is not a whole multiple of the plant step {step} s"
        ),
    })
}

/// The steps of one flight, built from its plan, and what one tick hands
/// the next.
struct Loop<'a> {
    plan: &'a FlightPlan,
    /// Control sample time, s.
    ts: f64,
    reference: Reference,
    position: PositionController,
    controller: Box<dyn AttitudeController>,
    /// Instance id as the plant sees it: 0 is the fallback.
    controller_id: u32,
    /// Swap events still to come, latest first.
    swaps: Vec<(f64, ControllerKind)>,
    plant: Plant,
    sensors: Sensors,
    estimator: Estimator,
    parameters: ParameterEstimator,
    /// The position loop's thrust is for the estimated mass.
    position_uses_mass: bool,
    /// What the rotors made of the last command.
    applied: [f64; 4],
}

impl<'a> Loop<'a> {
    fn new(plan: &'a FlightPlan, first: ControllerKind, swaps: bool) -> Result<Self, SimError> {
        let flight = || plan.name.clone();
        let reference = Reference::new(plan).map_err(|source| SimError::Trajectory {
            flight: flight(),
            source,
        })?;
        let position = PositionController::for_flight(plan).map_err(|e| control_error(plan, e))?;
        let mut swaps: Vec<(f64, ControllerKind)> = if swaps {
            plan.events
                .iter()
                .filter_map(|e| e.swap.map(|to| (e.at, to)))
                .collect()
        } else {
            Vec::new()
        };
        swaps.sort_by(|a, b| b.0.total_cmp(&a.0));
        let estimator_error = |source| SimError::Estimator {
            flight: flight(),
            source,
        };
        let estimator = Estimator::for_flight(plan).map_err(estimator_error)?;
        let parameters = ParameterEstimator::for_flight(plan).map_err(estimator_error)?;
        Ok(Self {
            plan,
            ts: plan.ts_s(),
            reference,
            position,
            controller: quadmpc_control::for_flight(plan, first)
                .map_err(|e| control_error(plan, e))?,
            controller_id: u32::from(first != ControllerKind::FallbackPd),
            swaps,
            plant: Plant::for_flight(plan),
            sensors: Sensors::for_flight(plan),
            estimator,
            parameters,
            position_uses_mass: quadmpc_control::position_uses_parameter_estimate(first),
            applied: [0.0; 4],
        })
    }

    /// Control tick `tick`: a due swap, then sensors, estimator, reference,
    /// position loop, attitude controller and plant, each timed.
    fn tick(&mut self, tick: u64) -> Result<TelemetryRow, SimError> {
        let ts = self.ts;
        let t = tick as f64 * ts;
        if let Some((_, to)) = self.swaps.pop_if(|(at, _)| *at <= t) {
            self.controller = quadmpc_control::for_flight(self.plan, to)
                .map_err(|e| control_error(self.plan, e))?;
            self.controller_id += 1;
        }
        let truth = self.plant.state();
        // The interval that ended at this tick, as the graph's true state carries it.
        let trace = self.plant.trace();
        let reading = self.sensors.measure(tick, t, &truth, self.applied);
        let ((est, p), estimator_us) = timed(|| {
            let est = self.estimator.step(&reading);
            (est, self.parameters.step(&reading, &est))
        });
        let (sp, trajectory_us) = timed(|| self.reference.setpoint(tick, t));
        let (cmd, position_pid_us) = timed(|| {
            if self.position_uses_mass {
                self.position.set_mass(p.mass_kg);
            }
            self.position.step(&sp, &est)
        });
        let (out, attitude_mpc_us) = timed(|| {
            self.controller.set_parameters(&p);
            self.controller.step(&cmd, &est)
        });
        let (applied, plant_us) = timed(|| self.plant.advance(out.u, ts));
        self.applied = applied;
        let rotors = self.plant.state().rotor_rpm;
        Ok(TelemetryRow {
            tick,
            t_s: t,
            controller: self.controller.kind().name().to_string(),
            controller_id: self.controller_id,
            missed_ticks: 0,
            solver_iterations: out.iterations,
            solve_status: out.status as u32,
            trajectory_us,
            position_pid_us,
            attitude_mpc_us,
            plant_us,
            estimator_us,
            ..TelemetryRow::signals(&sp, &cmd, &truth, &est, applied, rotors)
                .with_parameters(&p)
                .with_command(out.u)
                .with_trace(&trace)
        })
    }
}

fn control_error(plan: &FlightPlan, source: ControlError) -> SimError {
    SimError::Control {
        flight: plan.name.clone(),
        source,
    }
}

/// The flight's metrics from its telemetry; `first` is the controller it
/// started with.
fn metrics(
    plan: &FlightPlan,
    first: ControllerKind,
    telemetry: &[TelemetryRow],
    divergence: Option<&DivergenceRecord>,
    wall_s: f64,
) -> FlightMetrics {
    let diagnosis = divergence.map(|d| d.to_string());
    if plan.is_attitude_only() {
        let mut m = quadmpc_metrics::attitude(plan, telemetry);
        m.controller = first.name().to_string();
        m.diverged = divergence.is_some();
        m.diagnosis = diagnosis;
        m.complete = true;
        FlightMetrics::Attitude(m)
    } else {
        let mut m = quadmpc_metrics::tracking(plan, telemetry);
        m.controller = first.name().to_string();
        m.diverged = divergence.is_some();
        m.diagnosis = diagnosis;
        m.wall_s = wall_s;
        m.complete = true;
        FlightMetrics::Tracking(m)
    }
}

/// The result of `f` and how long it took, µs.
fn timed<R>(f: impl FnOnce() -> R) -> (R, f64) {
    let clock = Instant::now();
    let r = f();
    (r, micros(clock))
}

fn micros(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e6
}
