//! `quadmpc replay` on recordings of the real process graph: each service
//! replayed open loop answers as recorded, to the bit; a flight with a swap
//! and a kill flown again answers with the same messages; what cannot be
//! verified is refused with the reason.

use quadmpc_tests::{Circle, Run, bin_dir, read_telemetry};
use shared_types::outputs::{TelemetryRow, recording_file, telemetry_file};
use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

/// Generous wall-clock bound of a test run (the machine is shared).
const LIMIT: Duration = Duration::from_secs(600);

/// A 3 s circle through the graph (take-off at 1 s, path from 2 s), the
/// Kalman filter and the parameter estimator in the loop.
fn circle(controllers: &str, events: &str, graph: &str) -> String {
    Circle {
        name: "replay-test",
        duration_s: 3.0,
        graph,
        controllers,
        events,
        ..Circle::default()
    }
    .toml()
}

fn replay(run: &Path, args: &[&str]) -> Output {
    Command::new(bin_dir().join("quadmpc"))
        .arg("replay")
        .arg(run)
        .args(args)
        .output()
        .expect("quadmpc replay starts")
}

fn text(o: &Output) -> String {
    format!(
        "status {}\n--- stdout\n{}\n--- stderr\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Every line of `what` (the estimator has two: its state and its
/// parameter estimate) says it answered every tick of the 3 s flight as
/// recorded: 300 at Ts = 0.01 s, and the plant's last state, tick 300, if
/// it was answered before the Stop.
fn assert_answered(out: &str, what: &str) {
    let lines: Vec<&str> = out.lines().filter(|l| l.starts_with(what)).collect();
    assert!(!lines.is_empty(), "{what}: {out}");
    for line in lines {
        assert!(
            ["300", "301"].iter().any(|n| line.contains(&format!(
                ": {n} answers replayed, identical to the recording"
            ))),
            "{what}: {out}"
        );
    }
}

fn succeeds(run: &Path, args: &[&str]) -> String {
    let o = replay(run, args);
    assert!(o.status.success(), "replay {args:?}: {}", text(&o));
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn fails(run: &Path, args: &[&str]) -> String {
    let o = replay(run, args);
    assert!(
        !o.status.success(),
        "replay {args:?} should fail: {}",
        text(&o)
    );
    String::from_utf8_lossy(&o.stderr).to_string()
}

#[test]
fn every_attitude_controller_position_loop_and_estimator_replay_as_recorded() {
    let src = circle(
        r#""lmpc", "fbl-lmpc", "nmpc", "adaptive-fbl-lmpc""#,
        "",
        "parallel_flights = 2",
    );
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let run = done.run.run_dir();
    for controller in ["lmpc", "fbl-lmpc", "nmpc", "adaptive-fbl-lmpc"] {
        let flight = format!("circle/circle/{controller}");
        let out = succeeds(&run, &[&flight, "--service", "attitude-mpc"]);
        assert_answered(&out, &format!("attitude-mpc ({controller} #1)"));
        for service in ["position-pid", "estimator"] {
            let out = succeeds(&run, &[&flight, "--service", service]);
            assert_answered(&out, service);
        }
    }
    // Another controller on the same inputs: how it differs, not a failure.
    let out = succeeds(
        &run,
        &[
            "circle/circle/lmpc",
            "--service",
            "attitude-mpc",
            "--controller",
            "nmpc",
        ],
    );
    assert!(
        out.contains("U2 roll torque") && out.contains("nmpc here"),
        "{out}"
    );
    // A flight given by the stem of its files is the same flight.
    succeeds(&run, &["circle_circle_lmpc", "--service", "attitude-mpc"]);

    // A changed controller (a heavier roll weight in its plan) no longer
    // answers as recorded: the replay says where, and fails.
    let plan_path = run.join("plans/0000.json");
    let mut plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    assert_eq!(plan["name"], "circle/circle/lmpc");
    let q = &mut plan["mpc"]["lmpc"]["q"][0];
    *q = serde_json::json!(q.as_f64().unwrap() * 2.0);
    std::fs::write(&plan_path, plan.to_string()).unwrap();
    let err = fails(&run, &["circle/circle/lmpc", "--service", "attitude-mpc"]);
    assert!(err.contains("answers differ from the recording"), "{err}");

    let err = fails(&run, &["circle/circle/lmpc", "--service", "plant"]);
    assert!(
        err.contains("attitude-mpc, position-pid or estimator"),
        "{err}"
    );
    let err = fails(&run, &["circle/circle/none", "--service", "estimator"]);
    assert!(
        err.contains("has no recording of") && err.contains("circle/circle/nmpc"),
        "{err}"
    );
    assert!(done.leftovers().is_empty(), "{:?}", done.leftovers());
}

/// Telemetry with what the wall clock decides left out.
fn untimed(rows: Vec<TelemetryRow>) -> Vec<TelemetryRow> {
    rows.into_iter()
        .map(|r| TelemetryRow {
            trajectory_us: 0.0,
            position_pid_us: 0.0,
            attitude_mpc_us: 0.0,
            plant_us: 0.0,
            estimator_us: 0.0,
            ..r
        })
        .collect()
}

#[test]
fn a_flight_with_a_swap_and_a_kill_flies_again_message_for_message() {
    let src = circle(
        r#""lmpc""#,
        r#"{ at = 1.5, swap = "nmpc" }, { at = 2.5, kill = "attitude-mpc" }"#,
        "",
    );
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let run = done.run.run_dir();
    let flight = "circle/circle/lmpc";
    let kinds: Vec<String> = done
        .metrics()
        .events
        .iter()
        .map(|e| e.kind.clone())
        .collect();
    assert!(
        kinds.contains(&"swap".into()) && kinds.contains(&"kill".into()),
        "{kinds:?}"
    );

    let again = done.run.dir.path().join("again");
    let out = succeeds(
        &run,
        &[flight, "--verify", "--out", again.to_str().unwrap()],
    );
    assert!(
        out.contains("quadmpc/events") && out.contains("verified:"),
        "{out}"
    );
    assert!(!out.contains("differ"), "{out}");
    // Each MPC instance of the swap and the kill replays open loop too.
    for id in ["1", "2", "3"] {
        let out = succeeds(&run, &[flight, "--service", "attitude-mpc", "--id", id]);
        assert!(
            out.contains(&format!("#{id}): ")) && out.contains("identical"),
            "{out}"
        );
    }

    // `quadmpc run RUN/scenario.toml`, the run's resolved scenario, flies
    // the same flight: the same telemetry but for the compute times.
    let rerun = Command::new(bin_dir().join("quadmpc"))
        .arg("run")
        .arg(run.join("scenario.toml"))
        .arg("--out")
        .arg(done.run.dir.path().join("rerun"))
        .env("QUADMPC_CACHE_DIR", done.run.dir.path().join("cache"))
        .output()
        .expect("quadmpc run starts");
    assert!(rerun.status.success(), "{}", text(&rerun));
    let file = telemetry_file(flight);
    assert_eq!(
        untimed(read_telemetry(
            &done.run.dir.path().join("rerun").join(&file)
        )),
        untimed(read_telemetry(&run.join(&file)))
    );

    // A recording cut short (its launcher killed mid-flight) cannot be
    // verified; an open-loop replay still plays what it holds.
    let recording = run.join(recording_file(flight));
    let bytes = std::fs::read(&recording).unwrap();
    std::fs::write(&recording, &bytes[..bytes.len() / 2]).unwrap();
    let err = fails(&run, &[flight, "--verify"]);
    assert!(err.contains("ends before its summary"), "{err}");
    let o = replay(&run, &[flight, "--service", "position-pid"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("ends early"),
        "{}",
        text(&o)
    );
    assert!(done.leftovers().is_empty(), "{:?}", done.leftovers());
}

#[test]
fn a_real_time_flight_is_not_verified_and_says_why() {
    let src = circle(r#""lmpc""#, "", r#"mode = "real-time""#);
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let err = fails(&done.run.run_dir(), &["circle/circle/lmpc", "--verify"]);
    assert!(err.contains("real-time mode"), "{err}");
    assert!(done.leftovers().is_empty(), "{:?}", done.leftovers());
}
