//! `quadmpc serve`'s HTTP API and live stream, with real requests against a
//! loopback port (SPEC §7): listing, metrics, telemetry, 404 for what does
//! not exist, 400 for what is malformed, no way out of the served directory,
//! live rows from the iceoryx2 topics, swap requests, and clients that leave.

mod common;

use common::*;
use shared_types::api::{LIVE_FILE, LiveMessage, RunSummary};
use shared_types::outputs::RunMetrics;
use std::time::Duration;

fn setup() -> (tempfile::TempDir, TestServer) {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("runs");
    write_run(&runs, "r1");
    write_run(&runs, "r2");
    // Things that must never be served.
    std::fs::write(tmp.path().join("secret.txt"), "secret").unwrap();
    std::fs::create_dir_all(runs.join("not-a-run")).unwrap();
    let web = tmp.path().join("web");
    std::fs::create_dir_all(&web).unwrap();
    std::fs::write(web.join("index.html"), "<!doctype html><title>page</title>").unwrap();
    std::fs::write(web.join("quadmpc_dashboard_bg.wasm"), b"\0asm").unwrap();
    let server = TestServer::start(&runs, &web);
    (tmp, server)
}

#[test]
fn lists_runs_and_serves_their_metrics_and_telemetry() {
    let (_tmp, server) = setup();
    let r = get(server.addr, "/api/runs");
    assert_eq!(r.status, 200, "{}", r.text());
    let runs: Vec<RunSummary> = serde_json::from_slice(&r.body).unwrap();
    let ids: Vec<&str> = runs.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(
        ids,
        ["r1", "r2"],
        "not-a-run has no metrics.json and is not listed"
    );
    assert!(runs[0].complete && !runs[0].live);
    assert_eq!(
        runs[0].flights,
        [
            "tracking/circle/lmpc",
            "tracking/circle/nmpc",
            "attitude/step/nmpc"
        ]
    );

    let r = get(server.addr, "/api/runs/r1");
    assert_eq!(r.status, 200);
    assert!(
        r.headers
            .to_ascii_lowercase()
            .contains("content-type: application/json")
    );
    let metrics: RunMetrics = serde_json::from_slice(&r.body).unwrap();
    assert_eq!(metrics.tracking.len(), 2);

    // By file stem, with or without .csv, and by flight name with encoded slashes.
    for target in [
        "/api/runs/r1/telemetry/tracking_circle_nmpc",
        "/api/runs/r1/telemetry/tracking_circle_nmpc.csv",
        "/api/runs/r1/telemetry/tracking%2Fcircle%2Fnmpc",
    ] {
        let r = get(server.addr, target);
        assert_eq!(r.status, 200, "{target}: {}", r.text());
        assert!(
            r.headers
                .to_ascii_lowercase()
                .contains("content-type: text/csv"),
            "{target}"
        );
        let text = r.text();
        assert!(text.starts_with("tick,t_s,"), "{target}: {}", &text[..40]);
        assert_eq!(text.lines().count(), 401, "{target}: header + 400 ticks");
    }
}

#[test]
fn unknown_runs_and_flights_are_404() {
    let (_tmp, server) = setup();
    for target in [
        "/api/runs/r3",
        "/api/runs/not-a-run",
        "/api/runs/r3/telemetry/tracking_circle_nmpc",
        "/api/runs/r1/telemetry/tracking_helix_nmpc",
    ] {
        let r = get(server.addr, target);
        assert_eq!(r.status, 404, "{target}: {}", r.text());
        assert!(
            !r.text().trim().is_empty(),
            "{target}: the error says what is missing"
        );
    }
    assert_eq!(get(server.addr, "/no/such/page").status, 404);
}

