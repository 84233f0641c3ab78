//! Adaptive FBL+LMPC (docs/thesis.md, 'Adaptive FBL+LMPC'): the FBL+LMPC of
//! [`crate::fbl`], whose linearising map cancels the coupling and divides by
//! the input gains of the *estimated* inertia (the estimator's
//! `ParameterEstimate`, `quadmpc/parameters`) instead of the nominal one.
//! The torque and rotor limits stay the nominal vehicle's: they are the
//! rotors', not the body's.
//!
//! The coefficients are refreshed when an estimate arrives whose inertia
//! differs from the one in use by more than [`REFRESH_RELATIVE`] on some
//! axis. A refresh updates the QP in place (its Δv weights and rotor rows
//! depend on 1/I; [`FblLmpc::set_coefficients`]): new values of P and A on
//! the same patterns, a Cholesky refactor, no new QP and no restart of the
//! previous-step memory. It is still a refactor per refresh, so it is not
//! done for changes the map could not tell from the estimate's own noise. The position loop's thrust uses the estimated mass when the
//! flight starts with this controller ([`crate::position_uses_parameter_estimate`]).

use crate::fbl::FblLmpc;
use crate::{AttitudeController, ControlError, ControlOutput};
use quadmpc_model::AttitudeCoefficients;
use shared_types::scenario::MpcSettings;
use shared_types::{
    AttitudeCommand, ControllerKind, ParameterEstimate, StateEstimate, VehicleParams,
};

/// Relative change of an inertia estimate that refreshes the map.
pub const REFRESH_RELATIVE: f64 = 0.01;

pub struct AdaptiveFblLmpc {
    fbl: FblLmpc,
    nominal: VehicleParams,
    /// The inertia the map uses now, kg·m².
    inertia_kg_m2: [f64; 3],
    refreshes: u64,
}

impl AdaptiveFblLmpc {
    /// Starts on the nominal inertia, until an estimate arrives.
    pub fn new(settings: &MpcSettings, vehicle: &VehicleParams) -> Result<Self, ControlError> {
        Ok(Self {
            fbl: FblLmpc::new(settings, vehicle)?,
            nominal: vehicle.clone(),
            inertia_kg_m2: vehicle.inertia_kg_m2,
            refreshes: 0,
        })
    }

    /// The inertia the linearising map uses, kg·m².
    pub fn inertia_kg_m2(&self) -> [f64; 3] {
        self.inertia_kg_m2
    }

    /// How often the map has been refreshed from an estimate.
    pub fn refreshes(&self) -> u64 {
        self.refreshes
    }

    fn refresh(&mut self, inertia_kg_m2: [f64; 3]) -> Result<(), ControlError> {
        let vehicle = VehicleParams {
            inertia_kg_m2,
            ..self.nominal.clone()
        };
        self.fbl
            .set_coefficients(AttitudeCoefficients::new(&vehicle))?;
        self.inertia_kg_m2 = inertia_kg_m2;
        self.refreshes += 1;
        Ok(())
    }
}

impl AttitudeController for AdaptiveFblLmpc {
    fn kind(&self) -> ControllerKind {
        ControllerKind::AdaptiveFblLmpc
    }

    fn step(&mut self, cmd: &AttitudeCommand, est: &StateEstimate) -> ControlOutput {
        self.fbl.step(cmd, est)
    }

    fn qp_solves(&self) -> crate::qp::QpSolves {
        self.fbl.qp_solves()
    }

    /// An estimate that is not a positive inertia is ignored (the map keeps
    /// the last good one); so is one whose input gains are refused.
    fn set_parameters(&mut self, p: &ParameterEstimate) {
        let inertia = p.inertia_kg_m2;
        if !inertia.iter().all(|i| i.is_finite() && *i > 0.0) {
            return;
        }
        let moved =
            (0..3).any(|i| (inertia[i] / self.inertia_kg_m2[i] - 1.0).abs() > REFRESH_RELATIVE);
        if moved {
            // Refused gains leave the map in use unchanged.
            let _ = self.refresh(inertia);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimate(inertia_kg_m2: [f64; 3]) -> ParameterEstimate {
        ParameterEstimate {
            inertia_kg_m2,
            ..Default::default()
        }
    }

    #[test]
    fn the_map_follows_the_estimated_inertia_beyond_the_refresh_threshold_only() {
        let v = VehicleParams::default();
        let mut c = AdaptiveFblLmpc::new(&MpcSettings::default(), &v).unwrap();
        let nominal = AttitudeCoefficients::new(&v);
        assert_eq!(c.fbl.coefficients(), &nominal);
        let small = v.inertia_kg_m2.map(|i| i * (1.0 + REFRESH_RELATIVE / 2.0));
        c.set_parameters(&estimate(small));
        assert_eq!((c.refreshes(), c.inertia_kg_m2()), (0, v.inertia_kg_m2));
        let heavier = [
            1.3 * v.inertia_kg_m2[0],
            v.inertia_kg_m2[1],
            0.8 * v.inertia_kg_m2[2],
        ];
        c.set_parameters(&estimate(heavier));
        assert_eq!((c.refreshes(), c.inertia_kg_m2()), (1, heavier));
        let want = AttitudeCoefficients::new(&VehicleParams {
            inertia_kg_m2: heavier,
            ..v.clone()
        });
        assert_eq!(c.fbl.coefficients(), &want);
        c.set_parameters(&estimate([f64::NAN, 0.0, 1.0]));
        assert_eq!(c.inertia_kg_m2(), heavier, "a bad estimate is ignored");
    }
}
