//! The main job: `quadmpc run` with no argument flies the whole experiment
//! matrix through the process graph (docs/thesis.md, 'Experiment matrix').
//! Checked here: the matrix is complete, every flight finishes inside the
//! envelope, the metrics agree with the telemetry they were computed from, and the numbers
//! in `report.md` are those of `metrics.json`.
//!
//! The expected matrix is written out from docs/thesis.md, not read from
//! `scenarios/thesis.toml`, so a flight dropped from the file fails here.

use quadmpc_tests::{Finished, Run, read_telemetry};
use shared_types::outputs::{AttitudeMetrics, RunMetrics, TrackingMetrics, Xyz, telemetry_file};
use std::collections::BTreeMap;
use std::time::Duration;

const CONTROLLERS: [&str; 3] = ["lmpc", "fbl-lmpc", "nmpc"];
const TRAJECTORIES: [&str; 3] = ["circle", "helix", "figure-eight"];

fn label(controller: &str) -> &'static str {
    match controller {
        "lmpc" => "LMPC",
        "fbl-lmpc" => "FBL+LMPC",
        "nmpc" => "NMPC",
        other => panic!("unexpected controller {other}"),
    }
}

/// Runs the default job once for all checks of this file (it takes about a
/// minute through five processes per flight).
fn main_job() -> &'static (Finished, RunMetrics, String) {
    static RUN: std::sync::OnceLock<(Finished, RunMetrics, String)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let done = Run::start_default().wait(Duration::from_secs(20 * 60));
        done.expect_success();
        let metrics = done.metrics();
        let report = std::fs::read_to_string(done.run.run_dir().join("report.md"))
            .expect("report.md is written");
        (done, metrics, report)
    })
}

#[test]
fn the_default_job_flies_the_whole_matrix_without_divergence() {
    let (done, m, _) = main_job();
    assert!(m.complete, "run marked incomplete");
    assert_eq!(m.mode, "lock-step");
    assert!(done.leftovers().is_empty(), "{:?}", done.leftovers());

    // Attitude-only: step and sine, each controller, thesis and tracking settings.
    let attitude: BTreeMap<(String, String, String), &AttitudeMetrics> = m
        .attitude
        .iter()
        .map(|a| {
            let experiment = a.flight.split('/').next().unwrap().to_string();
            ((experiment, a.test.clone(), a.controller.clone()), a)
        })
        .collect();
    assert_eq!(
        attitude.len(),
        m.attitude.len(),
        "duplicate attitude flights"
    );
    // docs/thesis.md, 'Settings': thesis settings Ts 0.1 s, Np 20, Nc 3; tracking settings
    // Ts 0.01 s, Np 30 (20 for NMPC), Nc 6.
    for (experiment, ts_s, np, nc) in [
        ("attitude-thesis", 0.1, 20, 3),
        ("attitude-tracking", 0.01, 30, 6),
    ] {
        for test in ["step", "sine"] {
            for c in CONTROLLERS {
                let np = if experiment == "attitude-tracking" && c == "nmpc" {
                    20
                } else {
                    np
                };
                let key = (experiment.to_string(), test.to_string(), c.to_string());
                let a = attitude
                    .get(&key)
                    .unwrap_or_else(|| panic!("missing attitude flight {key:?}"));
                assert_eq!((a.ts_s, a.np, a.nc), (ts_s, np, nc), "{}", a.flight);
                assert!(!a.diverged && a.complete, "{}: {:?}", a.flight, a.diagnosis);
            }
        }
    }
    assert_eq!(m.attitude.len(), 12);

    // Tracking: each trajectory with each controller, without and with the
    // angle disturbance, and the feed-forward column.
    let mut tracking: BTreeMap<(String, String, bool, bool), &TrackingMetrics> = BTreeMap::new();
    for t in &m.tracking {
        let key = (
            t.trajectory.clone(),
            t.controller.clone(),
            t.disturbance_sigma_rad > 0.0,
            t.position_feedforward,
        );
        assert!(tracking.insert(key, t).is_none(), "duplicate {}", t.flight);
    }
    for traj in TRAJECTORIES {
        for c in CONTROLLERS {
            for (disturbed, ff) in [(false, false), (true, false), (false, true)] {
                let key = (traj.to_string(), c.to_string(), disturbed, ff);
                let t = tracking
                    .get(&key)
                    .unwrap_or_else(|| panic!("missing tracking flight {key:?}"));
                assert!(!t.diverged && t.complete, "{}: {:?}", t.flight, t.diagnosis);
                assert_eq!(t.missed_ticks, 0, "{}", t.flight);
                // docs/thesis.md, 'Experiment matrix': 43 s per path, at the tracking sample time.
                assert!(
                    (t.ticks as f64 * t.ts_s - 43.0).abs() < 1e-6,
                    "{}: {} ticks of {} s",
                    t.flight,
                    t.ticks,
                    t.ts_s
                );
            }
        }
    }
    assert_eq!(m.tracking.len(), 27);

    // One service record per flight, every service with its process id.
    assert_eq!(m.services.len(), 39);
    for f in &m.services {
        for s in [
            "trajectory",
            "position-pid",
            "attitude-mpc",
            "plant",
            "estimator",
        ] {
            let sv = f
                .services
                .get(s)
                .unwrap_or_else(|| panic!("{}: no {s}", f.flight));
            assert!(sv.pid > 0 && sv.messages > 0, "{}: {s} {sv:?}", f.flight);
        }
        assert!(f.ticks_per_s > 0.0, "{}", f.flight);
    }

    // The figures the report is made of exist.
    let report = done.run.run_dir().join("report");
    for page in [
        "comparison-tracking.png",
        "comparison-tracking-feedforward.png",
        "comparison-attitude-thesis.png",
        "comparison-attitude-tracking.png",
    ] {
        let len = std::fs::metadata(report.join(page))
            .unwrap_or_else(|e| panic!("{page}: {e}"))
            .len();
        assert!(len > 1000, "{page} is {len} bytes");
    }
}

