//! The robustness scenarios of `scenarios/` through the process graph: each
//! disturbance kind (wind step, gust, sinusoid, turbulence, push, mismatch
//! with a payload) and each hard manoeuvre (recovery from 80° of roll, 45°
//! and 60° steps, a fast square and figure-eight), flown by all four
//! attitude controllers. Checked: every flight has its robustness record
//! and report.md its section; the records agree with the telemetry they
//! were computed from; and what the disturbances should do, they do —
//! offset-free control shortens a wind step's excursion and removes most of
//! a payload's altitude offset, the adaptive controller learns the heavier
//! vehicle.

use quadmpc_tests::{Finished, Run};
use shared_types::outputs::{RobustnessMetrics, RunMetrics, TelemetryRow};
use std::time::Duration;

/// Generous wall-clock bound of one scenario's run (the machine is shared).
const LIMIT: Duration = Duration::from_secs(900);

const CONTROLLERS: [&str; 4] = ["lmpc", "fbl-lmpc", "nmpc", "adaptive-fbl-lmpc"];

/// Flies `scenarios/<name>.toml` through the process graph.
fn fly(name: &str) -> (Finished, RunMetrics, String) {
    let path = format!("{}/../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let done = Run::start(&text).wait(LIMIT);
    done.expect_success();
    let metrics = done.metrics();
    let report = std::fs::read_to_string(done.run.run_dir().join("report.md")).unwrap();
    check_records(&done, &metrics, &report);
    (done, metrics, report)
}

/// The mismatch scenario, flown once for the two tests that read it.
fn mismatch() -> &'static (Finished, RunMetrics, String) {
    static RUN: std::sync::OnceLock<(Finished, RunMetrics, String)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| fly("mismatch"))
}

/// One record per flight, all four controllers, a report section naming each
/// group, and the errors recomputed from the telemetry.
fn check_records(done: &Finished, m: &RunMetrics, report: &str) {
    let flights = m.tracking.len() + m.attitude.len();
    assert!(flights > 0);
    assert_eq!(
        m.robustness.len(),
        flights,
        "one robustness record per flight"
    );
    for c in CONTROLLERS {
        assert!(
            m.robustness.iter().any(|r| r.controller == c),
            "{c} did not fly"
        );
    }
    assert!(report.contains("## Robustness"), "{report}");
    for r in &m.robustness {
        assert!(
            report.contains(&format!("### {} / {}", r.experiment, r.reference)),
            "{}",
            r.flight
        );
        let rows = done.telemetry(&r.flight);
        let max = max_error(&rows, r);
        assert!(
            (max - r.max_err).abs() <= 1e-9 * (1.0 + max),
            "{}: max error {} in metrics.json, {max} from its telemetry",
            r.flight,
            r.max_err
        );
    }
}

/// The record's max error from the telemetry: 3-D position error from the
/// path's start (2 s, or 0 for a start in the air), or the attitude error's
/// norm.
fn max_error(rows: &[TelemetryRow], r: &RobustnessMetrics) -> f64 {
    let from = if r.experiment.starts_with("recovery") {
        0.0
    } else {
        2.0
    };
    rows.iter()
        .map(|row| match r.unit.as_str() {
            "rad" => norm([
                row.cmd_roll_rad - row.roll_rad,
                row.cmd_pitch_rad - row.pitch_rad,
                row.cmd_yaw_rad - row.yaw_rad,
            ]),
            _ if row.t_s < from => 0.0,
            _ => norm([
                row.ref_x_m - row.x_m,
                row.ref_y_m - row.y_m,
                row.ref_z_m - row.z_m,
            ]),
        })
        .fold(0.0, f64::max)
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn record<'a>(m: &'a RunMetrics, controller: &str, offset_free: bool) -> &'a RobustnessMetrics {
    m.robustness
        .iter()
        .find(|r| r.controller == controller && r.offset_free == offset_free)
        .unwrap_or_else(|| panic!("no flight of {controller}, offset-free {offset_free}"))
}

fn no_failures(m: &RunMetrics) {
    for r in &m.robustness {
        assert!(!r.failed, "{}: {:?}", r.flight, r.failure);
    }
}

