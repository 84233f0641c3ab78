//! Bad run directories give errors that say what is wrong, and never an image.

use quadmpc_dashboard::{DashboardModel, LoadError, render_report};
use std::fs;
use std::path::Path;

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/small-run");

/// A copy of the fixture run that a test may break.
fn fixture_copy() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    fs::create_dir(dir.path().join("telemetry")).unwrap();
    fs::copy(
        Path::new(FIXTURE).join("metrics.json"),
        dir.path().join("metrics.json"),
    )
    .unwrap();
    for entry in fs::read_dir(Path::new(FIXTURE).join("telemetry")).unwrap() {
        let p = entry.unwrap().path();
        fs::copy(
            &p,
            dir.path().join("telemetry").join(p.file_name().unwrap()),
        )
        .unwrap();
    }
    dir
}

fn load_err(dir: &Path) -> String {
    DashboardModel::load(dir)
        .expect_err("must not load")
        .to_string()
}

#[test]
fn the_fixture_loads_with_all_its_flights() {
    let m = DashboardModel::load(Path::new(FIXTURE)).unwrap();
    let names: Vec<&str> = m.flights.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "tracking/circle/lmpc",
            "tracking/circle/nmpc",
            "attitude-thesis/step/nmpc"
        ]
    );
    assert!(m.flights.iter().all(|f| f.rows.len() > 40));
    let stems: Vec<String> = m.pages().iter().map(|p| p.file_stem()).collect();
    assert_eq!(
        stems,
        [
            "overview-tracking_circle",
            "overview-attitude-thesis_step",
            "comparison-tracking",
            "comparison-attitude-thesis"
        ]
    );
}

#[test]
fn empty_directory_is_not_a_run() {
    let dir = tempfile::tempdir().unwrap();
    let e = load_err(dir.path());
    assert!(
        e.contains("is not a run directory") && e.contains("metrics.json"),
        "{e}"
    );
    // The report refuses too, and writes nothing.
    let e = render_report(dir.path())
        .expect_err("no report of an empty directory")
        .to_string();
    assert!(e.contains("metrics.json"), "{e}");
    assert!(!dir.path().join("report").exists());
}

#[test]
fn malformed_metrics_name_the_file_and_the_problem() {
    let dir = fixture_copy();
    let metrics = dir.path().join("metrics.json");
    fs::write(&metrics, "{ not json").unwrap();
    let e = load_err(dir.path());
    assert!(
        e.contains("metrics.json") && e.contains("not valid metrics JSON"),
        "{e}"
    );

    let good = fs::read_to_string(Path::new(FIXTURE).join("metrics.json")).unwrap();
    fs::write(
        &metrics,
        good.replace("quadmpc.metrics/1", "quadmpc.metrics/0"),
    )
    .unwrap();
    let e = load_err(dir.path());
    assert!(
        e.contains("quadmpc.metrics/0") && e.contains("expected \"quadmpc.metrics/1\""),
        "{e}"
    );

    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    v["tracking"] = serde_json::json!([]);
    v["attitude"] = serde_json::json!([]);
    fs::write(&metrics, v.to_string()).unwrap();
    assert!(load_err(dir.path()).contains("lists no flights"));

    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    v["tracking"][0]["flight"] = serde_json::json!("circle-lmpc");
    fs::write(&metrics, v.to_string()).unwrap();
    let e = load_err(dir.path());
    assert!(
        e.contains("\"circle-lmpc\"") && e.contains("<experiment>"),
        "{e}"
    );
}

#[test]
fn missing_or_malformed_telemetry_names_file_and_line() {
    let dir = fixture_copy();
    let csv = dir.path().join("telemetry/tracking_circle_nmpc.csv");
    let good = fs::read_to_string(&csv).unwrap();

    fs::remove_file(&csv).unwrap();
    let e = load_err(dir.path());
    assert!(
        e.contains("tracking/circle/nmpc")
            && e.contains("telemetry/tracking_circle_nmpc.csv is missing"),
        "{e}"
    );

    let header = good.lines().next().unwrap();
    fs::write(&csv, format!("{header}\n")).unwrap();
    assert!(load_err(dir.path()).contains("tracking_circle_nmpc.csv: has no rows"));

    // Line 3 (the second row) gets a word where its time should be.
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    let mut fields: Vec<&str> = lines[2].split(',').collect();
    fields[1] = "soon";
    lines[2] = fields.join(",");
    fs::write(&csv, lines.join("\n")).unwrap();
    let e = load_err(dir.path());
    assert!(
        e.contains("tracking_circle_nmpc.csv") && e.contains("line 3"),
        "{e}"
    );

    // Time that runs backwards.
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    lines.swap(2, 3);
    fs::write(&csv, lines.join("\n")).unwrap();
    let e = load_err(dir.path());
    assert!(e.contains("does not follow"), "{e}");
}

#[test]
fn live_rows_go_to_the_flight_they_name() {
    let mut m = DashboardModel::live("thesis", "real-time");
    m.begin_flight(
        "tracking/helix/nmpc",
        quadmpc_dashboard::FlightKind::Tracking,
    )
    .unwrap();
    let r0 = m.revision();
    m.push_row("tracking/helix/nmpc", Default::default())
        .unwrap();
    assert!(m.revision() > r0);
    assert_eq!(m.flight("tracking/helix/nmpc").unwrap().rows.len(), 1);
    assert!(matches!(
        m.push_row("tracking/helix/lmpc", Default::default()),
        Err(LoadError::UnknownFlight { .. })
    ));
    assert!(
        m.begin_flight(
            "tracking/helix/nmpc",
            quadmpc_dashboard::FlightKind::Tracking
        )
        .is_err()
    );
    assert_eq!(m.pages().len(), 2);
}
