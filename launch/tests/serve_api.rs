//! `quadmpc serve`'s HTTP API and live stream, with real requests against a
//! loopback port (docs/interfaces.md): listing, metrics, telemetry, 404 for what does
//! not exist, 400 for what is malformed, no way out of the served directory,
//! live rows from the iceoryx2 topics, swap requests, and clients that leave.

mod common;

use common::*;
use shared_types::api::{LIVE_FILE, LiveMessage, RunSummary};
use shared_types::outputs::RunMetrics;
use shared_types::services::MAX_READERS;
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

/// The wasm goes compressed to a client that takes gzip, as it is to every
/// browser; one that does not, or refuses it, gets the file itself.
#[test]
fn the_page_goes_gzip_compressed_to_a_client_that_takes_it() {
    let (tmp, server) = setup();
    let gz = b"\x1f\x8b compressed stand-in";
    std::fs::write(tmp.path().join("web/quadmpc_dashboard_bg.wasm.gz"), gz).unwrap();
    let fetch = |accept: &str| {
        http_with(
            server.addr,
            "GET",
            "/quadmpc_dashboard_bg.wasm",
            &[("Accept-Encoding", accept)],
            None,
        )
    };
    for accept in ["gzip, deflate, br", "br;q=1.0, GZIP;q=0.5"] {
        let r = fetch(accept);
        let head = r.headers.to_ascii_lowercase();
        assert_eq!(r.status, 200);
        assert!(head.contains("content-encoding: gzip"), "{accept}: {head}");
        assert!(head.contains("content-type: application/wasm"), "{head}");
        assert!(head.contains("vary: accept-encoding"), "{head}");
        assert_eq!(r.body, gz, "{accept}");
    }
    for accept in ["br", "gzip;q=0", "identity"] {
        let r = fetch(accept);
        assert!(
            !r.headers.to_ascii_lowercase().contains("content-encoding"),
            "{accept}"
        );
        assert_eq!(r.body, b"\0asm", "{accept}");
    }
    // A file with no compressed copy is sent as it is.
    let r = http_with(
        server.addr,
        "GET",
        "/",
        &[("Accept-Encoding", "gzip")],
        None,
    );
    assert!(r.text().contains("<title>page</title>"));
    assert!(!r.headers.to_ascii_lowercase().contains("content-encoding"));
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
    let head = r.headers.to_ascii_lowercase();
    assert!(head.contains("content-type: application/wasm"));
    assert!(!head.contains("content-encoding"), "{head}");
    assert_eq!(r.body, b"\0asm");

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
    // The launcher refuses a swap to what flies: the viewer is told why.
    let r = http(
        server.addr,
        "POST",
        "/api/swap",
        Some(r#"{"controller":"nmpc"}"#),
    );
    assert_eq!(r.status, 409, "{}", r.text());
    assert!(r.text().contains("flies already"), "{}", r.text());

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

#[test]
fn symlinks_that_lead_out_of_the_served_directory_are_not_followed() {
    let (tmp, server) = setup();
    let runs = tmp.path().join("runs");
    let outside = tmp.path().join("outside");
    let elsewhere = write_run(&outside, "elsewhere");
    let secret_metrics = std::fs::read_to_string(elsewhere.join("metrics.json"))
        .unwrap()
        .replace("server test", "SECRET outside");
    std::fs::write(elsewhere.join("metrics.json"), secret_metrics).unwrap();
    let link = |target: &std::path::Path, at: &std::path::Path| {
        std::os::unix::fs::symlink(target, at).unwrap();
    };
    // A run whose metrics.json leads outside.
    std::fs::create_dir_all(runs.join("r3")).unwrap();
    link(
        &elsewhere.join("metrics.json"),
        &runs.join("r3/metrics.json"),
    );
    // A run whose telemetry directory leads outside.
    write_run(&runs, "r4");
    std::fs::remove_dir_all(runs.join("r4/telemetry")).unwrap();
    link(&elsewhere.join("telemetry"), &runs.join("r4/telemetry"));
    // One telemetry file that leads outside, in a real telemetry directory.
    link(
        &elsewhere.join("telemetry/tracking_circle_lmpc.csv"),
        &runs.join("r2/telemetry/leak.csv"),
    );
    // A run directory that is itself a link outside.
    link(&elsewhere, &runs.join("r6"));
    // A live record that leads outside: the run must not look live.
    write_run(&runs, "r7");
    write_live_record(&outside, "tnowhere", "tracking/circle/nmpc");
    link(&outside.join(LIVE_FILE), &runs.join("r7").join(LIVE_FILE));
    // A page file that leads outside the web directory.
    link(
        &tmp.path().join("secret.txt"),
        &tmp.path().join("web/leak.html"),
    );
    // A link that stays inside is fine.
    std::fs::create_dir_all(runs.join("r8")).unwrap();
    link(
        std::path::Path::new("../r1/metrics.json"),
        &runs.join("r8/metrics.json"),
    );

    // A FIFO in place of metrics.json: opening it must not hang the server.
    std::fs::create_dir_all(runs.join("r9")).unwrap();
    let fifo = std::ffi::CString::new(runs.join("r9/metrics.json").to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o644) }, 0);

    let r = get(server.addr, "/api/runs");
    assert_eq!(r.status, 200);
    assert!(!r.text().contains("SECRET"), "{}", r.text());
    let listed: Vec<RunSummary> = serde_json::from_slice(&r.body).unwrap();
    let ids: Vec<&str> = listed.iter().map(|r| r.id.as_str()).collect();
    assert!(!ids.contains(&"r6"), "{ids:?}");
    assert!(!ids.contains(&"r3"), "its metrics.json is outside: {ids:?}");
    assert!(ids.contains(&"r8"), "{ids:?}");
    assert!(
        listed.iter().all(|r| !r.live),
        "a live record outside makes no run live: {listed:?}"
    );
    for target in [
        "/api/runs/r3",
        "/api/runs/r6",
        "/api/runs/r4/telemetry/tracking_circle_nmpc",
        "/api/runs/r4/telemetry/attitude_step_nmpc.csv",
        "/api/runs/r2/telemetry/leak",
        "/api/runs/r6/telemetry/tracking_circle_nmpc",
        "/api/runs/r9",
        "/leak.html",
    ] {
        let r = get(server.addr, target);
        assert!(
            r.status == 403 || r.status == 404,
            "{target}: {} {}",
            r.status,
            r.text()
        );
        let text = r.text();
        assert!(
            !text.contains("SECRET") && !text.contains("tick,t_s") && !text.contains("secret"),
            "{target}: {text}"
        );
    }
    assert_eq!(get(server.addr, "/api/runs/r8").status, 200);
    // The served directory may itself be a link: what is under it is inside.
    let linked = tmp.path().join("runs-link");
    link(&runs, &linked);
    let via_link = TestServer::start(&linked, &tmp.path().join("web"));
    assert_eq!(get(via_link.addr, "/api/runs/r1").status, 200);
    assert_eq!(
        get(via_link.addr, "/api/runs/r1/telemetry/tracking_circle_nmpc").status,
        200
    );
    assert_eq!(get(via_link.addr, "/api/runs/r3").status, 404);
}

