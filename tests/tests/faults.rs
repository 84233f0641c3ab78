//! Faults during a flight of the real process graph (issue #9): a killed
//! service, a killed plant, Ctrl-C, and bad messages injected into the loop.

use quadmpc_services::namespace;
use quadmpc_services::topic::Outbox;
use quadmpc_tests::{Run, max_error_from};
use shared_types::api::LiveRun;
use shared_types::services::{ACTUATOR_COMMAND, ESTIMATE, SETPOINT};
use shared_types::{ActuatorCommand, Setpoint, Stamp, StateEstimate};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(600);

fn scenario(duration_s: f64, experiments: &str) -> String {
    format!(
        r#"
name = "fault-test"
[estimator]
mode = "truth"
[reference]
duration_s = {duration_s}
[graph]
# Generous: a loaded machine must not turn a slow answer into a missed tick.
tick_timeout_ms = 1000.0
handover_on_time_ticks = 10
{experiments}
"#
    )
}

fn circle_with(name: &str, events: &str) -> String {
    format!(
        r#"
[[experiments]]
name = "{name}"
kind = "tracking"
trajectories = ["circle"]
controllers = ["lmpc"]
events = [{events}]
"#
    )
}

/// Pids of every process a run started, from its metrics.
fn service_pids(m: &shared_types::outputs::RunMetrics) -> Vec<u32> {
    m.services
        .iter()
        .flat_map(|f| f.services.values().map(|s| s.pid))
        .collect()
}

fn alive(pid: u32) -> bool {
    std::path::Path::new(&format!("/proc/{pid}")).exists()
}

