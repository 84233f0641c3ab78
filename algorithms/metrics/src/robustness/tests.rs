use super::*;
use shared_types::scenario::Scenario;

fn plan(extra: &str) -> FlightPlan {
    let src = format!(
        r#"
name = "t"
[reference]
duration_s = 10.0
path_start_s = 2.0
{extra}
[[experiments]]
name = "e"
kind = "tracking"
trajectories = ["circle"]
controllers = ["lmpc"]
"#
    );
    Scenario::parse(&src).unwrap().flights().remove(0)
}

/// Rows every 0.01 s on the reference (0, 0, 3), from the ground, with the
/// vehicle displaced along x by `offset(t)` and at height `z(t)`.
fn rows(offset: impl Fn(f64) -> f64, z: impl Fn(f64) -> f64) -> Vec<TelemetryRow> {
    (0..1000)
        .map(|k| {
            let t = k as f64 * 0.01;
            TelemetryRow {
                tick: k,
                t_s: t,
                ref_z_m: 3.0,
                x_m: offset(t),
                z_m: z(t),
                rotor1_rpm: 3000.0,
                rotor2_rpm: 3000.0,
                rotor3_rpm: 3000.0,
                rotor4_rpm: 3000.0,
                ..Default::default()
            }
        })
        .collect()
}

fn at_height(t: f64) -> f64 {
    if t < 1.0 { 3.0 * t } else { 3.0 }
}

#[test]
fn a_flight_within_the_thesis_has_no_record() {
    assert!(robustness(&plan(""), &rows(|_| 0.0, at_height), None).is_none());
}

#[test]
fn each_timed_disturbance_is_judged_until_the_next() {
    let p = plan(
        r#"
[[pushes]]
at_s = 3.0
duration_s = 0.1
force_n = [5.0, 0.0, 0.0]
[wind]
steps = [{ at_s = 6.0, change_m_s = [0.0, 4.0, 0.0] }]
"#,
    );
    // Thrown 0.3 m off at 3 s and back by 4 s; 0.2 m off from 6 s to the end.
    let offset = |t: f64| match t {
        t if (3.0..4.0).contains(&t) => 0.3 * (1.0 - (t - 3.0)),
        t if t >= 6.0 => 0.2,
        _ => 0.0,
    };
    let m = robustness(&p, &rows(offset, at_height), None).unwrap();
    assert_eq!(m.recoveries.len(), 2);
    let (push, step) = (&m.recoveries[0], &m.recoveries[1]);
    assert!(push.what.starts_with("push"), "{}", push.what);
    assert!((push.recovery.peak_err_m - 0.3).abs() < 1e-9);
    // Back within 5 cm when 0.3 (1 − τ) = 0.05: τ = 5/6 s.
    let back = push.recovery.back_within_s.unwrap();
    assert!((back - 5.0 / 6.0).abs() < 0.011, "{back}");
    assert!(step.what.starts_with("wind step"), "{}", step.what);
    assert_eq!(step.recovery.back_within_s, None);
    assert!(!m.failed);
    // The take-off before the path's start is not counted.
    assert!((m.max_err - 0.3).abs() < 1e-9, "{}", m.max_err);
}

#[test]
fn coming_down_after_take_off_is_a_failure() {
    let p = plan("[plant]\nmodel = \"full\"\n");
    let z = |t: f64| if t < 5.0 { at_height(t) } else { 0.0 };
    let m = robustness(&p, &rows(|_| 0.0, z), None).unwrap();
    assert!(m.failed);
    assert_eq!(m.failure.as_deref(), Some("touched the ground at 5.00 s"));
    // Sitting on the ground before take-off is not.
    let m = robustness(&p, &rows(|_| 0.0, at_height), None).unwrap();
    assert!(!m.failed, "{:?}", m.failure);
}

#[test]
fn a_rotor_at_a_limit_counts_as_saturated() {
    let p = plan("[plant]\nmodel = \"full\"\n");
    let mut r = rows(|_| 0.0, at_height);
    for row in r.iter_mut().take(250) {
        row.rotor2_rpm = 0.0;
    }
    let m = robustness(&p, &r, None).unwrap();
    assert!((m.rotor_sat_frac - 0.25).abs() < 1e-12);
}