/// POST /api/swap from a server until it has found the live run (to LMPC:
/// the stand-in flight's launcher refuses a swap to its NMPC with 409 too).
fn swap_when_found(server: std::net::SocketAddr) -> Reply {
    wait_for(Duration::from_secs(20), || {
        let r = http(
            server,
            "POST",
            "/api/swap",
            Some(r#"{"controller":"lmpc"}"#),
        );
        (r.status != 409).then_some(r)
    })
    .expect("the server found the live run")
}

#[test]
fn viewers_beyond_the_limit_are_refused_clearly_and_never_take_the_loops_ports() {
    let (tmp, first) = setup();
    let runs = tmp.path().join("runs");
    let web = tmp.path().join("web");
    let run_dir = runs.join("crowded");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("crowd");
    let flight = FakeFlight::start(&ns, Duration::from_millis(5), true);
    // One server more than may follow a flight, all waiting when it starts.
    let mut servers = vec![first];
    servers.extend((0..MAX_READERS).map(|_| TestServer::start(&runs, &web)));
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");

    let replies: Vec<Reply> = servers.iter().map(|s| swap_when_found(s.addr)).collect();
    let all: Vec<String> = replies
        .iter()
        .map(|r| format!("{} {}", r.status, r.text().trim()))
        .collect();
    let following: Vec<usize> = (0..replies.len())
        .filter(|i| replies[*i].status == 202)
        .collect();
    let refused: Vec<usize> = (0..replies.len())
        .filter(|i| replies[*i].status == 503)
        .collect();
    assert_eq!(following.len(), MAX_READERS, "{all:#?}");
    assert_eq!(refused.len(), 1, "{all:#?}");
    let why = format!("{MAX_READERS} viewers already follow this run (the limit is {MAX_READERS})");
    assert!(replies[refused[0]].text().contains(&why), "{all:#?}");
    // Its browsers are told so, not left waiting.
    let mut ws = connect(&servers[refused[0]]);
    let (run, reason) = read_until(&mut ws, |m| match m {
        LiveMessage::Unavailable { run, reason } => Some((run, reason)),
        _ => None,
    });
    assert_eq!(run, "crowded");
    assert!(reason.contains(&why), "{reason}");
    drop(ws);

    // Every port the loop's own processes open is still free.
    let loop_ports = LoopPorts::open(&ns).expect("the loop attaches beside its viewers");
    let before = flight.ticks_sent.load(std::sync::atomic::Ordering::Relaxed);
    wait_for(Duration::from_secs(5), || {
        (flight.ticks_sent.load(std::sync::atomic::Ordering::Relaxed) > before + 10).then_some(())
    })
    .expect("the flight flies on");

    // A viewer leaves: the refused server takes its seat.
    let late = servers.remove(refused[0]);
    drop(servers.remove(0));
    let r = wait_for(Duration::from_secs(10), || {
        let r = http(
            late.addr,
            "POST",
            "/api/swap",
            Some(r#"{"controller":"lmpc"}"#),
        );
        (r.status == 202).then_some(r)
    });
    assert!(
        r.is_some(),
        "the refused server follows once a seat is free"
    );
    let mut ws = connect(&late);
    read_until(&mut ws, |m| {
        matches!(m, LiveMessage::Rows { .. }).then_some(())
    });
    drop(loop_ports);
}

/// A WebSocket handshake to `/ws/live` with these extra headers: the
/// socket, or the HTTP status that refused it.
fn connect_with(
    addr: std::net::SocketAddr,
    headers: &[(&str, &str)],
) -> Result<tungstenite::WebSocket<std::net::TcpStream>, u16> {
    use tungstenite::client::IntoClientRequest;
    let stream = std::net::TcpStream::connect(addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut request = format!("ws://{addr}/ws/live")
        .into_client_request()
        .unwrap();
    for (k, v) in headers {
        request.headers_mut().insert(
            tungstenite::http::HeaderName::from_bytes(k.as_bytes()).unwrap(),
            v.parse().unwrap(),
        );
    }
    match tungstenite::client(request, stream) {
        Ok((ws, _)) => Ok(ws),
        Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(r))) => {
            Err(r.status().as_u16())
        }
        Err(e) => panic!("handshake: {e}"),
    }
}

#[test]
fn a_page_elsewhere_can_neither_drive_nor_read_the_live_run() {
    let (tmp, server) = setup();
    let run_dir = tmp.path().join("runs").join("live3");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("origin");
    let flight = FakeFlight::start(&ns, Duration::from_millis(5), true);
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");
    let addr = server.addr;
    let port = addr.port();
    let own = format!("http://{addr}");
    let foreign = [
        "http://evil.example".to_string(),
        format!("http://evil.example:{port}"),
        format!("http://127.0.0.1:{}", port.wrapping_add(1)),
        format!("http://127.0.0.1.evil.example:{port}"),
        "null".to_string(),
        "file://".to_string(),
        "not an origin".to_string(),
    ];
    let swap = r#"{"controller":"lmpc"}"#;
    for origin in &foreign {
        let h = [("Origin", origin.as_str())];
        let r = http_with(addr, "POST", "/api/swap", &h, Some(swap));
        assert_eq!(r.status, 403, "POST from {origin}: {}", r.text());
        assert!(r.text().contains("Origin"), "{}", r.text());
        assert_eq!(
            connect_with(addr, &h).err(),
            Some(403),
            "socket from {origin}"
        );
        let r = http_with(addr, "GET", "/api/runs", &h, None);
        assert_eq!(r.status, 403, "GET from {origin}: {}", r.text());
    }
    // A page served under a name that its DNS points at this machine.
    let rebound = [
        ("Host", format!("evil.example:{port}")),
        ("Origin", format!("http://evil.example:{port}")),
    ];
    let h: Vec<(&str, &str)> = rebound.iter().map(|(k, v)| (*k, v.as_str())).collect();
    assert_eq!(
        http_with(addr, "POST", "/api/swap", &h, Some(swap)).status,
        403
    );
    assert_eq!(
        http_with(addr, "GET", "/api/runs", &h[..1], None).status,
        403
    );
    assert_eq!(connect_with(addr, &h[1..]).err(), Some(403));
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        flight.swaps.lock().unwrap().is_empty(),
        "no refused request reached the launcher"
    );

    // The page's own origin, and clients that send none, are served.
    let mine = [("Origin", own.as_str())];
    let r = swap_when_found(addr);
    assert_eq!(r.status, 202, "{}", r.text());
    let r = http_with(addr, "POST", "/api/swap", &mine, Some(swap));
    assert_eq!(r.status, 202, "{}", r.text());
    let localhost = format!("localhost:{port}");
    let by_name = [
        ("Host", localhost.as_str()),
        ("Origin", &format!("http://{localhost}")),
    ];
    let r = http_with(addr, "POST", "/api/swap", &by_name, Some(swap));
    assert_eq!(r.status, 202, "{}", r.text());
    let mut ws = connect_with(addr, &mine).expect("same-origin socket");
    read_until(&mut ws, |m| {
        matches!(m, LiveMessage::Rows { .. }).then_some(())
    });
    assert_eq!(http_with(addr, "GET", "/api/runs", &mine, None).status, 200);
    // The server leaves the namespace before the fake graph removes it.
    drop(ws);
    drop(server);
}

