//! The three attitude MPCs in closed loop with the thesis plant (attitude
//! only), and the properties docs/thesis.md, 'Controllers', asks of them.

mod common;

use common::{fly, max_abs_torque, rmse};
use quadmpc_control::fbl::fbl_torques;
use quadmpc_control::{AttitudeController, build};
use quadmpc_model::AttitudeCoefficients;
use shared_types::scenario::{FallbackSettings, FblInputLimits, MpcSettings, NmpcMode};
use shared_types::{
    AttitudeCommand, ControllerKind, SolveStatus, Stamp, StateEstimate, VehicleParams, VehicleState,
};
use std::f64::consts::FRAC_PI_2;

fn thesis_settings() -> MpcSettings {
    MpcSettings {
        ts_s: 0.1,
        np: 20,
        nc: 3,
        ..MpcSettings::default()
    }
}

fn tracking_settings(kind: ControllerKind) -> MpcSettings {
    MpcSettings {
        ts_s: 0.01,
        np: if kind == ControllerKind::Nmpc { 20 } else { 30 },
        nc: 6,
        ..MpcSettings::default()
    }
}

/// Every controller variant, with its label.
fn variants(
    base: impl Fn(ControllerKind) -> MpcSettings,
) -> Vec<(String, ControllerKind, MpcSettings)> {
    let mut v = Vec::new();
    v.push((
        "lmpc".into(),
        ControllerKind::Lmpc,
        base(ControllerKind::Lmpc),
    ));
    for limits in [FblInputLimits::Clip, FblInputLimits::StateDependent] {
        let mut s = base(ControllerKind::FblLmpc);
        s.input_limits = limits;
        v.push((format!("fbl-lmpc {limits:?}"), ControllerKind::FblLmpc, s));
    }
    for mode in [NmpcMode::Rti, NmpcMode::Converged] {
        let mut s = base(ControllerKind::Nmpc);
        s.mode = mode;
        v.push((format!("nmpc {mode:?}"), ControllerKind::Nmpc, s));
    }
    v
}

fn all_variants() -> Vec<(String, ControllerKind, MpcSettings)> {
    let mut v = variants(|_| thesis_settings());
    v.extend(variants(tracking_settings));
    v
}

fn controller(
    kind: ControllerKind,
    s: &MpcSettings,
    v: &VehicleParams,
) -> Box<dyn AttitudeController> {
    build(kind, s, &FallbackSettings::default(), v).expect("valid settings")
}

fn estimate(tick: u64, x: [f64; 6], applied: [f64; 4]) -> StateEstimate {
    StateEstimate {
        stamp: Stamp::new(tick, 0.0),
        attitude: [x[0], x[2], x[4]],
        euler_rates: [x[1], x[3], x[5]],
        applied,
        ..Default::default()
    }
}

fn command(v: &VehicleParams, r: [f64; 3]) -> AttitudeCommand {
    AttitudeCommand {
        thrust: v.weight_n(),
        roll: r[0],
        pitch: r[1],
        yaw: r[2],
        ..Default::default()
    }
}

#[test]
fn each_controller_holds_hover() {
    let v = VehicleParams::default();
    for (label, kind, s) in all_variants() {
        let mut c = controller(kind, &s, &v);
        let tr = fly(
            c.as_mut(),
            &v,
            s.ts_s,
            2.0,
            &VehicleState::default(),
            |_| [0.0; 3],
        );
        for (k, u) in tr.commanded.iter().enumerate() {
            assert!(
                u[1..].iter().all(|t| t.abs() < 1e-6),
                "{label}: torque {u:?} at step {k}"
            );
            assert_eq!(u[0], v.weight_n(), "{label}: thrust passes through");
        }
        let last = tr.attitude.last().unwrap();
        assert!(
            last.iter().all(|a| a.abs() < 1e-6),
            "{label}: drifted to {last:?}"
        );
    }
}

#[test]
fn one_rad_steps_and_sines_are_tracked() {
    let v = VehicleParams::default();
    for (label, kind, s) in all_variants() {
        let mut c = controller(kind, &s, &v);
        let tr = fly(
            c.as_mut(),
            &v,
            s.ts_s,
            6.0,
            &VehicleState::default(),
            |_| [1.0; 3],
        );
        // Settled well inside the 2 % band by the end.
        let last = tr.attitude.last().unwrap();
        assert!(
            last.iter().all(|a| (a - 1.0).abs() < 0.005),
            "{label}: ended at {last:?}"
        );
        let mut c = controller(kind, &s, &v);
        let tr = fly(
            c.as_mut(),
            &v,
            s.ts_s,
            10.0,
            &VehicleState::default(),
            |t| [t.sin(); 3],
        );
        for axis in 0..3 {
            // Mostly the lag of a reference held constant over the horizon:
            // about one sample plus the transient.
            let e = rmse(&tr, axis);
            assert!(e < 0.2, "{label}: sine RMSE {e} on axis {axis}");
        }
    }
}

