//! NMPC with `prediction = "rigid-body"` (docs/controllers.md, 'NMPC on the
//! rigid-body model'): near hover it flies as the thesis's prediction does,
//! on the full plant's combined 60° step it does not diverge where the
//! thesis's prediction does, and its angle and rotor rows still hold.

mod common;

use common::{Trace, fly_on};
use nalgebra::Vector3;
use quadmpc_control::{AttitudeController, build};
use quadmpc_model::{Mixer, Plant, euler_rate_matrix};
use shared_types::scenario::{
    ControllerSettings, FallbackSettings, MpcSettings, NmpcPrediction, PlantModel, RotorLimits,
};
use shared_types::{AttitudeCommand, ControllerKind, StateEstimate, VehicleParams, VehicleState};
use std::f64::consts::FRAC_PI_2;

/// The NMPC of a scenario that sets nothing else (Ts 0.01 s, Np 20, Nc 6).
fn settings(prediction: NmpcPrediction, rotor_limits: RotorLimits) -> MpcSettings {
    MpcSettings {
        prediction,
        rotor_limits,
        ..ControllerSettings::default().nmpc
    }
}

fn flight(s: &MpcSettings, plant: PlantModel, duration_s: f64, r: [f64; 3]) -> Trace {
    let v = VehicleParams::default();
    let mut c: Box<dyn AttitudeController> =
        build(ControllerKind::Nmpc, s, &FallbackSettings::default(), &v).expect("valid settings");
    fly_on(
        plant,
        c.as_mut(),
        &v,
        s.ts_s,
        duration_s,
        &VehicleState::default(),
        |_| r,
    )
}

/// The first plant step with |φ| or |θ| beyond π/2 (the flight envelope),
/// or the flight's length.
fn envelope_exit(tr: &Trace) -> usize {
    let out = |a: &[f64; 3]| a[0].abs() > FRAC_PI_2 || a[1].abs() > FRAC_PI_2;
    tr.attitude
        .iter()
        .position(out)
        .unwrap_or(tr.attitude.len())
}

/// The attitude error's RMSE over the first `n` plant steps, the three axes
/// together, rad.
fn rmse_over(tr: &Trace, n: usize) -> f64 {
    let s: f64 = tr.attitude[..n]
        .iter()
        .zip(&tr.reference)
        .map(|(a, r)| (0..3).map(|i| (a[i] - r[i]).powi(2)).sum::<f64>())
        .sum();
    (s / n as f64).sqrt()
}