#[test]
fn malformed_requests_are_400_and_nothing_outside_is_served() {
    let (_tmp, server) = setup();
    for target in [
        "/api/runs/..",
        "/api/runs/%2E%2E",
        "/api/runs/..%2Fsecret.txt",
        "/api/runs/.hidden",
        "/api/runs/r1%20x",
        "/api/runs/../telemetry/x",
        "/api/runs/r1/telemetry/..",
        "/api/runs/r1/telemetry/..%2F..%2Fsecret.txt",
        "/api/runs/r1/telemetry/%2E%2E%2Fmetrics.json",
    ] {
        let r = get(server.addr, target);
        assert_eq!(r.status, 400, "{target}: {}", r.text());
        assert!(
            !r.text().contains("secret") || r.text().contains("not a"),
            "{target}"
        );
    }
    // Page files: only what is in the web directory.
    for target in [
        "/../secret.txt",
        "/%2E%2E/secret.txt",
        "/..%2Fsecret.txt",
        "/runs/r1/metrics.json",
        "//etc/passwd",
    ] {
        let r = get(server.addr, target);
        assert_eq!(r.status, 404, "{target}: {}", r.text());
    }
    let r = get(server.addr, "/");
    assert_eq!(r.status, 200);
    assert!(r.text().contains("<title>page</title>"));
    let r = get(server.addr, "/quadmpc_dashboard_bg.wasm");
    assert_eq!(r.status, 200);
    assert!(
        r.headers
            .to_ascii_lowercase()
            .contains("content-type: application/wasm")
    );

    // Swap: bad JSON, unknown fields, a controller that is not an MPC.
    for body in [
        "{",
        "[]",
        r#"{"controller":"nmpc","at":1}"#,
        r#"{"controller":"pid"}"#,
        r#"{"controller":"fallback-pd"}"#,
    ] {
        let r = http(server.addr, "POST", "/api/swap", Some(body));
        assert_eq!(r.status, 400, "{body}: {}", r.text());
    }
    // Well-formed, but no live run.
    let r = http(
        server.addr,
        "POST",
        "/api/swap",
        Some(r#"{"controller":"nmpc"}"#),
    );
    assert_eq!(r.status, 409, "{}", r.text());
    assert!(r.text().contains("no live run"), "{}", r.text());
}

#[test]
fn an_unbuilt_page_says_how_to_build_it() {
    let tmp = tempfile::tempdir().unwrap();
    write_run(tmp.path(), "r1");
    let server = TestServer::start(&tmp.path().join("r1"), &tmp.path().join("no-web"));
    let r = get(server.addr, "/");
    assert_eq!(r.status, 503);
    assert!(r.text().contains("scripts/build-web.sh"), "{}", r.text());
    // A run directory served on its own is the one run of the list.
    let runs: Vec<RunSummary> =
        serde_json::from_slice(&get(server.addr, "/api/runs").body).unwrap();
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0].id, "r1");
    assert_eq!(
        get(server.addr, "/api/runs/r1/telemetry/attitude_step_nmpc").status,
        200
    );
}

/// Reads text frames until `f` accepts one.
fn read_until<T>(
    ws: &mut tungstenite::WebSocket<std::net::TcpStream>,
    mut f: impl FnMut(LiveMessage) -> Option<T>,
) -> T {
    loop {
        match ws.read().expect("the stream goes on") {
            tungstenite::Message::Text(t) => {
                if let Some(v) = f(serde_json::from_str(&t).expect("a LiveMessage")) {
                    return v;
                }
            }
            tungstenite::Message::Close(c) => panic!("the server closed the stream: {c:?}"),
            _ => {}
        }
    }
}