#[test]
fn the_metrics_are_those_of_the_recorded_telemetry() {
    let (done, m, _) = main_job();
    for t in &m.tracking {
        let rows = read_telemetry(&done.run.run_dir().join(telemetry_file(&t.flight)));
        assert_eq!(rows.len() as u64, t.ticks, "{}", t.flight);
        assert!(rows.iter().all(|r| r.controller == t.controller));
        let rmse = |e: &dyn Fn(&shared_types::outputs::TelemetryRow) -> f64| {
            (rows.iter().map(|r| e(r).powi(2)).sum::<f64>() / rows.len() as f64).sqrt()
        };
        let ours = [
            rmse(&|r| r.ref_x_m - r.x_m),
            rmse(&|r| r.ref_y_m - r.y_m),
            rmse(&|r| r.ref_z_m - r.z_m),
        ];
        let recorded = [t.rmse_m.x, t.rmse_m.y, t.rmse_m.z];
        for (a, b) in ours.iter().zip(recorded) {
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1e-3),
                "{}: {ours:?} vs {recorded:?}",
                t.flight
            );
        }
    }
    for a in &m.attitude {
        let rows = read_telemetry(&done.run.run_dir().join(telemetry_file(&a.flight)));
        assert!(!rows.is_empty(), "{}", a.flight);
        assert!(rows.iter().all(|r| r.missed_ticks == 0), "{}", a.flight);
        let last = rows.last().unwrap();
        assert!(
            [last.roll_rad, last.pitch_rad, last.yaw_rad]
                .iter()
                .all(|v| v.is_finite()),
            "{}",
            a.flight
        );
    }
}

/// The cells of a markdown table row, with escaped pipes kept inside cells.
fn cells(line: &str) -> Vec<String> {
    line.replace("\\|", "\u{1}")
        .trim()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().replace('\u{1}', "|"))
        .collect()
}

/// A number as the report shows it, with half a unit of its last digit.
#[derive(Debug, Clone, Copy)]
struct Shown {
    value: f64,
    half_ulp: f64,
}

impl Shown {
    fn parse(text: &str) -> Self {
        if matches!(text, "—" | "never") {
            return Self {
                value: f64::NAN,
                half_ulp: 0.0,
            };
        }
        let value = text
            .parse()
            .unwrap_or_else(|_| panic!("not a number: {text:?}"));
        let (mantissa, exponent) = match text.split_once(['e', 'E']) {
            Some((m, e)) => (m, e.parse::<i32>().expect("exponent")),
            None => (text, 0),
        };
        // Three significant digits, trailing zeros dropped: "670" is to the
        // nearest 10, "2" to the nearest 0.01 (2.00), "0.2" at most 0.05
        // off; "0" is exactly 0, and a count is whole, so within half of it.
        let half_ulp = match mantissa.split_once('.') {
            Some((_, d)) => 0.5 * 10f64.powi(exponent - d.len() as i32),
            None if value == 0.0 => 0.0,
            None => {
                let digits = mantissa.trim_start_matches('-').len() as i32;
                0.5 * 10f64.powi(exponent + digits - 3)
            }
        };
        Self { value, half_ulp }
    }