#[test]
fn offset_free_control_shortens_a_wind_steps_excursion() {
    let (_, m, report) = fly("wind-step");
    no_failures(&m);
    for c in CONTROLLERS {
        let (off, on) = (record(&m, c, false), record(&m, c, true));
        let (off, on) = (&off.recoveries[0], &on.recoveries[0]);
        assert!(off.what.starts_with("wind step"), "{}", off.what);
        // Measured: 0.18 m without, 0.065 m with, for every controller.
        assert!(
            on.recovery.peak_err_m < 0.6 * off.recovery.peak_err_m,
            "{c}: peak {} m with offset-free, {} m without",
            on.recovery.peak_err_m,
            off.recovery.peak_err_m
        );
    }
    assert!(report.contains("with offset-free control, after the wind step"));
}

#[test]
fn offset_free_control_removes_most_of_a_payloads_altitude_offset() {
    let (_, m, report) = mismatch();
    no_failures(m);
    for c in ["lmpc", "fbl-lmpc", "nmpc"] {
        let offset = |on| {
            let r = &record(m, c, on).recoveries[0];
            assert!(r.what.starts_with("payload"), "{}", r.what);
            r.recovery
                .mean_err_z_m
                .expect("rows after the payload")
                .abs()
        };
        // Measured: 0.55 m without (the z loop has no integrator), 0.07 m with.
        assert!(offset(true) < 0.3 * offset(false), "{c}");
    }
    // Both parameter sets are printed (1.587 and 1.825 kg, to three digits).
    assert!(report.contains("| controllers, estimator, position loop | 1.59 |"));
    assert!(report.contains("| plant | 1.83 |"));
}

#[test]
fn the_adaptive_controller_learns_the_heavier_vehicle() {
    let (done, m, _) = mismatch();
    let r = record(m, "adaptive-fbl-lmpc", false);
    let rows = done.telemetry(&r.flight);
    let last = rows.last().unwrap();
    // The plant flies 1.587 · 1.15 + 0.3 kg after the payload, on rotors
    // with 0.95 of the modelled thrust constant: through the nominal mixer
    // that is the mass (1.587 · 1.15 + 0.3) / 0.95 to the thrust.
    let truth = (1.587 * 1.15 + 0.3) / 0.95;
    assert!(
        (last.mass_estimate_kg - truth).abs() < 0.05 * truth,
        "mass estimate {} kg, plant {truth} kg",
        last.mass_estimate_kg
    );
    let plain = record(m, "fbl-lmpc", false);
    assert!(r.rmse < plain.rmse, "{} vs {}", r.rmse, plain.rmse);
}

#[test]
fn pushes_gusts_and_turbulence_are_flown_and_recovered_from() {
    let (_, push, _) = fly("push");
    no_failures(&push);
    for r in &push.robustness {
        assert_eq!(r.recoveries.len(), 2, "{}", r.flight);
        assert!(
            r.recoveries[0].recovery.peak_err_m > 0.05,
            "{}: no excursion",
            r.flight
        );
    }
    let (_, gust, _) = fly("gust");
    no_failures(&gust);
    let (_, sinusoid, _) = fly("wind-sinusoid");
    no_failures(&sinusoid);
    let (_, turbulence, _) = fly("turbulence");
    no_failures(&turbulence);
    for r in &turbulence.robustness {
        assert!(r.recoveries.is_empty());
        assert!(r.rmse > 0.0);
    }
}

#[test]
fn hard_manoeuvres_are_flown_and_judged() {
    let (_, recovery, _) = fly("recovery");
    no_failures(&recovery);
    for r in &recovery.robustness {
        // Started at 80° of roll.
        assert!(r.max_tilt_rad > 1.39, "{}: {}", r.flight, r.max_tilt_rad);
    }
    let (_, aggressive, _) = fly("aggressive");
    no_failures(&aggressive);
    let (_, steps, report) = fly("large-steps");
    // Every controller takes the 45° step with either limits.
    for r in steps
        .robustness
        .iter()
        .filter(|r| r.experiment.contains("45deg"))
    {
        assert!(!r.failed, "{}: {:?}", r.flight, r.failure);
    }
    let coupled = steps
        .robustness
        .iter()
        .filter(|r| r.rotor_limits == "coupled")
        .count();
    assert_eq!(coupled, 8);
    assert!(report.contains("rotor limits coupled"));
    // The thesis-model NMPC is lost at 60° on the full plant; predicting
    // with the rigid body, it takes the step.
    let nmpc = |experiment: &str| {
        let r = steps
            .robustness
            .iter()
            .find(|r| r.experiment == experiment && r.controller == "nmpc")
            .unwrap();
        (r.failed, r.rmse)
    };
    assert!(nmpc("step-60deg").0);
    let (failed, rmse) = nmpc("step-60deg-nmpc-rigid-body");
    assert!(!failed);
    assert!(rmse < nmpc("step-60deg").1);
}
