//! Faults during a flight of the real process graph: a killed
//! service, a killed plant, Ctrl-C, and bad messages injected into the loop.

use quadmpc_services::namespace;
use quadmpc_services::topic::Outbox;
use quadmpc_tests::{Run, max_error_from};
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
    let kills = m.events.iter().filter(|e| e.kind == "kill");
    for (service, (t, e)) in ["estimator", "trajectory", "position-pid"]
        .iter()
        .zip(m.tracking.iter().zip(kills))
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
    // Lock-step at full speed: 30 000 ticks leave seconds of flight for the
    // burst, and more on a loaded machine, where the loop is slower.
    let run = Run::start(&scenario(300.0, &circle_with("inject", "")));
    // In the air: every service has subscribed.
    run.wait_for(LIMIT, |dir| {
        std::fs::metadata(dir.join("telemetry/inject_circle_lmpc.csv"))
            .is_ok_and(|m| m.len() > 1000)
    });
    let live = run.live();
    const BURST: u64 = 20;
    // A sample lives as long as its publisher: the intruder stays until the
    // run is over, so every sample is either read (and rejected) or lost to
    // a full inbox, and counted either way.
    let node = namespace::node(&live.namespace, "intruder").unwrap();
    let commands = Outbox::<ActuatorCommand>::open(&node, &ACTUATOR_COMMAND).unwrap();
    let setpoints = Outbox::<Setpoint>::open(&node, &SETPOINT).unwrap();
    let estimates = Outbox::<StateEstimate>::open(&node, &ESTIMATE).unwrap();
    for tick in 0..BURST {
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
    // Otherwise the burst met no loop and this test would prove nothing.
    let still_flying = std::fs::read_to_string(run.run_dir().join("live.json"))
        .is_ok_and(|t| t.contains(&live.namespace));
    assert!(still_flying, "the flight ended before the burst was sent");
    let done = run.wait(LIMIT);
    drop((commands, setpoints, estimates, node));
    done.expect_success();
    let m = done.metrics();
    let t = &m.tracking[0];
    assert!(t.complete && !t.diverged, "{:?}", t.diagnosis);
    assert_eq!(t.missed_ticks, 0);
    let s = &m.services[0].services;
    // Each bad sample reached each subscriber: rejected, or lost and counted.
    for (service, sent) in [
        ("plant", 2 * BURST),
        ("position-pid", 2 * BURST),
        ("attitude-mpc", BURST),
    ] {
        let seen = s[service].rejected + s[service].lost;
        assert!(
            seen >= sent,
            "{service}: {} rejected + {} lost < {sent} sent",
            s[service].rejected,
            s[service].lost
        );
    }
    let rows = done.telemetry(&t.flight);
    assert_eq!(rows.len(), 30_000);
    assert!(rows.iter().all(|r| {
        [r.u1_n, r.u2_nm, r.u3_nm, r.u4_nm, r.ref_x_m, r.est_roll_rad]
            .iter()
            .all(|v| v.is_finite())
    }));
    assert!(done.leftovers().is_empty());
}