    /// Whether `value` rounds to what is shown.
    fn shows(self, value: f64) -> bool {
        if self.value.is_nan() {
            return !value.is_finite();
        }
        (self.value - value).abs() <= self.half_ulp * (1.0 + 1e-9) + 1e-12
    }
}

/// The numbers of a cell (`0.1995, 0.2061` or `4.390 | 54.900` or `3.1 %`).
fn numbers(cell: &str) -> Vec<Shown> {
    cell.split([',', '|', '/'])
        .map(|v| v.trim().trim_end_matches('%').trim())
        .filter(|v| !v.is_empty())
        .map(Shown::parse)
        .collect()
}

/// Rows of `report.md` under each `### ` heading and bold caption.
fn sections(report: &str) -> BTreeMap<(String, String), Vec<Vec<String>>> {
    let mut out: BTreeMap<(String, String), Vec<Vec<String>>> = BTreeMap::new();
    let (mut heading, mut caption) = (String::new(), String::new());
    for line in report.lines() {
        if let Some(h) = line
            .strip_prefix("### ")
            .or_else(|| line.strip_prefix("## "))
        {
            heading = h.to_string();
            caption.clear();
        } else if line.starts_with("**") {
            caption = line.to_string();
        } else if line.starts_with('|') && !line.starts_with("|---") {
            out.entry((heading.clone(), caption.clone()))
                .or_default()
                .push(cells(line));
        }
    }
    out
}

