//! `quadmpc sim --out DIR` writes a run directory the readers understand.

use shared_types::ControllerKind;
use shared_types::outputs::{METRICS_SCHEMA, RunMetrics, TelemetryRow, telemetry_file};
use std::path::PathBuf;

const SCENARIO: &str = r#"
name = "short-circle"
[[experiments]]
name = "t"
kind = "tracking"
trajectories = ["circle", "helix"]
controllers = ["lmpc"]
duration_s = 5.0
"#;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("quadmpc-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn sim_writes_metrics_and_telemetry() {
    let dir = scratch("sim-run-dir");
    let scenario = dir.join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let out = dir.join("run");
    quadmpc::sim::main_with(
        Some(&scenario),
        Some(&out),
        Some("circle"),
        Some(ControllerKind::FallbackPd),
    )
    .unwrap();

    let run: RunMetrics =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(
        (run.schema.as_str(), run.mode.as_str()),
        (METRICS_SCHEMA, "in-process")
    );
    assert!(run.complete);
    assert!(
        run.started.ends_with('Z') && run.started.len() == 20,
        "{}",
        run.started
    );
    assert_eq!(run.tracking.len(), 1, "--only circle leaves the helix out");
    let m = &run.tracking[0];
    assert_eq!(
        (m.flight.as_str(), m.controller.as_str()),
        ("t/circle/lmpc", "fallback-pd")
    );
    assert_eq!(m.ticks, 500);
    assert!(!m.diverged);
    assert_eq!(run.services[0].services.len(), 5);

    let csv_path = out.join(telemetry_file(&m.flight));
    let text = std::fs::read_to_string(&csv_path).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.starts_with("tick,t_s,ref_x_m,ref_y_m,ref_z_m"),
        "{header}"
    );
    let rows: Vec<TelemetryRow> = csv::Reader::from_path(&csv_path)
        .unwrap()
        .deserialize()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(rows.len(), 500);
    assert!(rows.iter().all(|r| r.controller == "fallback-pd"));
    assert_eq!(
        std::fs::read_to_string(out.join("scenario.toml")).unwrap(),
        SCENARIO
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn only_that_matches_nothing_is_an_error() {
    let dir = scratch("sim-only");
    let scenario = dir.join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let e = quadmpc::sim::main_with(Some(&scenario), None, Some("no-such"), None).unwrap_err();
    assert!(e.to_string().contains("no-such"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