#[test]
fn beyond_loopback_the_swap_needs_the_token_printed_at_start() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("runs");
    write_run(&runs, "r1");
    let run_dir = runs.join("live4");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("token");
    let flight = FakeFlight::start(&ns, Duration::from_millis(5), true);
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");
    let server = ServeProcess::start(
        &runs,
        &[
            "--bind",
            "0.0.0.0",
            "--web",
            &tmp.path().join("no-web").to_string_lossy(),
        ],
        &[],
    )
    .expect("serve starts");
    let token = server.printed_token();
    let swap = r#"{"controller":"lmpc"}"#;
    // Reached on 127.0.0.1, the server still knows it listens beyond it.
    let r = wait_for(Duration::from_secs(20), || {
        let r = http(server.addr, "POST", "/api/swap", Some(swap));
        (r.status != 409).then_some(r)
    })
    .expect("an answer");
    assert_eq!(r.status, 401, "{}", r.text());
    let token = token.expect("a token is printed at start");
    assert!(token.len() >= 32, "{token}");
    for wrong in [
        "Bearer wrong".to_string(),
        format!("Bearer {}", &token[..token.len() - 1]),
        format!("Bearer {token}x"),
        format!("Basic {token}"),
        token.clone(),
    ] {
        let h = [("Authorization", wrong.as_str())];
        let r = http_with(server.addr, "POST", "/api/swap", &h, Some(swap));
        assert_eq!(r.status, 401, "{wrong}: {}", r.text());
    }
    let r = http(server.addr, "POST", "/api/swap?token=nope", Some(swap));
    assert_eq!(r.status, 401, "{}", r.text());
    assert!(flight.swaps.lock().unwrap().is_empty());
    // Reads need no token.
    assert_eq!(get(server.addr, "/api/runs").status, 200);

    let bearer = format!("Bearer {token}");
    let r = wait_for(Duration::from_secs(20), || {
        let r = http_with(
            server.addr,
            "POST",
            "/api/swap",
            &[("Authorization", &bearer)],
            Some(swap),
        );
        (r.status != 409).then_some(r)
    })
    .expect("an answer");
    assert_eq!(r.status, 202, "{}", r.text());
    let r = http(
        server.addr,
        "POST",
        &format!("/api/swap?token={token}"),
        Some(swap),
    );
    assert_eq!(r.status, 202, "{}", r.text());
    let got = wait_for(Duration::from_secs(5), || {
        let n = flight.swaps.lock().unwrap().len();
        (n == 2).then_some(n)
    });
    assert_eq!(got, Some(2), "both accepted swaps reached the launcher");
}