#[test]
fn the_numbers_in_report_md_are_those_of_metrics_json() {
    let (_, m, report) = main_job();
    let sections = sections(report);
    let rows_of = |heading: &str, caption: &str| -> &Vec<Vec<String>> {
        sections
            .iter()
            .find(|((h, c), _)| h.starts_with(heading) && c.starts_with(caption))
            .map(|(_, rows)| rows)
            .unwrap_or_else(|| panic!("report.md has no table {heading:?} / {caption:?}"))
    };

    for t in &m.tracking {
        let rows = rows_of(&t.trajectory, "");
        let found: Vec<&Vec<String>> = rows
            .iter()
            .filter(|r| {
                r[0] == label(&t.controller)
                    && numbers(&r[1])[0].shows(t.disturbance_sigma_rad)
                    && r[2] == if t.position_feedforward { "yes" } else { "no" }
            })
            .collect();
        assert_eq!(found.len(), 1, "{}: rows {found:?}", t.flight);
        let r = found[0];
        let xyz = |v: &Xyz| vec![v.x, v.y, v.z];
        let window = |v: &Option<Xyz>| xyz(v.as_ref().expect("a 43 s flight has a window"));
        let expect = [
            (3, xyz(&t.rmse_m)),
            (5, window(&t.rmse_window_m)),
            (6, xyz(&t.iae_m_s)),
            (7, xyz(&t.max_err_m)),
            (8, window(&t.max_err_window_m)),
            (11, vec![t.effort_abs.u1]),
            (12, vec![t.missed_ticks as f64]),
        ];
        for (col, values) in expect {
            let shown = numbers(&r[col]);
            assert_eq!(shown.len(), values.len(), "{}: {:?}", t.flight, r[col]);
            for (s, v) in shown.iter().zip(&values) {
                assert!(
                    s.shows(*v),
                    "{} column {col}: report {s:?} vs metrics {v}",
                    t.flight
                );
            }
        }
        for (col, sat) in [(9, t.torque_sat_frac), (10, t.torque_sat_frac_commanded)] {
            let shown = numbers(&r[col]);
            assert_eq!(shown.len(), 3, "{}: {:?}", t.flight, r[col]);
            for (s, f) in shown.iter().zip([sat.u2, sat.u3, sat.u4]) {
                assert!(
                    s.shows(100.0 * f),
                    "{} column {col}: {s:?} % vs {f}",
                    t.flight
                );
            }
        }
    }

    for a in &m.attitude {
        let experiment = a.flight.split('/').next().unwrap();
        let heading = format!("`{experiment}`");
        let (caption, ours): (&str, Vec<(usize, f64)>) = if a.test == "step" {
            (
                "**1 rad step",
                vec![
                    (1, a.overshoot_pct.roll),
                    (2, a.overshoot_pct.pitch),
                    (3, a.overshoot_pct.yaw),
                    (5, a.settling_s.roll.unwrap_or(f64::NAN)),
                    (6, a.settling_s.pitch.unwrap_or(f64::NAN)),
                    (7, a.settling_s.yaw.unwrap_or(f64::NAN)),
                ],
            )
        } else {
            (
                "**Sine",
                vec![
                    (1, a.rmse_rad.roll),
                    (2, a.rmse_rad.pitch),
                    (3, a.rmse_rad.yaw),
                ],
            )
        };
        let rows = rows_of(&heading, caption);
        let r = rows
            .iter()
            .find(|r| r[0] == label(&a.controller))
            .unwrap_or_else(|| panic!("{}: no row in {heading} {caption}", a.flight));
        if a.test == "step" {
            // The overshoot at the controller's samples: φ, θ, ψ in one cell.
            let o = a.overshoot_sampled_pct;
            let shown = numbers(&r[4]);
            assert!(
                shown.len() == 3
                    && [o.roll, o.pitch, o.yaw]
                        .iter()
                        .zip(&shown)
                        .all(|(v, s)| s.shows(*v)),
                "{} at samples: report {shown:?} vs metrics {o:?}",
                a.flight
            );
        }
        for (col, v) in ours {
            // Ours first; the thesis's figure, where it has one, after `|`.
            let shown = numbers(&r[col])[0];
            assert!(
                shown.shows(v),
                "{} column {col}: report {shown:?} vs metrics {v}",
                a.flight
            );
        }
    }

    let services = rows_of("Per-service compute time", "");
    for f in &m.services {
        let r = services
            .iter()
            .find(|r| r[0] == f.flight)
            .unwrap_or_else(|| panic!("{}: no service row", f.flight));
        let mpc = &f.services["attitude-mpc"].compute_us;
        let shown = numbers(&r[3]);
        assert_eq!(shown.len(), 3, "{}: {:?}", f.flight, r[3]);
        for (s, v) in shown.iter().zip([mpc.median, mpc.p99, mpc.max]) {
            assert!(s.shows(v), "{}: attitude-mpc {s:?} vs {v}", f.flight);
        }
        assert!(numbers(&r[6])[0].shows(f.ticks_per_s), "{}", f.flight);
    }

    // The verdict on the thesis's ordering follows from the numbers.
    for traj in TRAJECTORIES {
        let horizontal = |c: &str| {
            let t = m
                .tracking
                .iter()
                .find(|t| {
                    t.trajectory == traj
                        && t.controller == c
                        && t.disturbance_sigma_rad == 0.0
                        && !t.position_feedforward
                })
                .unwrap();
            t.rmse_m.x.hypot(t.rmse_m.y)
        };
        let holds = horizontal("nmpc") <= horizontal("fbl-lmpc")
            && horizontal("fbl-lmpc") < horizontal("lmpc");
        let line = report
            .lines()
            .find(|l| l.starts_with(&format!("- **{traj}**, no disturbance")))
            .unwrap_or_else(|| panic!("no discussion of {traj}"));
        let verdict = if holds {
            "**holds**"
        } else {
            "**does not hold**"
        };
        assert!(line.contains(verdict), "{traj}: expected {verdict}: {line}");
    }
}

/// Fields of metrics.json that measure the machine, not the flight: wall
/// time, process ids, compute and solve times, throughput, where the
/// services ran and how late their answers were, and the size of the
/// recording (whether the answers to the plant's last state come before
/// the Stop is a race).
const WALL_CLOCK: [&str; 12] = [
    "started",
    "wall_s",
    "pid",
    "compute_us",
    "solve_us",
    "ticks_per_s",
    "ipc_share",
    "placement",
    "answer_latency_us",
    "late_ticks",
    "handover_ms",
    "recording",
];

fn without_wall_clock(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(map) => {
            map.retain(|k, _| !WALL_CLOCK.contains(&k.as_str()));
            map.values_mut().for_each(without_wall_clock);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(without_wall_clock),
        _ => {}
    }
}