fn connect(server: &TestServer) -> tungstenite::WebSocket<std::net::TcpStream> {
    let stream = std::net::TcpStream::connect(server.addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let (ws, _) = tungstenite::client(format!("ws://{}/ws/live", server.addr), stream).unwrap();
    ws
}

#[test]
fn live_rows_stream_from_the_graph_and_clients_may_leave_mid_stream() {
    let (tmp, server) = setup();
    let run_dir = tmp.path().join("runs").join("live1");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("api");
    let flight = FakeFlight::start(&ns, Duration::from_millis(5), true);
    // A client that connects before the run appears waits for it.
    let mut first = connect(&server);
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");

    let (run, name) = read_until(&mut first, |m| match m {
        LiveMessage::Flight { run, flight, .. } => Some((run, flight)),
        _ => None,
    });
    assert_eq!(
        (run.as_str(), name.as_str()),
        ("live1", "tracking/circle/nmpc")
    );
    let rows = read_until(&mut first, |m| match m {
        LiveMessage::Rows { flight, rows, .. } if !rows.is_empty() => Some((flight, rows)),
        _ => None,
    });
    assert_eq!(rows.0, "tracking/circle/nmpc");
    let r = &rows.1[0];
    let expected = circle_row(r.tick, "nmpc", 0.3);
    assert!(
        (r.x_m - expected.x_m).abs() < 1e-12 && (r.ref_y_m - expected.ref_y_m).abs() < 1e-12,
        "{r:?}"
    );
    assert_eq!(
        r.controller, "nmpc",
        "kind learnt from the actuator commands"
    );
    assert!(rows.1.windows(2).all(|w| w[1].tick > w[0].tick));

    let runs: Vec<RunSummary> =
        serde_json::from_slice(&get(server.addr, "/api/runs").body).unwrap();
    assert!(
        runs.iter()
            .any(|r| r.id == "live1" && r.live && r.scenario == "fake live flight")
    );
    let r = get(server.addr, "/api/runs/live1");
    assert_eq!(r.status, 404, "no metrics.json while flying: {}", r.text());

    // Swap: the request reaches the launcher's subscriber.
    let r = http(
        server.addr,
        "POST",
        "/api/swap",
        Some(r#"{"controller":"lmpc"}"#),
    );
    assert_eq!(r.status, 202, "{}", r.text());
    let got = wait_for(Duration::from_secs(5), || {
        flight.swaps.lock().unwrap().first().copied()
    })
    .expect("swap request arrived");
    assert_eq!(
        got.controller_kind,
        shared_types::ControllerKind::Lmpc as u32
    );

    // One client vanishes without a close frame, another says goodbye properly.
    drop(first);
    // A client that joins mid-flight gets the flight from its first row on.
    let mut second = connect(&server);
    read_until(&mut second, |m| {
        matches!(m, LiveMessage::Flight { .. }).then_some(())
    });
    let first_tick = read_until(&mut second, |m| match m {
        LiveMessage::Rows { rows, .. } => rows.first().map(|r| r.tick),
        _ => None,
    });
    assert_eq!(
        first_tick, rows.1[0].tick,
        "the late client starts where the flight's stream started"
    );
    second.close(None).unwrap();
    let _ = second.flush();
    drop(second);

    // The server and the stream go on.
    let mut third = connect(&server);
    let before = flight.ticks_sent.load(std::sync::atomic::Ordering::Relaxed);
    let tick = read_until(&mut third, |m| match m {
        LiveMessage::Rows { rows, .. } => rows.last().map(|r| r.tick).filter(|t| *t > before),
        _ => None,
    });
    assert!(tick > before);
    assert_eq!(get(server.addr, "/api/runs").status, 200);
    assert!(server.running());

    // The run ends: clients are told so.
    std::fs::remove_file(run_dir.join(LIVE_FILE)).unwrap();
    let ended = read_until(&mut third, |m| match m {
        LiveMessage::Ended { run } => Some(run),
        _ => None,
    });
    assert_eq!(ended, "live1");
    let r = http(
        server.addr,
        "POST",
        "/api/swap",
        Some(r#"{"controller":"nmpc"}"#),
    );
    assert_eq!(r.status, 409, "{}", r.text());
}

#[test]
fn swap_without_a_listening_launcher_is_503() {
    let (tmp, server) = setup();
    let run_dir = tmp.path().join("runs").join("live2");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("swap");
    let _flight = FakeFlight::start(&ns, Duration::from_millis(5), false);
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");
    let r = wait_for(Duration::from_secs(10), || {
        let r = http(
            server.addr,
            "POST",
            "/api/swap",
            Some(r#"{"controller":"nmpc"}"#),
        );
        (r.status != 409).then_some(r)
    })
    .expect("the server found the live run");
    assert_eq!(r.status, 503, "{}", r.text());
    assert!(r.text().contains("does not listen"), "{}", r.text());
    // Once the record is gone the server leaves the namespace and says there is no live run.
    std::fs::remove_file(run_dir.join(LIVE_FILE)).unwrap();
    wait_for(Duration::from_secs(5), || {
        (http(
            server.addr,
            "POST",
            "/api/swap",
            Some(r#"{"controller":"nmpc"}"#),
        )
        .status
            == 409)
            .then_some(())
    })
    .expect("the server noticed the run ended");
}