/// The largest gap between the angles the two predictions fly on a
/// combined step of `step` rad on the full plant.
fn prediction_gap(step: f64) -> f64 {
    let fly = |p| {
        flight(
            &settings(p, RotorLimits::Boxes),
            PlantModel::Full,
            2.0,
            [step; 3],
        )
    };
    let (thesis, rigid) = (fly(NmpcPrediction::Thesis), fly(NmpcPrediction::RigidBody));
    thesis
        .attitude
        .iter()
        .zip(&rigid.attitude)
        .flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn near_hover_both_predictions_fly_alike() {
    // The models differ by T(η) − I (of the order of the angles) acting on
    // the rates and by the rates' products (ω²): second order in the step,
    // so halving the step quarters the gap (a first-order difference would
    // halve it).
    let gaps = [0.0125, 0.025, 0.05].map(prediction_gap);
    println!(
        "largest angle gap at steps of 0.0125, 0.025, 0.05 rad: {:.2e}, {:.2e}, {:.2e} rad",
        gaps[0], gaps[1], gaps[2]
    );
    for pair in gaps.windows(2) {
        assert!(pair[0] < 0.3 * pair[1], "not second order: {gaps:?}");
    }
    assert!(
        gaps[2] < 0.05 * 0.05,
        "the flights differ by {} rad",
        gaps[2]
    );
}

#[test]
fn on_the_full_plant_the_combined_60_degree_step_does_not_diverge() {
    let step = 60f64.to_radians();
    for rotor_limits in [RotorLimits::Boxes, RotorLimits::Coupled] {
        let fly = |p| flight(&settings(p, rotor_limits), PlantModel::Full, 4.0, [step; 3]);
        let (thesis, rigid) = (fly(NmpcPrediction::Thesis), fly(NmpcPrediction::RigidBody));
        let (exit_thesis, exit_rigid) = (envelope_exit(&thesis), envelope_exit(&rigid));
        assert_eq!(
            exit_rigid,
            rigid.attitude.len(),
            "{rotor_limits:?}: the rigid-body prediction leaves the envelope at t = {} s",
            rigid.t[exit_rigid.min(rigid.t.len() - 1)]
        );
        let last = rigid.attitude.last().expect("a flight");
        assert!(
            (0..3).all(|i| (last[i] - step).abs() < 0.02 * step),
            "{rotor_limits:?}: not at the step after 4 s: {last:?}"
        );
        // A flight that leaves the envelope ends there (as `quadmpc sim`
        // stops it): its RMSE is over what it flew. (Up to the thesis's
        // exit both fly the same torque-saturated rise.)
        let (a, b) = (
            rmse_over(&thesis, exit_thesis),
            rmse_over(&rigid, exit_rigid),
        );
        println!(
            "{rotor_limits:?}: thesis prediction RMSE {a:.3} rad up to t = {:.3} s, \
             rigid body {b:.3} rad over {:.1} s",
            thesis.t[exit_thesis.min(thesis.t.len() - 1)],
            rigid.t.len() as f64 * rigid.dt
        );
        assert!(
            b < a,
            "{rotor_limits:?}: RMSE {b} not below the thesis's {a}"
        );
    }
}

#[test]
fn the_angle_rows_hold_with_the_rigid_body_prediction() {
    // A roll step beyond the limit (pitch stays level: at θ = ±π/2 the
    // Euler angles of the plant and of the model are singular).
    let peak = |angle_limits| {
        let s = MpcSettings {
            angle_limits,
            ..settings(NmpcPrediction::RigidBody, RotorLimits::Boxes)
        };
        let tr = flight(&s, PlantModel::Full, 4.0, [3.0, 0.0, 0.0]);
        tr.attitude.iter().map(|a| a[0].abs()).fold(0.0, f64::max)
    };
    let (limited, free) = (peak(true), peak(false));
    println!("roll peak with the angle rows {limited:.4} rad, without {free:.4} rad");
    // Soft limits, quadratic penalty: exceeded by milliradians at most.
    assert!(limited < FRAC_PI_2 + 0.01, "peak {limited} rad");
    assert!(
        limited > FRAC_PI_2 - 0.05,
        "should ride the limit, peak {limited}"
    );
    assert!(
        free > 2.5,
        "without the rows the reference is reached, peak {free}"
    );
}

/// The largest gap between the torques commanded and those the mixer
/// delivers, relative to the commanded torques' size.
fn delivery_gap(tr: &Trace) -> f64 {
    let mixer = Mixer::new(&VehicleParams::default());
    let gap = |u: &[f64; 4]| {
        let got = mixer.saturate(*u);
        let size = u[1..].iter().fold(1e-9_f64, |m, t| m.max(t.abs()));
        (1..4)
            .map(|i| (got[i] - u[i]).abs() / size)
            .fold(0.0, f64::max)
    };
    tr.commanded.iter().map(gap).fold(0.0, f64::max)
}

#[test]
fn the_rotor_rows_hold_with_the_rigid_body_prediction() {
    let fly = |rotor_limits| {
        let s = settings(NmpcPrediction::RigidBody, rotor_limits);
        delivery_gap(&flight(&s, PlantModel::Full, 2.0, [1.0; 3]))
    };
    let (boxes, coupled) = (fly(RotorLimits::Boxes), fly(RotorLimits::Coupled));
    println!("delivered torque gap: boxes {boxes:.3}, coupled {coupled:.1e}");
    assert!(
        boxes > 0.05,
        "the boxes should ask for what the rotors lack"
    );
    assert!(
        coupled <= 1e-6,
        "delivered torque off by {coupled} relative"
    );
}

/// Holds (0.4, −0.3, 0.5) rad on the full plant under a constant body
/// torque from the start, the estimate's disturbance d being its true
/// Euler-angle acceleration T·I⁻¹·torque; returns the largest attitude
/// error over the last 0.5 s of 3 s, rad, summed over the axes.
fn steady_error_under_a_torque(offset_free: bool) -> f64 {
    const REFERENCE: [f64; 3] = [0.4, -0.3, 0.5];
    const TORQUE_NM: [f64; 3] = [0.15, -0.15, 0.02];
    let v = VehicleParams::default();
    let s = MpcSettings {
        offset_free,
        ..settings(NmpcPrediction::RigidBody, RotorLimits::Boxes)
    };
    let mut ctrl = build(ControllerKind::Nmpc, &s, &FallbackSettings::default(), &v).unwrap();
    let mut plant = Plant::new(PlantModel::Full, &v, 0.001, true);
    let torque = Vector3::from(TORQUE_NM);
    let inertia = Vector3::from(v.inertia_kg_m2);
    let (mut applied, mut last) = ([v.weight_n(), 0.0, 0.0, 0.0], 0.0_f64);
    for k in 0..300 {
        let st = plant.state();
        let t = euler_rate_matrix(st.attitude[0], st.attitude[1]);
        let d = t * torque.component_div(&inertia);
        let est = StateEstimate {
            attitude: st.attitude,
            euler_rates: st.euler_rates,
            angular_accel_disturbance: [d.x, d.y, d.z],
            applied,
            ..Default::default()
        };
        let cmd = AttitudeCommand {
            thrust: v.weight_n(),
            roll: REFERENCE[0],
            pitch: REFERENCE[1],
            yaw: REFERENCE[2],
            ..Default::default()
        };
        let u = ctrl.step(&cmd, &est).u;
        let pushed = [0, 1, 2, 3].map(|i| {
            if i == 0 {
                u[0]
            } else {
                u[i] + TORQUE_NM[i - 1]
            }
        });
        let got = plant.advance(pushed, s.ts_s);
        applied = [0, 1, 2, 3].map(|i| {
            if i == 0 {
                got[0]
            } else {
                got[i] - TORQUE_NM[i - 1]
            }
        });
        if k >= 250 {
            let a = plant.state().attitude;
            last = last.max((0..3).map(|i| (a[i] - REFERENCE[i]).abs()).sum());
        }
    }
    last
}

/// The NMPC has no integrator: without d a constant torque leaves an
/// offset; with d in the body-rate rows as T⁻¹·d its model is exact at rest
/// and the offset goes (measured 4.8e-2 rad without, 7e-10 with). A d
/// entered in the wrong frame, as the Euler-angle acceleration itself,
/// leaves 1.8e-2 rad here and fails.
#[test]
fn offset_free_with_the_rigid_body_leaves_no_steady_offset() {
    let (off, on) = (
        steady_error_under_a_torque(false),
        steady_error_under_a_torque(true),
    );
    println!("steady error without d {off:.2e} rad, with d {on:.2e} rad");
    assert!(off > 1e-3, "the torque must leave an offset: {off}");
    assert!(on < off / 100.0, "{on} vs {off}");
}