#[test]
fn killed_loop_services_are_restarted_and_the_flight_goes_on() {
    let kills = ["estimator", "trajectory", "position-pid"]
        .map(|s| {
            circle_with(
                &format!("kill-{s}"),
                &format!(r#"{{ at = 2.0, kill = "{s}" }}"#),
            )
        })
        .concat();
    let done = Run::start(&scenario(5.0, &kills)).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    assert!(m.complete);
    for (service, (t, e)) in ["estimator", "trajectory", "position-pid"]
        .iter()
        .zip(m.tracking.iter().zip(&m.events))
    {
        assert!(t.complete && !t.diverged, "{}: {:?}", t.flight, t.diagnosis);
        assert_eq!(t.ticks, 500);
        assert_eq!(
            (e.kind.as_str(), e.from.as_str(), e.recovered),
            ("kill", *service, true),
            "{e:?}"
        );
        assert_eq!(e.to, format!("{service}#2"));
        let services = &m
            .services
            .iter()
            .find(|s| s.flight == t.flight)
            .unwrap()
            .services;
        assert!(
            services[&format!("{service}#2")].messages > 250,
            "the replacement answered"
        );
        let rows = done.telemetry(&t.flight);
        assert!(max_error_from(&rows, 2.0) < 1.0);
        assert!(rows.iter().filter(|r| r.t_s > 2.0).all(|r| r.z_m > 1.0));
    }
    assert!(
        service_pids(&m).iter().all(|p| !alive(*p)),
        "orphaned processes"
    );
    assert!(done.leftovers().is_empty());
}

#[test]
fn a_killed_plant_ends_the_run_with_a_clear_error_and_keeps_the_record() {
    let src = scenario(
        5.0,
        &circle_with("kill-plant", r#"{ at = 2.0, kill = "plant" }"#),
    );
    let done = Run::start(&src).wait(LIMIT);
    assert!(!done.status.success());
    let err = done.stderr();
    assert!(
        err.contains("the plant (pid") && err.contains("cannot go on without it"),
        "{err}"
    );
    assert!(err.contains("complete = false"), "{err}");
    let m = done.metrics();
    assert!(!m.complete);
    let t = &m.tracking[0];
    assert!(
        !t.complete && t.diagnosis.as_deref().is_some_and(|d| d.contains("plant")),
        "{t:?}"
    );
    let rows = done.telemetry(&t.flight);
    assert!(
        (150..=200).contains(&rows.len()),
        "{} rows kept",
        rows.len()
    );
    assert!(!m.events[0].recovered);
    assert!(
        service_pids(&m).iter().all(|p| !alive(*p)),
        "orphaned processes"
    );
    assert!(done.leftovers().is_empty());
}

#[test]
fn ctrl_c_stops_the_graph_and_keeps_what_was_recorded() {
    let run = Run::start(&scenario(60.0, &circle_with("long", "")));
    // Wait until the flight is in the air and some telemetry is written.
    run.wait_for(LIMIT, |dir| {
        std::fs::metadata(dir.join("telemetry/long_circle_lmpc.csv"))
            .is_ok_and(|m| m.len() > 20_000)
    });
    run.signal(libc::SIGINT);
    let done = run.wait(Duration::from_secs(30));
    assert!(!done.status.success());
    assert!(done.stderr().contains("interrupted"), "{}", done.stderr());
    let m = done.metrics();
    assert!(!m.complete);
    let t = &m.tracking[0];
    assert!(!t.complete);
    let rows = done.telemetry(&t.flight);
    assert!(
        !rows.is_empty() && (rows.len() as u64) < 6000,
        "{} rows",
        rows.len()
    );
    assert_eq!(rows.len() as u64, t.ticks);
    assert!(
        service_pids(&m).iter().all(|p| !alive(*p)),
        "orphaned processes"
    );
    assert!(done.leftovers().is_empty());
}

#[test]
fn bad_messages_are_counted_and_never_applied() {
    let run = Run::start(&scenario(60.0, &circle_with("inject", "")));
    // In the air: every service has subscribed.
    run.wait_for(LIMIT, |dir| {
        std::fs::metadata(dir.join("telemetry/inject_circle_lmpc.csv"))
            .is_ok_and(|m| m.len() > 1000)
    });
    let live: LiveRun =
        serde_json::from_str(&std::fs::read_to_string(run.run_dir().join("live.json")).unwrap())
            .unwrap();
    {
        let node = namespace::node(&live.namespace, "intruder").unwrap();
        let commands = Outbox::<ActuatorCommand>::open(&node, &ACTUATOR_COMMAND).unwrap();
        let setpoints = Outbox::<Setpoint>::open(&node, &SETPOINT).unwrap();
        let estimates = Outbox::<StateEstimate>::open(&node, &ESTIMATE).unwrap();
        for tick in 0..20 {
            let stamp = Stamp::new(tick, 0.0);
            // The active instance's id, a NaN torque: the plant must not fly it.
            commands
                .send(ActuatorCommand {
                    stamp,
                    controller_id: 1,
                    u: [f64::NAN, 0.0, 0.0, 0.0],
                    ..Default::default()
                })
                .unwrap();
            // Id 0 is the plant's own fallback: nobody may speak for it.
            commands
                .send(ActuatorCommand {
                    stamp,
                    controller_id: 0,
                    u: [15.0, 0.0, 0.0, 0.0],
                    ..Default::default()
                })
                .unwrap();
            setpoints
                .send(Setpoint {
                    stamp,
                    position: [f64::INFINITY, 0.0, 3.0],
                    ..Default::default()
                })
                .unwrap();
            estimates
                .send(StateEstimate {
                    stamp,
                    attitude: [f64::NAN, 0.0, 0.0],
                    ..Default::default()
                })
                .unwrap();
            std::thread::sleep(Duration::from_millis(2));
        }
        // A sample lives as long as its publisher: keep ours until every
        // service has logged its rejections.
        let rejected = |log: &str| {
            let path = run.run_dir().join("logs/inject_circle_lmpc").join(log);
            std::fs::read_to_string(path)
                .unwrap_or_default()
                .matches("rejected")
                .count()
        };
        run.wait_for(LIMIT, |_| {
            rejected("plant.log") >= 40
                && rejected("position-pid.log") >= 20
                && rejected("attitude-mpc.log") >= 20
        });
    }
    let done = run.wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    let t = &m.tracking[0];
    assert!(t.complete && !t.diverged, "{:?}", t.diagnosis);
    assert_eq!(t.missed_ticks, 0);
    let s = &m.services[0].services;
    assert!(
        s["plant"].rejected >= 40,
        "plant rejected {}",
        s["plant"].rejected
    );
    assert!(
        s["position-pid"].rejected >= 20,
        "position-pid rejected {}",
        s["position-pid"].rejected
    );
    assert!(
        s["attitude-mpc"].rejected >= 20,
        "attitude-mpc rejected {}",
        s["attitude-mpc"].rejected
    );
    let rows = done.telemetry(&t.flight);
    assert_eq!(rows.len(), 6000);
    assert!(rows.iter().all(|r| {
        [r.u1_n, r.u2_nm, r.u3_nm, r.u4_nm, r.ref_x_m, r.est_roll_rad]
            .iter()
            .all(|v| v.is_finite())
    }));
    assert!(done.leftovers().is_empty());
}

#[test]
fn a_diverging_flight_is_diagnosed_and_its_telemetry_kept() {
    // One-step horizon at 10 Hz on the figure-eight: the pitch runs away.
    let src = scenario(
        6.0,
        r#"
[[experiments]]
name = "unstable"
kind = "tracking"
trajectories = ["figure-eight"]
controllers = ["lmpc"]
horizon = { ts_s = 0.1, np = 1, nc = 1 }
"#,
    );
    let done = Run::start(&src).wait(LIMIT);
    // A diverged flight is a result, not a failure of the run.
    done.expect_success();
    let m = done.metrics();
    assert!(m.complete);
    let t = &m.tracking[0];
    assert!(t.diverged);
    let why = t.diagnosis.as_deref().unwrap_or_default();
    // Which service, which tick, which quantity.
    assert!(
        why.contains("plant") && why.contains("tick 31") && why.contains("pitch"),
        "{why}"
    );
    let rows = done.telemetry(&t.flight);
    assert_eq!(rows.len(), 31, "rows up to the divergence");
    assert!(rows.last().unwrap().pitch_rad.abs() < std::f64::consts::FRAC_PI_2);
    assert!(done.leftovers().is_empty());
}