/// Paths where `a` and `b` differ (numbers within 1e-12 relative agree:
/// the same arithmetic on another CPU of this kind may round a libm call
/// differently, nothing else).
fn differences(a: &serde_json::Value, b: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    use serde_json::Value::{Array, Number, Object};
    match (a, b) {
        (Object(x), Object(y)) => {
            for k in x.keys().chain(y.keys().filter(|k| !x.contains_key(*k))) {
                let p = format!("{path}.{k}");
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => differences(u, v, &p, out),
                    _ => out.push(format!("{p}: only on one side")),
                }
            }
        }
        (Array(x), Array(y)) if x.len() != y.len() => {
            out.push(format!("{path}: {} on record, {} now", x.len(), y.len()));
        }
        (Array(x), Array(y)) => {
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                differences(u, v, &format!("{path}[{i}]"), out);
            }
        }
        (Number(x), Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if (x - y).abs() > 1e-12 * x.abs().max(y.abs()) {
                out.push(format!("{path}: {x} on record, {y} now"));
            }
        }
        _ if a != b => out.push(format!("{path}: {a} on record, {b} now")),
        _ => {}
    }
}

/// The default job's results are those on record in
/// tests/golden/thesis-metrics.json, field for field, apart from the
/// wall-clock ones: a restructuring that changes a result fails here. After
/// a change that is meant to move results, record them again with
/// `QUADMPC_BLESS=1 cargo test -p quadmpc-tests --test main_job` and say why
/// in the commit.
#[test]
fn the_default_jobs_results_are_those_on_record() {
    let (done, _, _) = main_job();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/golden/thesis-metrics.json");
    let text = std::fs::read_to_string(done.run.run_dir().join("metrics.json")).unwrap();
    let mut now: serde_json::Value = serde_json::from_str(&text).unwrap();
    without_wall_clock(&mut now);
    if std::env::var_os("QUADMPC_BLESS").is_some() {
        let pretty = serde_json::to_string_pretty(&now).unwrap() + "\n";
        std::fs::write(path, pretty).unwrap();
        return;
    }
    let recorded: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("results on record")).unwrap();
    let mut diff = Vec::new();
    differences(&recorded, &now, "", &mut diff);
    assert!(
        diff.is_empty(),
        "{} results differ from tests/golden/thesis-metrics.json:\n{}",
        diff.len(),
        diff.iter().take(20).cloned().collect::<Vec<_>>().join("\n")
    );
}

#[test]
fn the_default_job_ends_with_its_robustness_sweeps_in_report_md() {
    let (done, _, report) = main_job();
    assert!(report.contains("## Robustness sweeps"), "no sweep section");
    for (dir, controllers) in [("sweep-noise", 3), ("sweep-wind", 3)] {
        let path = done.run.run_dir().join(dir).join("summary.json");
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let s: shared_types::sweep::SweepSummary = serde_json::from_str(&text).unwrap();
        assert!(s.complete && s.random, "{dir}");
        assert_eq!((s.samples_flown, s.samples), (50, 50), "{dir}");
        for case in &s.cases {
            assert_eq!(case.controllers.len(), controllers, "{dir} {}", case.case);
            assert!(
                report.contains(&format!("#### {}", case.case)),
                "{dir}: {} not in report.md",
                case.case
            );
        }
        // Every comparison the summary makes is a row of report.md, with its verdict.
        for c in &s.comparisons {
            assert!(report.contains(&c.verdict), "{dir}: {}", c.verdict);
        }
        let worst = s
            .extremes
            .iter()
            .find(|e| e.which == "worst")
            .expect("a worst sample");
        assert!(
            done.run
                .run_dir()
                .join(dir)
                .join(&worst.scenario_file)
                .is_file()
        );
    }
}

#[test]
fn report_md_links_every_image_of_the_run_relatively() {
    let (done, _, report) = main_job();
    let dir = done.run.run_dir();
    let linked: Vec<&str> = report
        .lines()
        .filter_map(|l| l.strip_prefix("![")?.split_once("](")?.1.strip_suffix(')'))
        .collect();
    for path in &linked {
        assert!(
            dir.join(path).is_file(),
            "report.md links {path}, which is not in the run"
        );
    }
    let pages = std::fs::read_dir(dir.join("report")).unwrap().count();
    let own = linked.iter().filter(|p| p.starts_with("report/")).count();
    assert_eq!(own, pages, "every image in report/ is linked once");
}