#[test]
fn torque_limits_are_never_exceeded() {
    let v = VehicleParams::default();
    let lim = v.torque_limits_nm();
    for (label, kind, s) in all_variants() {
        for r in [[1.4, -1.4, 2.5], [-1.0, 1.0, -3.0]] {
            let mut c = controller(kind, &s, &v);
            let tr = fly(c.as_mut(), &v, s.ts_s, 3.0, &VehicleState::default(), |_| r);
            for (i, l) in lim.iter().enumerate() {
                let m = max_abs_torque(&tr, i + 1);
                assert!(m <= l + 1e-12, "{label}: |U{}| = {m} > {l}", i + 2,);
            }
            // The limits are reached, so a violation would show.
            let yaw = max_abs_torque(&tr, 3);
            assert!(
                yaw > 0.99 * lim[2],
                "{label}: yaw torque never saturates ({yaw})"
            );
        }
    }
}

#[test]
fn angle_limits_hold_under_a_large_step() {
    let v = VehicleParams::default();
    for (label, kind, s) in all_variants() {
        let mut c = controller(kind, &s, &v);
        let tr = fly(
            c.as_mut(),
            &v,
            s.ts_s,
            4.0,
            &VehicleState::default(),
            |_| [3.0, -3.0, 0.0],
        );
        let peak = tr
            .attitude
            .iter()
            .map(|a| a[0].abs().max(a[1].abs()))
            .fold(0.0, f64::max);
        // With `clip` the QP plans decelerations the torques cannot give,
        // so its angle limits are no guarantee (the thesis's approach: it
        // peaks near 1.9 rad here); every other variant plans within them.
        if s.input_limits != FblInputLimits::Clip || kind != ControllerKind::FblLmpc {
            // Soft limits, quadratic penalty: exceeded by milliradians at most.
            assert!(peak < FRAC_PI_2 + 0.01, "{label}: peak {peak} rad");
            assert!(
                peak > FRAC_PI_2 - 0.05,
                "{label}: should ride the limit, peak {peak}"
            );
        }

        let unlimited = MpcSettings {
            angle_limits: false,
            ..s.clone()
        };
        let mut c = controller(kind, &unlimited, &v);
        let tr = fly(
            c.as_mut(),
            &v,
            s.ts_s,
            4.0,
            &VehicleState::default(),
            |_| [3.0, -3.0, 0.0],
        );
        let peak = tr.attitude.iter().map(|a| a[0].abs()).fold(0.0, f64::max);
        assert!(
            peak > 2.5,
            "{label}: without limits the reference is reached, peak {peak}"
        );
    }
}

#[test]
fn lmpc_and_nmpc_agree_on_a_small_step() {
    // Small angles and rates: the coupling terms are second order.
    let v = VehicleParams::default();
    for base in [thesis_settings(), tracking_settings(ControllerKind::Nmpc)] {
        let mut lmpc = controller(ControllerKind::Lmpc, &base, &v);
        let mut nmpc = controller(ControllerKind::Nmpc, &base, &v);
        let r = [0.05, -0.04, 0.03];
        let a = fly(
            lmpc.as_mut(),
            &v,
            base.ts_s,
            2.0,
            &VehicleState::default(),
            |_| r,
        );
        let b = fly(
            nmpc.as_mut(),
            &v,
            base.ts_s,
            2.0,
            &VehicleState::default(),
            |_| r,
        );
        let diff = a
            .attitude
            .iter()
            .zip(&b.attitude)
            .flat_map(|(x, y)| (0..3).map(move |i| (x[i] - y[i]).abs()))
            .fold(0.0, f64::max);
        assert!(
            diff < 1e-4,
            "Ts {}: LMPC and NMPC differ by {diff} rad",
            base.ts_s
        );
    }
}