#[test]
fn the_server_will_not_listen_beyond_loopback_without_a_token() {
    let tmp = tempfile::tempdir().unwrap();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let result = rt.block_on(async {
        let listener = tokio::net::TcpListener::bind("0.0.0.0:0").await.unwrap();
        let config = quadmpc::serve::Config {
            runs_dir: tmp.path().to_path_buf(),
            web_dir: tmp.path().join("web"),
            token: None,
        };
        quadmpc::serve::serve(listener, config, async {}).await
    });
    let e = result.expect_err("refused");
    assert!(format!("{e:#}").contains("without a token"), "{e:#}");
}

#[test]
fn a_token_from_a_file_or_the_environment_is_required_on_any_bind_and_must_be_strong() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("runs");
    write_run(&runs, "r1");
    let web = tmp.path().join("no-web");
    let web = web.to_string_lossy();
    let swap = r#"{"controller":"nmpc"}"#;
    let file = tmp.path().join("token");
    let token = "a-token-of-24-characters";
    std::fs::write(&file, format!("{token}\n")).unwrap();
    let file_arg = file.to_string_lossy();
    for (args, env) in [
        (vec!["--web", &web, "--token-file", &file_arg], vec![]),
        (vec!["--web", &web], vec![("QUADMPC_SERVE_TOKEN", token)]),
    ] {
        let server = ServeProcess::start(&runs, &args, &env).expect("serve starts");
        assert_eq!(server.printed_token(), None, "a given token is not printed");
        let r = http(server.addr, "POST", "/api/swap", Some(swap));
        assert_eq!(r.status, 401, "{args:?} {env:?}: {}", r.text());
        let bearer = format!("Bearer {token}");
        let h = [("Authorization", bearer.as_str())];
        let r = http_with(server.addr, "POST", "/api/swap", &h, Some(swap));
        assert_eq!(r.status, 409, "past the token, no live run: {}", r.text());
    }
    // Weak or unusable tokens stop the server before it listens.
    for (content, why) in [
        ("", "at least 16"),
        ("short", "at least 16"),
        ("has spaces in the middle of it", "contains ' '"),
        ("0123456789abcdef&admin=1", "contains '&'"),
    ] {
        std::fs::write(&file, content).unwrap();
        let log = ServeProcess::start(
            &runs,
            &["--bind", "0.0.0.0", "--token-file", &file_arg],
            &[],
        )
        .err()
        .unwrap_or_else(|| panic!("'{content}' was accepted"));
        assert!(log.contains(why), "'{content}': {log}");
    }
    let log = ServeProcess::start(&runs, &["--token-file", "/no/such/file"], &[])
        .err()
        .expect("a missing token file is an error");
    assert!(log.contains("cannot read the token file"), "{log}");
}

