use super::*;
use shared_types::outputs::{AttitudeMetrics, Rpy, TrackingMetrics, Xyz};
use shared_types::thesis;

fn tracking(ctrl: &str, rmse: f64, ff: bool) -> TrackingMetrics {
    TrackingMetrics {
        flight: format!("tracking/circle/{ctrl}{}", if ff { "/ff" } else { "" }),
        trajectory: "circle".into(),
        controller: ctrl.into(),
        position_feedforward: ff,
        rmse_m: Xyz {
            x: rmse,
            y: rmse,
            z: 0.01,
        },
        ts_s: 0.01,
        np: 30,
        nc: 6,
        complete: true,
        ..Default::default()
    }
}

#[test]
fn report_numbers_are_those_of_the_metrics() {
    let mut m = RunMetrics::new("unit", "lock-step");
    m.tracking = vec![
        tracking("lmpc", 0.3123, false),
        tracking("fbl-lmpc", 0.2234, false),
        tracking("nmpc", 0.1345, false),
        tracking("nmpc", 0.0456, true),
    ];
    m.attitude = vec![AttitudeMetrics {
        flight: "attitude-thesis/step/lmpc".into(),
        test: "step".into(),
        controller: "lmpc".into(),
        overshoot_pct: Rpy {
            roll: 12.34,
            pitch: 5.678,
            yaw: 0.0,
        },
        ts_s: thesis::ATTITUDE_SETTINGS.ts_s,
        np: thesis::ATTITUDE_SETTINGS.np,
        nc: thesis::ATTITUDE_SETTINGS.nc,
        ..Default::default()
    }];
    let md = render(&m, None, &[]);
    for v in ["0.312", "0.223", "0.135", "0.0456", "12.3", "5.68"] {
        assert!(md.contains(v), "{v} missing from the report");
    }
    // Thesis figures are beside ours.
    let lmpc = ControllerKind::Lmpc;
    let overshoot = thesis::step_transient(lmpc).unwrap().overshoot_pct.roll;
    assert!(
        md.contains(&format!("12.3 \\| {}", num(overshoot))),
        "thesis LMPC roll overshoot"
    );
    let circle = thesis::tracking_rmse_pct("circle", lmpc).unwrap();
    assert!(md.contains(&num(circle.x)), "thesis LMPC circle RMSE x");
    assert!(md.contains("**holds**"));
    assert!(md.contains("feed-forward"));
}

#[test]
fn broken_ordering_is_reported_as_such() {
    let mut m = RunMetrics::new("unit", "lock-step");
    m.tracking = vec![
        tracking("lmpc", 0.1, false),
        tracking("fbl-lmpc", 0.2, false),
        tracking("nmpc", 0.3, false),
    ];
    assert!(render(&m, None, &[]).contains("**does not hold** here"));
}

#[test]
fn scenario_warnings_qualify_the_envelope_line_or_close_the_discussion() {
    let mut m = RunMetrics::new("unit", "lock-step");
    m.tracking = vec![tracking("lmpc", 0.1, false)];
    let warned = ["too fast".to_string()];
    let said = "- The scenario asks for what the vehicle may not do (warnings of `quadmpc check`): `too fast`.";
    let held = render(&m, None, &warned);
    assert!(
        held.contains(&format!(
            "{said} Every flight still finished inside the flight envelope.\n"
        )),
        "{held}"
    );
    m.tracking[0].diverged = true;
    let lost = render(&m, None, &warned);
    assert!(
        lost.contains("- Diverged: `tracking/circle/lmpc` (no diagnosis).\n"),
        "{lost}"
    );
    assert!(lost.ends_with(&format!("{said}\n")), "{lost}");
}

#[test]
fn the_load_conclusions_are_set_against_each_mpcs_compute() {
    use shared_types::outputs::{FlightServices, ServiceMetrics};
    let mut m = RunMetrics::new("unit", "lock-step");
    for (ctrl, median, p99) in [("fbl-lmpc", 4.0, 20.0), ("nmpc", 40.0, 12_000.0)] {
        let t = tracking(ctrl, 0.1, false);
        let mut s = FlightServices {
            flight: t.flight.clone(),
            ..Default::default()
        };
        let mut mpc = ServiceMetrics::default();
        (mpc.compute_us.median, mpc.compute_us.p99) = (median, p99);
        s.services.insert("attitude-mpc".into(), mpc);
        m.tracking.push(t);
        m.services.push(s);
    }
    let md = render(&m, None, &[]);
    let line = md
        .lines()
        .find(|l| l.starts_with("- **Compute per tick**"))
        .expect("a load line");
    // 12 ms of a 10 ms tick.
    assert!(
        line.contains("its worst tick **misses** its deadline"),
        "{line}"
    );
    assert!(line.contains("NMPC's median is 10× FBL+LMPC's"), "{line}");
}

#[test]
fn a_gap_to_the_thesis_beyond_twice_gets_a_row_with_what_tests_it() {
    let mut m = RunMetrics::new("unit", "lock-step");
    let lmpc = ControllerKind::Lmpc;
    let t = thesis::step_transient(lmpc).unwrap();
    let step = |flight: &str, ts_s: f64, roll: f64| AttitudeMetrics {
        flight: flight.into(),
        test: "step".into(),
        controller: "lmpc".into(),
        trace_step_s: Some(0.001),
        overshoot_pct: Rpy {
            roll,
            ..t.overshoot_pct
        },
        overshoot_sampled_pct: Rpy {
            roll,
            ..t.overshoot_pct
        },
        settling_s: Rpy {
            roll: Some(t.settling_s.roll),
            pitch: Some(t.settling_s.pitch),
            yaw: Some(t.settling_s.yaw),
        },
        effort_signed_abs: thesis::attitude_effort_signed("step", lmpc).unwrap(),
        ts_s,
        np: thesis::ATTITUDE_SETTINGS.np,
        nc: thesis::ATTITUDE_SETTINGS.nc,
        ..Default::default()
    };
    m.attitude = vec![
        step("attitude-thesis/step/lmpc", 0.1, 4.99),
        step("attitude-tracking/step/lmpc", 0.01, 6.1),
    ];
    let md = render(&m, None, &[]);
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| `attitude-thesis/step/lmpc`"))
        .collect();
    assert_eq!(rows.len(), 1, "{md}");
    let row = rows[0];
    for part in [
        "overshoot φ (%)",
        "| 4.99 | 54.9 | 11 |",
        "at the controller's samples (`attitude-thesis/step/lmpc`): 4.99, still beyond",
        "Ts 0.01 s, Np 20, Nc 3 (`attitude-tracking/step/lmpc`): 6.1, still beyond",
        "**unexplained**",
    ] {
        assert!(row.contains(part), "{part} not in {row}");
    }
}