#[test]
fn nmpc_first_move_equals_lmpc_on_a_linear_model() {
    // Ixx = Iyy = Izz makes a1 = a3 = a5 = 0: the attitude model is linear,
    // RK4 is exact on it, and one Gauss–Newton QP is the LMPC's QP.
    let v = VehicleParams {
        inertia_kg_m2: [0.025; 3],
        ..Default::default()
    };
    let cases = [
        // Interior: no limit active.
        (
            [0.1, 0.5, -0.2, -0.3, 0.05, 0.2],
            [0.0, 0.2, -0.01, 0.005],
            [0.15, -0.1, 0.1],
        ),
        // Torque limits active.
        ([0.0; 6], [0.0; 4], [1.0, -1.0, 1.0]),
        // Near the roll limit and moving towards it: the angle rows act.
        (
            [1.45, 2.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 0.5, 0.0, 0.0],
            [1.5, 0.0, 0.0],
        ),
    ];
    for base in [thesis_settings(), tracking_settings(ControllerKind::Lmpc)] {
        for (x, applied, r) in cases {
            let mut lmpc = controller(ControllerKind::Lmpc, &base, &v);
            let mut nmpc = controller(ControllerKind::Nmpc, &base, &v);
            let est = estimate(0, x, applied);
            let a = lmpc.step(&command(&v, r), &est);
            let b = nmpc.step(&command(&v, r), &est);
            assert_eq!(a.status, SolveStatus::Solved);
            assert_eq!(b.status, SolveStatus::Solved);
            for i in 1..4 {
                assert!(
                    (a.u[i] - b.u[i]).abs() < 1e-5,
                    "Ts {} case {x:?}: LMPC {:?} vs NMPC {:?}",
                    base.ts_s,
                    a.u,
                    b.u
                );
            }
        }
    }
}

/// A vehicle with strong coupling: a1 = −1, a3 = 1.5, a5 = −0.2.
fn coupled_vehicle() -> VehicleParams {
    VehicleParams {
        inertia_kg_m2: [0.02, 0.03, 0.05],
        ..Default::default()
    }
}

#[test]
fn fbl_map_cancels_the_coupling_exactly() {
    let c = AttitudeCoefficients::new(&coupled_vehicle());
    for (v, rates) in [
        ([3.0, -2.0, 1.0], [1.5, -2.5, 4.0]),
        ([0.0, 0.0, 0.0], [-3.0, 2.0, 5.0]),
        ([-10.0, 7.0, 0.5], [0.2, 0.3, -0.4]),
    ] {
        let u = fbl_torques(&c, v, rates);
        let acc = c.angular_acceleration(rates, u, 0.0);
        for i in 0..3 {
            assert!((acc[i] - v[i]).abs() < 1e-12, "axis {i}: {acc:?} vs {v:?}");
        }
    }
}

#[test]
fn fbl_removes_the_cross_coupling_that_lmpc_has_to_reject() {
    // Roll and yaw swing together; pitch is asked to stay at 0 but feels
    // θ̈ = a3·φ̇ψ̇ with a3 = 1.5. With the coupling cancelled, FBL+LMPC sees
    // three independent double integrators and pitch barely moves (what is
    // left comes from holding the torque over a sample while rates change).
    // Gentle references, so no rotor saturates and the cancellation is
    // what is being measured.
    let v = coupled_vehicle();
    let s = tracking_settings(ControllerKind::FblLmpc);
    let r = |t: f64| [0.5 * (2.0 * t).sin(), 0.0, 0.5 * (2.0 * t).sin()];
    let mut fbl = controller(ControllerKind::FblLmpc, &s, &v);
    let mut lmpc = controller(ControllerKind::Lmpc, &s, &v);
    let a = fly(fbl.as_mut(), &v, s.ts_s, 3.0, &VehicleState::default(), r);
    let b = fly(lmpc.as_mut(), &v, s.ts_s, 3.0, &VehicleState::default(), r);
    for tr in [&a, &b] {
        let sub = tr.applied.len() / tr.commanded.len();
        let cut = tr
            .commanded
            .iter()
            .zip(tr.applied.chunks(sub))
            .flat_map(|(c, ps)| {
                ps.iter()
                    .flat_map(move |p| (1..4).map(move |i| (c[i] - p[i]).abs()))
            })
            .fold(0.0, f64::max);
        assert!(cut < 1e-9, "the mixer saturated ({cut} N·m)");
    }
    let peak = |tr: &common::Trace| tr.attitude.iter().map(|x| x[1].abs()).fold(0.0, f64::max);
    let (p_fbl, p_lmpc) = (peak(&a), peak(&b));
    assert!(
        p_lmpc > 1e-4,
        "the coupling should disturb LMPC's pitch, peak {p_lmpc}"
    );
    assert!(
        p_fbl < 0.1 * p_lmpc,
        "FBL pitch peak {p_fbl} vs LMPC {p_lmpc}"
    );
}

