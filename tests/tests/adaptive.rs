//! The adaptive FBL+LMPC through the real process graph: the estimator
//! publishes the parameter estimate on its own topic, the position loop and
//! the MPC read it as context, and the flight is the in-process one number
//! for number (the estimate of tick k is used at tick k in both). Run with
//! release binaries: `cargo build --release`, then
//! `cargo test --release -p quadmpc-tests --test adaptive`.

use quadmpc_tests::{Circle, Run, max_error_from};
use shared_types::ServiceKind;
use shared_types::outputs::TelemetryRow;
use shared_types::scenario::Scenario;
use std::time::Duration;

/// Generous wall-clock bound of a test run (the machine is shared).
const LIMIT: Duration = Duration::from_secs(600);

/// A circle on a vehicle 30 % heavier than modelled, with inertias off and
/// a 0.3 kg payload at 5 s; 8 s of sim time, truth estimator, lock-step.
fn mismatched_circle(controllers: &str, events: &str) -> String {
    Circle {
        name: "adaptive-test",
        head: r#"[estimator]
mode = "truth"
[mismatch]
mass_scale = 1.3
inertia_scale = [1.25, 0.8, 1.4]
payloads = [{ at_s = 5.0, mass_kg = 0.3 }]"#,
        duration_s: 8.0,
        graph: "parallel_flights = 2",
        controllers,
        events,
    }
    .toml()
}

fn same(x: f64, y: f64) -> bool {
    (x - y).abs() <= 1e-9 * (1.0 + y.abs())
}

/// The rows of the graph and of the in-process loop agree, the parameter
/// estimate's columns included.
fn assert_same_flight(flight: &str, graph: &[TelemetryRow], local: &[TelemetryRow]) {
    assert_eq!(graph.len(), local.len(), "{flight}");
    for (a, b) in graph.iter().zip(local) {
        assert!(
            same(a.x_m, b.x_m)
                && same(a.z_m, b.z_m)
                && same(a.u1_n, b.u1_n)
                && same(a.u2_nm, b.u2_nm)
                && same(a.u4_nm, b.u4_nm)
                && same(a.mass_estimate_kg, b.mass_estimate_kg)
                && same(a.inertia_estimate_xx_kg_m2, b.inertia_estimate_xx_kg_m2)
                && same(a.inertia_estimate_zz_kg_m2, b.inertia_estimate_zz_kg_m2),
            "{flight} tick {}: graph {a:?}\nin-process {b:?}",
            a.tick
        );
    }
}

#[test]
fn the_adaptive_flight_through_five_processes_is_the_in_process_one() {
    let src = mismatched_circle(r#""fbl-lmpc", "adaptive-fbl-lmpc""#, "");
    let scenario = Scenario::parse(&src).unwrap();
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    assert!(m.complete);
    assert_eq!(m.tracking.len(), 2);
    for ((t, s), plan) in m.tracking.iter().zip(&m.services).zip(scenario.flights()) {
        assert!(t.complete && !t.diverged, "{}: {:?}", t.flight, t.diagnosis);
        assert_eq!(t.missed_ticks, 0, "{}", t.flight);
        for kind in ServiceKind::ALL {
            let v = &s.services[kind.name()];
            assert_eq!(v.messages, plan.ticks(), "{} {}", t.flight, kind.name());
            assert_eq!(v.rejected, 0, "{} {}", t.flight, kind.name());
        }
        let rows = done.telemetry(&t.flight);
        let local = quadmpc_sim::fly(&plan, None).unwrap();
        assert_same_flight(&t.flight, &rows, &local.telemetry);
        // Both flights estimate; only the adaptive one flies on it.
        let truth = plan.mismatch.vehicle_at(&plan.vehicle, plan.duration_s);
        let last = rows.last().unwrap();
        let mass_error = last.mass_estimate_kg / truth.mass_kg - 1.0;
        assert!(mass_error.abs() < 0.02, "{}: {mass_error}", t.flight);
        eprintln!(
            "{}: mass estimate {:.4} kg (plant {:.4} kg), max error after 3 s {:.4} m",
            t.flight,
            last.mass_estimate_kg,
            truth.mass_kg,
            max_error_from(&rows, 3.0)
        );
    }
    // The estimated mass in the thrust holds the height the nominal one loses.
    let z_error = |flight: &str| {
        let rows = done.telemetry(flight);
        let late: Vec<f64> = rows
            .iter()
            .filter(|r| r.t_s > 6.0)
            .map(|r| (r.ref_z_m - r.z_m).abs())
            .collect();
        late.iter().sum::<f64>() / late.len() as f64
    };
    let (fbl, adaptive) = (
        z_error(&m.tracking[0].flight),
        z_error(&m.tracking[1].flight),
    );
    eprintln!("mean |z error| after 6 s: fbl-lmpc {fbl:.4} m, adaptive {adaptive:.4} m");
    assert!(adaptive <= fbl, "adaptive {adaptive} m vs fbl-lmpc {fbl} m");
    assert!(done.leftovers().is_empty(), "{:?}", done.leftovers());
}

#[test]
fn a_swap_to_the_adaptive_controller_misses_no_tick() {
    let src = mismatched_circle(r#""lmpc""#, r#"{ at = 3.0, swap = "adaptive-fbl-lmpc" }"#);
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    let t = &m.tracking[0];
    assert!(t.complete && !t.diverged, "{:?}", t.diagnosis);
    assert_eq!(t.missed_ticks, 0);
    let rows = done.telemetry(&t.flight);
    let flew = |name: &str| rows.iter().filter(|r| r.controller == name).count();
    assert!(
        flew("lmpc") > 0 && flew("adaptive-fbl-lmpc") > 0,
        "{rows:?}"
    );
    let first = rows
        .iter()
        .position(|r| r.controller == "adaptive-fbl-lmpc")
        .unwrap();
    assert!(rows[first..].iter().all(|r| r.controller_id == 2));
    let e = &m.events[0];
    assert_eq!(
        (e.kind.as_str(), e.recovered, e.missed_ticks),
        ("swap", true, 0),
        "{e:?}"
    );
    assert_eq!(e.to, "attitude-mpc (adaptive-fbl-lmpc #2)");
    assert!(done.leftovers().is_empty(), "{:?}", done.leftovers());
}
