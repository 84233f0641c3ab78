//! The sweep page's model on the fixture sweep (tests/fixtures/sweep: 8
//! samples, two controllers, a tracking case under wind where lmpc fails in
//! the two strongest winds, and an attitude case that draws only the mass;
//! its summary.json holds the statistics of its rows.csv).

use quadmpc_dashboard::model::sweep::{MapAxes, SweepData, parse_rows, parse_summary};
use quadmpc_dashboard::{LoadError, SweepModel};
use std::fs;
use std::path::Path;

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/sweep");

fn fixture() -> SweepModel {
    SweepModel::load(Path::new(FIXTURE)).unwrap()
}

#[test]
fn cases_and_controllers_come_in_summary_order() {
    let m = fixture();
    let cases: Vec<(&str, &str)> = m
        .cases
        .iter()
        .map(|c| (c.case.as_str(), c.unit.as_str()))
        .collect();
    assert_eq!(
        cases,
        [("wind/circle/sigma=0", "m"), ("attitude/step", "rad")]
    );
    for c in &m.cases {
        let names: Vec<&str> = c
            .controllers
            .iter()
            .map(|c| c.summary.controller.as_str())
            .collect();
        assert_eq!(names, ["lmpc", "nmpc"]);
    }
}

#[test]
fn the_rmse_distribution_leaves_out_failed_flights() {
    let m = fixture();
    for case in &m.cases {
        for c in &case.controllers {
            let stat = c.summary.rmse.expect("some flights finished");
            let v = &c.rmse_sorted;
            assert_eq!(
                v.len() as u32,
                stat.n,
                "{} {}",
                case.case,
                c.summary.controller
            );
            assert_eq!(v.len() as u32, c.summary.n - c.summary.failures);
            assert!(v.windows(2).all(|w| w[0] <= w[1]));
            assert_eq!((v[0], v[v.len() - 1]), (stat.min, stat.max));
            let b = c.rmse_box.as_ref().unwrap();
            assert!(b.whisker_lo <= b.q1 && b.q1 <= b.median && b.median <= b.q3);
            assert!(b.q3 <= b.whisker_hi);
        }
    }
    // lmpc's two failed flights (RMSE 2.3 and 2.5 m) are not in its box.
    let lmpc = &m.cases[0].controllers[0];
    assert_eq!(lmpc.rmse_sorted.len(), 6);
    assert!(lmpc.rmse_box.as_ref().unwrap().whisker_hi < 1.0);
    // nmpc's sample 3 is far above its others: an outlier.
    let nmpc = &m.cases[0].controllers[1];
    let b = nmpc.rmse_box.as_ref().unwrap();
    assert_eq!(b.outliers, [nmpc.summary.rmse.unwrap().max]);
    assert!(b.whisker_hi < b.outliers[0]);
}

#[test]
fn the_failure_map_uses_the_first_two_parameters_that_vary() {
    let m = fixture();
    // inertia_scale is drawn but always 1: it is passed over.
    let wind = &m.cases[0];
    match &wind.axes {
        MapAxes::Two(x, y) => assert_eq!((x.name, y.name), ("mass_scale", "wind_speed_m_s")),
        other => panic!("{other:?}"),
    }
    let lmpc = &wind.controllers[0];
    assert_eq!(lmpc.map.len(), 8);
    let mut failed: Vec<f64> = lmpc.map.iter().filter(|p| p.failed).map(|p| p.y).collect();
    failed.sort_by(f64::total_cmp);
    assert_eq!(failed, [5.6, 5.9]);
    assert!(wind.controllers[1].map.iter().all(|p| !p.failed));

    // The attitude case draws only the mass: sample index against it.
    let step = &m.cases[1];
    match &step.axes {
        MapAxes::One(y) => assert_eq!(y.name, "mass_scale"),
        other => panic!("{other:?}"),
    }
    let xs: Vec<f64> = step.controllers[0].map.iter().map(|p| p.x).collect();
    assert_eq!(xs, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
}

#[test]
fn without_a_varying_parameter_there_is_no_map() {
    let text = fs::read_to_string(Path::new(FIXTURE).join("rows.csv")).unwrap();
    let mut rows = parse_rows("rows.csv", &text).unwrap();
    for r in &mut rows {
        r.mass_scale = Some(1.0);
        r.wind_speed_m_s = None;
    }
    let summary = fixture().summary;
    let m = SweepModel::from_parts(summary, rows).unwrap();
    assert!(m.cases.iter().all(|c| c.axes == MapAxes::Constant));
    assert!(m.cases[0].controllers[0].map.is_empty());
}

#[test]
fn each_case_gets_its_own_comparisons() {
    let m = fixture();
    for c in &m.cases {
        let metrics: Vec<&str> = c.differences.iter().map(|d| d.metric.as_str()).collect();
        assert_eq!(metrics, ["rmse", "max_err"], "{}", c.case);
        assert!(c.differences.iter().all(|d| d.case == c.case));
        assert_eq!(c.failure_tests.len(), 1);
        assert_eq!(c.failure_tests[0].metric, "failures");
    }
    assert!(m.cases[1].differences.iter().all(|d| d.significant));
}

#[test]
fn the_browser_builds_the_same_model_from_the_api_object() {
    let m = fixture();
    let text = fs::read_to_string(Path::new(FIXTURE).join("rows.csv")).unwrap();
    let data = SweepData {
        summary: m.summary.clone(),
        rows: parse_rows("rows.csv", &text).unwrap(),
    };
    let json = serde_json::to_string(&data).unwrap();
    let back: SweepData = serde_json::from_str(&json).unwrap();
    assert_eq!(SweepModel::from_parts(back.summary, back.rows).unwrap(), m);
}

/// A copy of the fixture in which `file` is replaced by `text`.
fn broken(file: &str, text: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    for f in ["summary.json", "rows.csv"] {
        fs::copy(Path::new(FIXTURE).join(f), dir.path().join(f)).unwrap();
    }
    fs::write(dir.path().join(file), text).unwrap();
    let err = SweepModel::load(dir.path()).expect_err("must not load");
    (dir, err.to_string())
}

#[test]
fn bad_sweep_directories_say_which_file_and_what() {
    let dir = tempfile::tempdir().unwrap();
    let err = SweepModel::load(dir.path()).unwrap_err();
    assert!(
        matches!(
            err,
            LoadError::NoSweep {
                file: "summary.json",
                ..
            }
        ),
        "{err}"
    );

    let summary = fs::read_to_string(Path::new(FIXTURE).join("summary.json")).unwrap();
    let (_d, e) = broken(
        "summary.json",
        &summary.replace("quadmpc.sweep/1", "quadmpc.sweep/0"),
    );
    assert!(
        e.contains("summary.json") && e.contains("quadmpc.sweep/0"),
        "{e}"
    );

    let (_d, e) = broken("summary.json", "{");
    assert!(
        e.contains("summary.json") && e.contains("not a sweep summary"),
        "{e}"
    );

    let rows = fs::read_to_string(Path::new(FIXTURE).join("rows.csv")).unwrap();
    let bad_line = rows.replacen(",false,", ",maybe,", 1);
    let (_d, e) = broken("rows.csv", &bad_line);
    assert!(e.contains("rows.csv") && e.contains("line 2"), "{e}");

    let (_d, e) = broken("rows.csv", &rows.replacen(",nmpc,", ",pid,", 1));
    assert!(
        e.contains("\"pid\"") && e.contains("not in summary.json"),
        "{e}"
    );

    assert!(parse_summary("x", &summary).is_ok());
}