#[test]
fn a_frozen_mpc_is_declared_dead_restarted_and_its_fallback_episode_recorded() {
    // SIGSTOP, not a crash: the process lives and never answers. Lock-step
    // then waits out every tick's timeout (0.25 s) while the fallback flies.
    let src = scenario(
        5.0,
        &circle_with("freeze", r#"{ at = 2.0, freeze = "attitude-mpc" }"#),
    )
    .replace(
        "tick_timeout_ms = 1000.0",
        "tick_timeout_ms = 250.0\ndead_after_s = 1.0",
    );
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    let t = &m.tracking[0];
    assert!(t.complete && !t.diverged, "{:?}", t.diagnosis);
    assert_eq!(t.ticks, 500);
    let kinds: Vec<&str> = m.events.iter().map(|e| e.kind.as_str()).collect();
    // Short lines: a CI log keeps the end of a long failure message only.
    let said: Vec<String> = m
        .events
        .iter()
        .map(|e| format!("{} {} -> {}: {}", e.kind, e.from, e.to, e.detail))
        .collect();
    assert_eq!(
        kinds,
        ["freeze", "unresponsive", "fallback"],
        "\n{}",
        said.join("\n")
    );
    let (dead, episode) = (&m.events[1], &m.events[2]);
    assert_eq!(
        (dead.from.as_str(), dead.to.as_str(), dead.recovered),
        ("attitude-mpc (lmpc #1)", "attitude-mpc (lmpc #2)", true),
        "{dead:?}"
    );
    assert!(dead.detail.contains("no answer for"), "{dead:?}");
    // The fallback flew until the frozen instance was declared dead and its
    // replacement took over: a part of the rest of the flight (300 ticks),
    // and the flight did not crawl on (each tick waiting out its timeout).
    let ticks = episode.ticks.expect("an episode counts its ticks");
    assert!((2..150).contains(&ticks), "{episode:?}");
    assert!(t.wall_s < 20.0, "{} s wall", t.wall_s);
    assert_eq!(episode.at_s, 2.0, "{episode:?}");
    assert!(
        episode.recovered && episode.to == "attitude-mpc (lmpc #2)",
        "{episode:?}"
    );
    let rows = done.telemetry(&t.flight);
    let fallback = rows
        .iter()
        .filter(|r| r.controller == "fallback-pd")
        .count();
    assert_eq!(fallback as u64, ticks);
    assert!(rows.iter().filter(|r| r.t_s > 2.0).all(|r| r.z_m > 1.0));
    assert!(
        service_pids(&m).iter().all(|p| !alive(*p)),
        "orphaned processes"
    );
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

#[test]
fn a_killed_launcher_leaves_the_flight_in_the_air_listed_and_reportable() {
    let run = Run::start(&scenario(600.0, &circle_with("long", "")));
    run.wait_for(LIMIT, |dir| {
        std::fs::metadata(dir.join("telemetry/long_circle_lmpc.csv"))
            .is_ok_and(|m| m.len() > 200_000)
    });
    // A checkpoint of the flight in the air is at most a second old.
    std::thread::sleep(Duration::from_millis(1500));
    run.signal(libc::SIGKILL);
    let done = run.wait(Duration::from_secs(30));
    let m = done.metrics();
    assert!(!m.complete);
    assert_eq!(m.tracking.len(), 1, "the flight in the air is listed");
    let t = &m.tracking[0];
    assert!(!t.complete && t.ticks > 0, "{t:?}");
    assert!(
        t.diagnosis
            .as_deref()
            .is_some_and(|d| d.contains("in the air")),
        "{t:?}"
    );
    // Its children follow the launcher (parent-death signal).
    let pids = service_pids(&m);
    assert_eq!(pids.len(), 5);
    let until = std::time::Instant::now() + Duration::from_secs(10);
    while pids.iter().any(|p| alive(*p)) && std::time::Instant::now() < until {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(pids.iter().all(|p| !alive(*p)), "orphaned processes");
    let report = std::process::Command::new(quadmpc_tests::bin_dir().join("quadmpc"))
        .arg("report")
        .arg(done.run.run_dir())
        .env("WGPU_BACKEND", "gl")
        .output()
        .unwrap();
    assert!(report.status.success(), "{report:?}");
    let md = std::fs::read_to_string(done.run.run_dir().join("report.md")).unwrap();
    assert!(md.contains("incomplete run") && md.contains("long"), "{md}");
}

#[test]
fn a_hang_up_stops_the_graph_like_ctrl_c() {
    let run = Run::start(&scenario(600.0, &circle_with("long", "")));
    run.wait_for(LIMIT, |dir| {
        std::fs::metadata(dir.join("telemetry/long_circle_lmpc.csv"))
            .is_ok_and(|m| m.len() > 20_000)
    });
    run.signal(libc::SIGHUP);
    let done = run.wait(Duration::from_secs(30));
    assert!(!done.status.success());
    assert!(done.stderr().contains("interrupted"), "{}", done.stderr());
    let m = done.metrics();
    let t = &m.tracking[0];
    assert!(!m.complete && !t.complete);
    assert_eq!(done.telemetry(&t.flight).len() as u64, t.ticks);
    assert!(
        service_pids(&m).iter().all(|p| !alive(*p)),
        "orphaned processes"
    );
    assert!(done.leftovers().is_empty());
}

#[test]
fn a_closed_stdout_is_not_an_error() {
    // `quadmpc run … | head -1`: the reader is gone before the first line.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("input.toml");
    std::fs::write(&file, scenario(1.0, &circle_with("short", ""))).unwrap();
    let mut child = std::process::Command::new(quadmpc_tests::bin_dir().join("quadmpc"))
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(dir.path().join("run"))
        .env("QUADMPC_CACHE_DIR", dir.path().join("cache"))
        .env("WGPU_BACKEND", "gl")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let pid = child.id();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.path().join("run/report.md").is_file());
    assert!(quadmpc_tests::leftovers_of(pid).is_empty());
}

#[test]
fn a_late_tick_in_real_time_names_the_service_that_was_late() {
    // Real time, and the MPC hangs at 1 s: its ticks are missed until it is
    // declared dead; each late tick says which hop of the chain was silent.
    let src = scenario(
        3.0,
        &circle_with("late", r#"{ at = 1.0, freeze = "attitude-mpc" }"#),
    )
    .replace(
        "[graph]",
        "[graph]\nmode = \"real-time\"\ndead_after_s = 0.5",
    )
    .replace("tick_timeout_ms = 1000.0", "tick_timeout_ms = 50.0");
    let done = Run::start(&src).wait(LIMIT);
    done.expect_success();
    let m = done.metrics();
    let s = &m.services[0];
    // The margin is measured: answers came, some time after each tick.
    let l = &s.answer_latency_us;
    assert!(l.median > 0.0 && l.p99 >= l.median, "{l:?}");
    // Each late tick blames the first silent hop, else the slowest (on a
    // loaded machine other services are late too, now and then).
    for t in &s.late_ticks {
        let i = shared_types::graph::chain()
            .position(|n| n.service.name() == t.service)
            .expect("a service of the chain");
        match t.hops_ms.iter().position(Option::is_none) {
            Some(silent) => assert_eq!(i, silent, "{t:?}"),
            None => assert!(t.hops_ms.iter().all(|h| h <= &t.hops_ms[i]), "{t:?}"),
        }
    }
    // The frozen MPC's ticks: everyone else answered, the MPC did not.
    let frozen = s.late_ticks.iter().find(|t| {
        t.t_s >= 1.0 && t.service == "attitude-mpc" && t.hops_ms[..3].iter().all(Option::is_some)
    });
    assert!(frozen.is_some(), "{:?}", s.late_ticks);
    // The first few are printed (on a loaded machine they may be others').
    assert!(
        done.stdout().contains(") missed: late "),
        "{}",
        done.stdout()
    );
}
