//! FBL+LMPC's coefficient refresh (`FblLmpc::set_coefficients`, used by the
//! adaptive FBL+LMPC, docs/thesis.md, 'Adaptive FBL+LMPC') updates the QP in
//! place: a controller refreshed mid-flight answers from then on as one
//! built on the new coefficients from the start that saw the same ticks.

mod common;

use common::fly;
use quadmpc_control::fbl::FblLmpc;
use quadmpc_control::{AttitudeController, ControlOutput};
use quadmpc_model::AttitudeCoefficients;
use shared_types::scenario::{FblInputLimits, FblWeightUnits, MpcSettings, RotorLimits};
use shared_types::{AttitudeCommand, ControllerKind, StateEstimate, VehicleParams, VehicleState};

/// Refreshes its controller to `coeffs` at tick `at`, recording every output.
struct RefreshedAt {
    fbl: FblLmpc,
    at: u64,
    coeffs: AttitudeCoefficients,
    outputs: Vec<ControlOutput>,
    /// Whether clarabel answered a QP of that tick.
    interior_point: Vec<bool>,
}

impl AttitudeController for RefreshedAt {
    fn kind(&self) -> ControllerKind {
        ControllerKind::FblLmpc
    }

    fn step(&mut self, cmd: &AttitudeCommand, est: &StateEstimate) -> ControlOutput {
        if est.stamp.tick == self.at {
            self.fbl.set_coefficients(self.coeffs).expect("valid gains");
        }
        let (out, clarabel) = step_counted(&mut self.fbl, cmd, est);
        self.outputs.push(out);
        self.interior_point.push(clarabel);
        out
    }
}

fn step_counted(
    fbl: &mut FblLmpc,
    cmd: &AttitudeCommand,
    est: &StateEstimate,
) -> (ControlOutput, bool) {
    let before = fbl.qp_solves().interior_point;
    let out = fbl.step(cmd, est);
    (out, fbl.qp_solves().interior_point > before)
}

fn heavier(v: &VehicleParams) -> VehicleParams {
    let [ixx, iyy, izz] = v.inertia_kg_m2;
    VehicleParams {
        inertia_kg_m2: [1.3 * ixx, 0.85 * iyy, 1.2 * izz],
        ..v.clone()
    }
}

/// Flies a 1 rad step (more torque than the rotors have) refreshed to a heavier body at tick `at`, replays
/// its estimates to a controller built on that body, and returns the
/// largest gap after the refresh on ticks solved without clarabel, the
/// largest on the others, and how many ticks each.
fn gaps(s: &MpcSettings, at: u64) -> ((f64, usize), (f64, usize)) {
    let v = VehicleParams::default();
    let target = AttitudeCoefficients::new(&heavier(&v));
    let mut refreshed = RefreshedAt {
        fbl: FblLmpc::new(s, &v).unwrap(),
        at,
        coeffs: target,
        outputs: vec![],
        interior_point: vec![],
    };
    let start = VehicleState::default();
    let tr = fly(&mut refreshed, &v, s.ts_s, 4.0, &start, |_| {
        [1.0, -1.0, 1.0]
    });
    let mut built = FblLmpc::with_coefficients(s, &v, target).unwrap();
    let (mut exact, mut tolerance) = ((0.0_f64, 0), (0.0_f64, 0));
    for (k, (cmd, est)) in tr.commands.iter().zip(&tr.estimates).enumerate() {
        let (out, clarabel) = step_counted(&mut built, cmd, est);
        if est.stamp.tick < at {
            continue;
        }
        let gap = (0..4)
            .map(|i| (out.u[i] - refreshed.outputs[k].u[i]).abs())
            .fold(0.0, f64::max);
        let slot = if clarabel || refreshed.interior_point[k] {
            &mut tolerance
        } else {
            &mut exact
        };
        *slot = (slot.0.max(gap), slot.1 + 1);
    }
    (exact, tolerance)
}

fn settings(rotor_limits: RotorLimits, input_limits: FblInputLimits) -> MpcSettings {
    MpcSettings {
        ts_s: 0.1,
        np: 20,
        nc: 3,
        rotor_limits,
        input_limits,
        ..MpcSettings::default()
    }
}

#[test]
fn a_controller_refreshed_in_place_answers_as_one_built_on_the_new_coefficients() {
    let mut cases = vec![];
    for rotor_limits in [RotorLimits::Boxes, RotorLimits::Coupled] {
        for input_limits in [FblInputLimits::Clip, FblInputLimits::StateDependent] {
            cases.push(settings(rotor_limits, input_limits));
        }
    }
    cases.push(MpcSettings {
        fbl_r_units: FblWeightUnits::Virtual,
        ..settings(RotorLimits::Coupled, FblInputLimits::StateDependent)
    });
    cases.push(MpcSettings {
        offset_free: true,
        ..settings(RotorLimits::Coupled, FblInputLimits::StateDependent)
    });
    for s in &cases {
        // Refreshed as the step starts, while the limits are active.
        let ((exact, n_exact), (tol, n_tol)) = gaps(s, 1);
        let label = format!(
            "{:?} {:?} {:?}",
            s.rotor_limits, s.input_limits, s.fbl_r_units
        );
        assert!(n_exact + n_tol >= 30, "{label}: {n_exact} + {n_tol} ticks");
        assert!(
            exact <= 1e-12,
            "{label}: {exact:e} N·m over {n_exact} ticks"
        );
        // clarabel keeps the equilibration of its set-up: its answers agree
        // to its tolerance, not to the last bit.
        assert!(
            tol <= 1e-6,
            "{label}: {tol:e} N·m over {n_tol} clarabel ticks"
        );
    }
}

#[test]
fn gains_that_are_not_finite_and_non_zero_are_refused() {
    let v = VehicleParams::default();
    let mut fbl = FblLmpc::new(&MpcSettings::default(), &v).unwrap();
    let nominal = *fbl.coefficients();
    for b1 in [0.0, f64::NAN, f64::INFINITY] {
        assert!(
            fbl.set_coefficients(AttitudeCoefficients { b1, ..nominal })
                .is_err()
        );
        assert_eq!(fbl.coefficients(), &nominal);
    }
}