#[test]
fn a_viewer_killed_without_leaving_frees_its_seat() {
    let (tmp, first) = setup();
    let runs = tmp.path().join("runs");
    let web = tmp.path().join("web");
    let run_dir = runs.join("killed");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("kill");
    let _flight = FakeFlight::start(&ns, Duration::from_millis(5), true);
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");
    let mut doomed = ServeProcess::start(&runs, &[], &[]).expect("serve starts");
    assert_eq!(swap_when_found(doomed.addr).status, 202);
    // With it, as many as may follow.
    let mut servers = vec![first];
    servers.extend((2..MAX_READERS).map(|_| TestServer::start(&runs, &web)));
    for s in &servers {
        assert_eq!(swap_when_found(s.addr).status, 202);
    }
    let extra = TestServer::start(&runs, &web);
    assert_eq!(swap_when_found(extra.addr).status, 503);
    // SIGKILL: its node stays, dead, with its ports.
    doomed.kill();
    let r = wait_for(Duration::from_secs(10), || {
        let r = http(
            extra.addr,
            "POST",
            "/api/swap",
            Some(r#"{"controller":"lmpc"}"#),
        );
        (r.status == 202).then_some(r)
    });
    assert!(
        r.is_some(),
        "the dead viewer's seat went to the waiting one"
    );
    assert_eq!(reader_nodes(&ns), MAX_READERS);
    drop(extra);
    drop(servers);
}

#[test]
fn a_flight_that_has_landed_is_not_joined_again_while_its_record_lingers() {
    let (tmp, server) = setup();
    let run_dir = tmp.path().join("runs").join("landed");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("land");
    let flight = FakeFlight::start(&ns, Duration::from_millis(5), true);
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");
    assert_eq!(swap_when_found(server.addr).status, 202);
    assert_eq!(reader_nodes(&ns), 1);
    // The last tick; live.json stays, as while the launcher winds down.
    flight.land();
    wait_for(Duration::from_secs(5), || {
        (reader_nodes(&ns) == 0).then_some(())
    })
    .expect("the reader left after the last tick");
    for _ in 0..30 {
        assert_eq!(
            reader_nodes(&ns),
            0,
            "the reader joined the landed flight again"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let r = http(
        server.addr,
        "POST",
        "/api/swap",
        Some(r#"{"controller":"nmpc"}"#),
    );
    assert_eq!(r.status, 409, "{}", r.text());
    drop(server);
}
