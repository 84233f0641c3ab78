//! `quadmpc serve` lists sweep directories beside runs and serves a sweep's
//! summary and rows as one object, with the path-safety of the run routes:
//! malformed ids are 400, unknown ones 404, files that lead outside 403.

mod common;

use common::*;
use quadmpc_dashboard::SweepModel;
use quadmpc_dashboard::model::sweep::{SweepData, SweepListing};
use shared_types::api::RunSummary;
use std::path::Path;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../dashboard/tests/fixtures/sweep"
);

fn copy_sweep(dir: &Path) {
    std::fs::create_dir_all(dir.join("extremes/sample-000005")).unwrap();
    for f in ["summary.json", "rows.csv", "scenario.toml"] {
        std::fs::copy(Path::new(FIXTURE).join(f), dir.join(f)).unwrap();
    }
}

fn setup() -> (tempfile::TempDir, TestServer) {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("runs");
    write_run(&runs, "r1");
    copy_sweep(&runs.join("sweep-a"));
    // rows.csv but no summary.json: not a sweep.
    std::fs::create_dir_all(runs.join("half")).unwrap();
    std::fs::copy(
        Path::new(FIXTURE).join("rows.csv"),
        runs.join("half/rows.csv"),
    )
    .unwrap();
    // A sweep whose rows lead outside the served directory.
    let outside = tmp.path().join("outside");
    copy_sweep(&outside);
    copy_sweep(&runs.join("sweep-b"));
    std::fs::remove_file(runs.join("sweep-b/rows.csv")).unwrap();
    std::os::unix::fs::symlink(outside.join("rows.csv"), runs.join("sweep-b/rows.csv")).unwrap();
    let web = tmp.path().join("web");
    std::fs::create_dir_all(&web).unwrap();
    let server = TestServer::start(&runs, &web);
    (tmp, server)
}

#[test]
fn sweeps_are_listed_apart_from_runs_and_served_whole() {
    let (_tmp, server) = setup();
    let r = get(server.addr, "/api/sweeps");
    assert_eq!(r.status, 200, "{}", r.text());
    let sweeps: Vec<SweepListing> = serde_json::from_slice(&r.body).unwrap();
    assert_eq!(
        sweeps,
        [SweepListing {
            id: "sweep-a".into(),
            scenario: "sweep-fixture".into(),
            samples: 8,
            samples_flown: 8,
            complete: true,
        }],
        "half has no summary, sweep-b's rows are outside"
    );
    let runs: Vec<RunSummary> =
        serde_json::from_slice(&get(server.addr, "/api/runs").body).unwrap();
    let ids: Vec<&str> = runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, ["r1"], "a sweep is not a run");

    let r = get(server.addr, "/api/sweeps/sweep-a");
    assert_eq!(r.status, 200, "{}", r.text());
    assert!(
        r.headers
            .to_ascii_lowercase()
            .contains("content-type: application/json")
    );
    let data: SweepData = serde_json::from_slice(&r.body).unwrap();
    assert_eq!(data.rows.len(), 32, "8 samples × 2 cases × 2 controllers");
    // The browser's model of what the server sent is the one of the directory.
    assert_eq!(
        SweepModel::from_parts(data.summary, data.rows).unwrap(),
        SweepModel::load(Path::new(FIXTURE)).unwrap()
    );
}

#[test]
fn sweep_ids_follow_the_rules_of_run_ids() {
    let (_tmp, server) = setup();
    for target in [
        "/api/sweeps/..",
        "/api/sweeps/%2E%2E",
        "/api/sweeps/..%2Foutside",
        "/api/sweeps/.x",
    ] {
        let r = get(server.addr, target);
        assert_eq!(r.status, 400, "{target}: {}", r.text());
    }
    for target in ["/api/sweeps/r1", "/api/sweeps/half", "/api/sweeps/nothing"] {
        let r = get(server.addr, target);
        assert_eq!(r.status, 404, "{target}: {}", r.text());
    }
    let r = get(server.addr, "/api/sweeps/sweep-b");
    assert!(
        r.status == 403 || r.status == 404,
        "{} {}",
        r.status,
        r.text()
    );
    assert!(!r.text().contains("sample,case"), "{}", r.text());
}