#[test]
fn state_dependent_limits_keep_the_first_fbl_move_within_the_torques() {
    // With `state-dependent` bounds the QP's own first move maps back to
    // admissible torques; with `clip` it asks for more and is cut.
    let v = coupled_vehicle();
    let lim = v.torque_limits_nm();
    let est = estimate(
        0,
        [0.0, 3.0, 0.0, -2.0, 0.0, 4.0],
        [v.weight_n(), 0.0, 0.0, 0.0],
    );
    let cmd = command(&v, [1.0, 1.0, 1.0]);
    let mut s = tracking_settings(ControllerKind::FblLmpc);
    s.input_limits = FblInputLimits::StateDependent;
    let out = controller(ControllerKind::FblLmpc, &s, &v).step(&cmd, &est);
    assert_eq!(out.status, SolveStatus::Solved);
    for (i, l) in lim.iter().enumerate() {
        assert!(
            out.u[i + 1].abs() <= l * (1.0 + 1e-6),
            "U{}: {}",
            i + 2,
            out.u[i + 1]
        );
    }
    // Saturated on every axis: the bound, not the clip, did it.
    assert!(
        out.u[1..].iter().zip(lim).all(|(u, l)| u.abs() > 0.99 * l),
        "{:?}",
        out.u
    );
}

#[test]
fn nmpc_reports_iterations_and_status() {
    let v = VehicleParams::default();
    let est = estimate(0, [0.0; 6], [v.weight_n(), 0.0, 0.0, 0.0]);
    let cmd = command(&v, [1.0, -1.0, 0.5]);
    let mut s = thesis_settings();
    let out = controller(ControllerKind::Nmpc, &s, &v).step(&cmd, &est);
    assert_eq!(
        (out.status, out.iterations),
        (SolveStatus::Solved, 1),
        "RTI is one iteration"
    );

    s.mode = NmpcMode::Converged;
    let out = controller(ControllerKind::Nmpc, &s, &v).step(&cmd, &est);
    assert_eq!(out.status, SolveStatus::Solved);
    assert!(
        out.iterations >= 2 && out.iterations <= s.max_iterations,
        "{}",
        out.iterations
    );

    s.max_iterations = 1;
    let out = controller(ControllerKind::Nmpc, &s, &v).step(&cmd, &est);
    assert_eq!(
        (out.status, out.iterations),
        (SolveStatus::MaxIterations, 1)
    );
}

#[test]
fn a_failed_solve_falls_back_to_the_shifted_plan_and_recovers() {
    let v = VehicleParams::default();
    for kind in ControllerKind::THESIS {
        let s = MpcSettings {
            input_limits: FblInputLimits::StateDependent,
            ..thesis_settings()
        };
        let mut c = controller(kind, &s, &v);
        let cmd = command(&v, [0.5, 0.0, 0.0]);
        let mut applied = [v.weight_n(), 0.0, 0.0, 0.0];
        let first = c.step(&cmd, &estimate(0, [0.0; 6], applied));
        assert_eq!(first.status, SolveStatus::Solved);
        applied = first.u;
        let mut bad = estimate(1, [0.0; 6], applied);
        bad.attitude[0] = f64::NAN;
        let out = c.step(&cmd, &bad);
        assert_eq!(out.status, SolveStatus::FellBack, "{kind}");
        assert!(out.u.iter().all(|u| u.is_finite()), "{kind}: {:?}", out.u);
        // The shifted plan, not a hold of the applied command.
        assert!(
            out.u[1..] != applied[1..],
            "{kind}: {:?} vs {applied:?}",
            out.u
        );
        let next = c.step(&cmd, &estimate(2, [0.01, 0.1, 0.0, 0.0, 0.0, 0.0], out.u));
        assert_eq!(next.status, SolveStatus::Solved, "{kind} recovers");
    }
}

#[test]
fn bad_settings_are_rejected_with_a_reason() {
    let v = VehicleParams::default();
    for kind in ControllerKind::THESIS {
        let s = MpcSettings {
            nc: 40,
            np: 20,
            ..MpcSettings::default()
        };
        let err = build(kind, &s, &FallbackSettings::default(), &v)
            .err()
            .expect("nc > np");
        assert!(err.to_string().contains("nc"), "{err}");
        let s = MpcSettings {
            r: [0.1, 0.0, 0.1],
            ..MpcSettings::default()
        };
        assert!(build(kind, &s, &FallbackSettings::default(), &v).is_err());
    }
}
