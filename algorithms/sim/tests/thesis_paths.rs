//! The flight core's proof: the thesis's paths flown in-process with the
//! gains of `scenarios/thesis.toml`, with bounded error and no divergence.

use quadmpc_sim::{FlightMetrics, FlightResult, SimError, fly};
use shared_types::ControllerKind;
use shared_types::outputs::TrackingMetrics;
use shared_types::scenario::{FlightPlan, SampleInterpolation, Scenario};

fn thesis() -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/thesis.toml");
    Scenario::parse(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn plan(s: &Scenario, name: &str) -> FlightPlan {
    s.flights()
        .into_iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no flight {name} in thesis.toml"))
}

fn tracking(r: &FlightResult) -> &TrackingMetrics {
    match &r.metrics {
        FlightMetrics::Tracking(m) => m,
        FlightMetrics::Attitude(_) => panic!("{} is not a tracking flight", r.flight),
    }
}

/// Largest horizontal error once the vehicle is on the path (after the
/// take-off step and the thesis's jump onto the path have settled).
fn max_horizontal_error_after(r: &FlightResult, t0: f64) -> f64 {
    r.telemetry
        .iter()
        .filter(|row| row.t_s >= t0)
        .map(|row| (row.ref_x_m - row.x_m).hypot(row.ref_y_m - row.y_m))
        .fold(0.0, f64::max)
}

fn check_flight(r: &FlightResult, rmse_xy: f64, rmse_z: f64, steady_err: f64) {
    let m = tracking(r);
    assert!(
        !m.diverged && r.divergence.is_none(),
        "{}: {:?}",
        r.flight,
        m.diagnosis
    );
    assert_eq!(m.ticks, 4300, "{}: the whole 43 s flown", r.flight);
    assert!(
        m.rmse_m.x < rmse_xy && m.rmse_m.y < rmse_xy,
        "{}: {:?}",
        r.flight,
        m.rmse_m
    );
    assert!(m.rmse_m.z < rmse_z, "{}: {:?}", r.flight, m.rmse_m);
    let e = max_horizontal_error_after(r, 10.0);
    assert!(
        e < steady_err,
        "{}: {e:.3} m off the path after 10 s",
        r.flight
    );
    // No limit cycle against the torque limits.
    let sat = m.torque_sat_frac;
    assert!(
        sat.u2.max(sat.u3).max(sat.u4) < 0.02,
        "{}: {:?}",
        r.flight,
        sat
    );
}

#[test]
fn circle_at_3m_flies_with_the_fallback_pd() {
    let s = thesis();
    let r = fly(
        &plan(&s, "tracking/circle/lmpc/sigma=0"),
        Some(ControllerKind::FallbackPd),
    )
    .unwrap();
    assert_eq!(r.controller, ControllerKind::FallbackPd);
    assert!(
        r.telemetry
            .iter()
            .all(|row| row.controller == "fallback-pd")
    );
    // x = 2 sin 0.3τ, y = 2 − 2 cos 0.3τ at 0.6 m/s: 0.2 m RMSE, mostly the
    // following error of a P outer loop without feed-forward (v / kp = 0.3 m).
    check_flight(&r, 0.25, 0.35, 0.35);
    // It holds 3 m once up.
    let late: Vec<_> = r.telemetry.iter().filter(|row| row.t_s > 5.0).collect();
    assert!(late.iter().all(|row| (row.z_m - 3.0).abs() < 0.05));
}

/// Path, RMSE bound per horizontal axis and for z (m), and the largest
/// horizontal error after 10 s (m). The off-path bounds are the outer loop's
/// following error v/kp (kp = 2; circle 0.6 m/s, helix 2 m/s, figure-eight up
/// to 1.4 m/s) plus 20 %; the z RMSE is mostly the take-off step.
const PATHS: [(&str, f64, f64, f64); 3] = [
    ("circle", 0.25, 0.35, 0.36),
    ("helix", 0.8, 0.15, 1.2),
    ("figure-eight", 0.4, 0.1, 0.85),
];

#[test]
fn all_thesis_paths_fly_with_the_fallback_pd_with_and_without_disturbance() {
    let s = thesis();
    for (path, rmse_xy, rmse_z, steady) in PATHS {
        for sigma in ["0", "0.02"] {
            let p = plan(&s, &format!("tracking/{path}/nmpc/sigma={sigma}"));
            let r = fly(&p, Some(ControllerKind::FallbackPd)).unwrap();
            check_flight(&r, rmse_xy, rmse_z, steady);
        }
    }
}

#[test]
fn feedforward_removes_most_of_the_following_error() {
    let s = thesis();
    let without = fly(
        &plan(&s, "tracking/circle/lmpc/sigma=0"),
        Some(ControllerKind::FallbackPd),
    )
    .unwrap();
    let with = fly(
        &plan(&s, "tracking-feedforward/circle/lmpc/ff"),
        Some(ControllerKind::FallbackPd),
    )
    .unwrap();
    let (a, b) = (tracking(&without).rmse_m, tracking(&with).rmse_m);
    assert!(
        b.x < 0.25 * a.x && b.y < 0.25 * a.y,
        "without {a:?}, with {b:?}"
    );
    assert!(tracking(&with).position_feedforward);
}

/// Each MPC flies every thesis path with the same position gains.
#[test]
fn all_thesis_paths_fly_with_each_mpc() {
    let s = thesis();
    for kind in ControllerKind::THESIS {
        for (path, rmse_xy, rmse_z, steady) in PATHS {
            let p = plan(&s, &format!("tracking/{path}/{}/sigma=0", kind.name()));
            let r = fly(&p, None).unwrap();
            assert_eq!(r.controller, kind);
            assert!(r.telemetry.iter().all(|row| row.controller == kind.name()));
            check_flight(&r, rmse_xy, rmse_z, steady);
        }
    }
}

#[test]
fn telemetry_rows_follow_the_control_ticks() {
    let s = thesis();
    let r = fly(
        &plan(&s, "tracking/helix/lmpc/sigma=0"),
        Some(ControllerKind::FallbackPd),
    )
    .unwrap();
    for (k, row) in r.telemetry.iter().enumerate() {
        assert_eq!(row.tick, k as u64);
        assert!((row.t_s - k as f64 * 0.01).abs() < 1e-9);
    }
    // The thesis script: on the ground before 1 s, at the first height (0 for the
    // helix) over the origin until 2 s, then on the path from (2, 0, 0).
    let at = |t: f64| &r.telemetry[(t / 0.01).round() as usize];
    assert_eq!((at(0.5).ref_x_m, at(0.5).ref_z_m), (0.0, 0.0));
    assert_eq!((at(1.5).ref_x_m, at(1.5).ref_z_m), (0.0, 0.0));
    assert!((at(2.0).ref_x_m - 2.0).abs() < 1e-12);
    // Sampled every 0.1 s, straight lines in between (as Simulink plays the
    // script's timeseries): no staircase.
    let chord = 0.5 * (at(12.3).ref_x_m + at(12.4).ref_x_m);
    assert!((at(12.35).ref_x_m - chord).abs() < 1e-12);
    assert_ne!(at(12.31).ref_x_m, at(12.32).ref_x_m);
    // Weight carried at rest on the ground before take-off.
    assert!((at(0.5).u1_n - s.vehicle.weight_n()).abs() < 1e-9);
}

/// RMS of the roll and pitch torques once on the circle, N·m.
fn tilt_torque_rms(r: &FlightResult) -> f64 {
    let rows: Vec<_> = r.telemetry.iter().filter(|row| row.t_s >= 5.0).collect();
    let sum: f64 = rows
        .iter()
        .map(|row| row.u2_nm.powi(2) + row.u3_nm.powi(2))
        .sum();
    (sum / rows.len() as f64).sqrt()
}

#[test]
fn a_staircase_reference_makes_the_tilt_torques_saw_and_the_interpolated_one_does_not() {
    // The circle needs almost no roll/pitch torque (its tilt changes at
    // 0.3 rad/s). Held 0.1 s samples make each step a jump of the position
    // loop's tilt command, which the attitude MPC answers with a torque
    // pulse every sample; interpolated samples leave only what the path needs.
    let mut s = thesis();
    let name = "tracking/circle/lmpc/sigma=0";
    let linear = fly(&plan(&s, name), None).unwrap();
    s.reference.interpolation = SampleInterpolation::Hold;
    let held = fly(&plan(&s, name), None).unwrap();
    let (l, h) = (tilt_torque_rms(&linear), tilt_torque_rms(&held));
    assert!(l < 0.005, "interpolated reference: {l} N·m RMS");
    assert!(h > 10.0 * l, "held reference: {h} N·m RMS vs {l}");
}

#[test]
fn a_reference_beyond_the_envelope_is_diagnosed() {
    // An attitude step of 1.7 rad asks for more than |φ| < π/2: the vehicle
    // follows it out of the envelope and the flight stops with the quantity named.
    let src = r#"
name = "beyond"
[attitude_tests]
step_rad = 1.7
duration_s = 5.0
[[experiments]]
name = "a"
kind = "attitude"
tests = ["step"]
controllers = ["lmpc"]
"#;
    let s = Scenario::parse(src).unwrap();
    let p = s.flights().remove(0);
    let r = fly(&p, Some(ControllerKind::FallbackPd)).unwrap();
    let d = r.divergence.clone().expect("diverged");
    assert!(d.quantity == "roll" || d.quantity == "pitch", "{d:?}");
    assert!(d.value.abs() >= std::f64::consts::FRAC_PI_2, "{d:?}");
    assert!(d.tick > 10 && d.tick < p.ticks(), "{d:?}");
    assert_eq!(
        r.telemetry.len() as u64,
        d.tick,
        "the flight stops at the divergence"
    );
    let FlightMetrics::Attitude(m) = &r.metrics else {
        panic!("attitude flight")
    };
    assert!(m.diverged);
    assert!(
        m.diagnosis.as_deref().unwrap().contains(d.quantity),
        "{:?}",
        m.diagnosis
    );
}

#[test]
fn an_impossible_sample_time_is_an_error() {
    let mut p = plan(&thesis(), "tracking/circle/lmpc/sigma=0");
    p.plant.step_s = 0.003;
    assert_eq!(p.ts_s(), 0.01);
    match fly(&p, Some(ControllerKind::FallbackPd)) {
        Err(SimError::Plan { message, .. }) => assert!(message.contains("multiple"), "{message}"),
        other => panic!("expected a plan error, got {:?}", other.map(|r| r.flight)),
    }
}
