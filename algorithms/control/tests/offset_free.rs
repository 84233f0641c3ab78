//! `offset_free = true`: the estimate's angular-acceleration disturbance in
//! the prediction (docs/controllers.md, 'Offset-free prediction').

use quadmpc_control::{AttitudeController, build};
use quadmpc_model::{AttitudeCoefficients, Plant};
use shared_types::scenario::{FallbackSettings, MpcSettings, PlantModel};
use shared_types::{AttitudeCommand, ControllerKind, Stamp, StateEstimate, VehicleParams};

const PLANT_STEP_S: f64 = 0.001;
const REFERENCE: [f64; 3] = [0.2, -0.2, 0.3];
/// An external torque on the body (N·m), unknown to the controllers' models,
/// switched on at `BIAS_ON_S`; the yaw part is a tenth of the yaw limit.
const BIAS_NM: [f64; 3] = [0.15, -0.15, 0.02];
const BIAS_ON_S: f64 = 2.0;
const DURATION_S: f64 = 4.0;

/// The attitude error after the bias comes on: `(∫|e|dt over every axis,
/// max |e| over the last 0.5 s)`, rad·s and rad.
struct Errors {
    iae: f64,
    last: f64,
}

/// Holds `REFERENCE` on the thesis plant with `BIAS_NM` added to the
/// rotors' torques from `BIAS_ON_S` on; the controller sees the true state,
/// what its own command became at the rotors, and (as the estimate's
/// disturbance) the bias's true Euler-angle acceleration b·bias (exact on
/// the thesis plant, whose φ̈ = a1·θ̇ψ̇ + b1·U2).
fn fly(kind: ControllerKind, offset_free: bool) -> Errors {
    let v = VehicleParams::default();
    let s = MpcSettings {
        offset_free,
        np: if kind == ControllerKind::Nmpc { 20 } else { 30 },
        ..MpcSettings::default()
    };
    let mut ctrl: Box<dyn AttitudeController> =
        build(kind, &s, &FallbackSettings::default(), &v).expect("valid settings");
    let c = AttitudeCoefficients::new(&v);
    let gains = [c.b1, c.b2, c.b3];
    let mut plant = Plant::new(PlantModel::Thesis, &v, PLANT_STEP_S, true);
    let sub = (s.ts_s / PLANT_STEP_S).round() as usize;
    let mut applied = [v.weight_n(), 0.0, 0.0, 0.0];
    let mut errors = Errors {
        iae: 0.0,
        last: 0.0,
    };
    for k in 0..(DURATION_S / s.ts_s).round() as usize {
        let t = k as f64 * s.ts_s;
        let bias = if t >= BIAS_ON_S { BIAS_NM } else { [0.0; 3] };
        let st = plant.state();
        let est = StateEstimate {
            stamp: Stamp::new(k as u64, t),
            attitude: st.attitude,
            euler_rates: st.euler_rates,
            angular_accel_disturbance: [0, 1, 2].map(|i| gains[i] * bias[i]),
            applied,
            ..Default::default()
        };
        let cmd = AttitudeCommand {
            stamp: est.stamp,
            thrust: v.weight_n(),
            roll: REFERENCE[0],
            pitch: REFERENCE[1],
            yaw: REFERENCE[2],
        };
        let u = ctrl.step(&cmd, &est).u;
        let pushed = [u[0], u[1] + bias[0], u[2] + bias[1], u[3] + bias[2]];
        for _ in 0..sub {
            let a = plant.state().attitude;
            let e: f64 = (0..3).map(|i| (a[i] - REFERENCE[i]).abs()).sum();
            let tj = plant.time();
            if tj >= BIAS_ON_S {
                errors.iae += e * PLANT_STEP_S;
            }
            if tj >= DURATION_S - 0.5 {
                errors.last = errors.last.max(e);
            }
            let got = plant.advance(pushed, PLANT_STEP_S);
            // The rotors' share: what the controller's own command became.
            applied = [got[0], got[1] - bias[0], got[2] - bias[1], got[3] - bias[2]];
        }
    }
    errors
}

/// NMPC predicts from absolute inputs and has no integrator: without d a
/// constant torque leaves a steady offset (measured 4.7e-2 rad summed over
/// the axes); with d its model is exact at rest and the offset goes
/// (measured 2e-10 rad). The asserted factor of 10 sits far inside that gap,
/// so only a prediction that ignores d fails it.
#[test]
fn nmpc_with_the_disturbance_has_no_steady_offset() {
    let off = fly(ControllerKind::Nmpc, false);
    let on = fly(ControllerKind::Nmpc, true);
    eprintln!(
        "nmpc: steady error {:.2e} rad without d, {:.2e} with; IAE {:.3e} / {:.3e} rad·s",
        off.last, on.last, off.iae, on.iae
    );
    assert!(
        off.last > 1e-3,
        "the bias must leave an offset: {}",
        off.last
    );
    assert!(on.last < off.last / 10.0, "{} vs {}", on.last, off.last);
    assert!(on.iae < off.iae, "{} vs {}", on.iae, off.iae);
}

/// The velocity forms (LMPC, FBL+LMPC) reject a constant torque by
/// themselves, one sample after it shows in Δx; given d they meet it at the
/// sample it comes on. Both end without offset; the transient is smaller:
/// measured ∫|e|dt 5.6e-4 against 1.01e-3 rad·s (LMPC) and ≈ 0 against
/// 1.01e-3 (FBL+LMPC, whose map then cancels the torque exactly). The 10 %
/// asserted is what one sample earlier must at least buy, well short of
/// the 45 % measured, and far above any rounding.
#[test]
fn velocity_forms_with_the_disturbance_have_a_smaller_transient() {
    for kind in [ControllerKind::Lmpc, ControllerKind::FblLmpc] {
        let off = fly(kind, false);
        let on = fly(kind, true);
        eprintln!(
            "{kind}: IAE after the bias {:.3e} rad·s without d, {:.3e} with",
            off.iae, on.iae
        );
        assert!(off.last < 1e-3 && on.last < 1e-3, "{kind}: offset left");
        assert!(on.iae < 0.9 * off.iae, "{kind}: {} vs {}", on.iae, off.iae);
    }
}

/// With d = 0 (the truth estimator) offset_free changes nothing.
#[test]
fn a_zero_disturbance_changes_nothing() {
    let v = VehicleParams::default();
    for kind in [
        ControllerKind::Lmpc,
        ControllerKind::FblLmpc,
        ControllerKind::Nmpc,
    ] {
        let mut outs = [false, true].map(|offset_free| {
            let s = MpcSettings {
                offset_free,
                ..MpcSettings::default()
            };
            build(kind, &s, &FallbackSettings::default(), &v).expect("valid settings")
        });
        for k in 0..50u64 {
            let est = StateEstimate {
                stamp: Stamp::new(k, 0.0),
                attitude: [0.1, -0.05, 0.2],
                euler_rates: [0.3, 0.1, -0.2],
                applied: [v.weight_n(), 0.01 * k as f64, 0.0, 0.0],
                ..Default::default()
            };
            let cmd = AttitudeCommand {
                thrust: v.weight_n(),
                roll: 0.5,
                ..Default::default()
            };
            let [a, b] = &mut outs;
            assert_eq!(
                a.step(&cmd, &est).u,
                b.step(&cmd, &est).u,
                "{kind}, step {k}"
            );
        }
    }
}
