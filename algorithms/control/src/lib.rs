//! Controllers as plain step functions: the position loop (outer) and the
//! attitude controllers (inner) behind one trait, so the `attitude-mpc`
//! service and the in-process runner can run any of them by name.

pub mod adaptive;
pub mod fallback;
pub mod fbl;
pub mod lmpc;
mod mpc;
pub mod nmpc;
pub mod position;
pub mod qp;

use shared_types::scenario::{FallbackSettings, FlightPlan, MpcSettings};
use shared_types::{
    AttitudeCommand, ControllerKind, ParameterEstimate, SolveStatus, StateEstimate, VehicleParams,
};

/// What an attitude controller answers for one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// `[U1 thrust N, U2, U3, U4 torques N·m]`, within the vehicle's limits.
    pub u: [f64; 4],
    pub status: SolveStatus,
    /// Solver iterations used (0 for controllers without a solver).
    pub iterations: u32,
}

/// An attitude controller: thrust + attitude references and the state
/// estimate in, U1..U4 out.
///
/// `est.applied` is the command the plant really applied over the last
/// interval; controllers that keep a previous input (Δu formulations) must
/// take it from there, so they start bumpless after a swap and do not wind
/// up when the plant saturates.
pub trait AttitudeController: Send {
    fn kind(&self) -> ControllerKind;
    fn step(&mut self, cmd: &AttitudeCommand, est: &StateEstimate) -> ControlOutput;

    /// The QP solves of every step so far, by the method that answered
    /// (none for a controller without a QP). Read before and after a step
    /// to see what that step solved.
    fn qp_solves(&self) -> qp::QpSolves {
        qp::QpSolves::default()
    }

    /// The estimator's latest parameter estimate, given before the step of
    /// each tick it is there for (`quadmpc/parameters`). Only the adaptive
    /// controller uses it; the others fly the nominal vehicle.
    fn set_parameters(&mut self, _estimate: &ParameterEstimate) {}
}

/// Whether the position loop of a flight that starts with attitude
/// controller `first` takes its thrust from the estimated mass: when that is
/// the adaptive controller. The position loop does not know of swaps (they
/// are the launcher's and the plant's business), so a flight swapped to it
/// later keeps the nominal mass in the thrust, and one swapped away keeps
/// the estimate.
pub fn position_uses_parameter_estimate(first: ControllerKind) -> bool {
    first == ControllerKind::AdaptiveFblLmpc
}

/// Builds controller `kind` with the settings a flight holds for it (the
/// fallback needs none of the horizon settings).
pub fn for_flight(
    plan: &FlightPlan,
    kind: ControllerKind,
) -> Result<Box<dyn AttitudeController>, ControlError> {
    let settings = plan.settings_for(kind).unwrap_or(plan.flying());
    build(kind, settings, &plan.fallback, &plan.vehicle)
}

/// Builds the controller a scenario names.
pub fn build(
    kind: ControllerKind,
    settings: &MpcSettings,
    fallback: &FallbackSettings,
    vehicle: &VehicleParams,
) -> Result<Box<dyn AttitudeController>, ControlError> {
    Ok(match kind {
        ControllerKind::Lmpc => Box::new(lmpc::Lmpc::new(settings, vehicle)?),
        ControllerKind::FblLmpc => Box::new(fbl::FblLmpc::new(settings, vehicle)?),
        ControllerKind::Nmpc => Box::new(nmpc::Nmpc::new(settings, vehicle)?),
        ControllerKind::AdaptiveFblLmpc => {
            Box::new(adaptive::AdaptiveFblLmpc::new(settings, vehicle)?)
        }
        ControllerKind::FallbackPd => Box::new(fallback::FallbackPd::new(fallback, vehicle)),
    })
}

#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    #[error("controller {0} is not available in this build")]
    NotAvailable(ControllerKind),
    #[error("invalid controller settings: {0}")]
    Settings(String),
}
