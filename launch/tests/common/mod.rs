//! What the server tests share: a run tree written from the output schemas, a
//! server on a loopback port, a plain HTTP/1.1 client (raw requests, so tests
//! can send what a well-behaved client would not), and a fake live flight
//! that publishes on the loop's iceoryx2 topics as the graph does.
#![allow(dead_code)]

use quadmpc::serve::{Config, serve};
use quadmpc_services::namespace;
use quadmpc_services::topic::{Inbox, Outbox};
use shared_types::api::{FlightKind, LIVE_FILE, LIVE_SCHEMA, LiveRun};
use shared_types::outputs::{
    AttitudeMetrics, RunMetrics, TelemetryRow, TrackingMetrics, telemetry_file,
};
use shared_types::services::{
    ACTUATOR_COMMAND, ATTITUDE_COMMAND, ESTIMATE, RECORDER_BUFFER, SETPOINT, SWAP_REPLY,
    SWAP_REQUEST, TICK, TRUE_STATE,
};
use shared_types::{
    ActuatorCommand, AttitudeCommand, ControllerKind, Setpoint, Stamp, StateEstimate, SwapReply,
    SwapRequest, SwapVerdict, Tick, TrueState, VehicleState,
};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

pub const TS_S: f64 = 0.02;

/// Test input, not a simulation: the reference is the circle x = 2 sin 0.5t,
/// y = 2 − 2 cos 0.5t at z = 1; the vehicle lags it by `lag_s` on a circle
/// widened with the lag, so that each controller's path shows apart.
pub fn circle_row(tick: u64, controller: &str, lag_s: f64) -> TelemetryRow {
    let t = tick as f64 * TS_S;
    let at = |t: f64, radius: f64| {
        [
            radius * (0.5 * t).sin(),
            2.0 - radius * (0.5 * t).cos(),
            1.0,
        ]
    };
    let r = at(t, 2.0);
    let p = at((t - lag_s).max(0.0), 2.0 + 0.6 * lag_s);
    TelemetryRow {
        tick,
        t_s: t,
        ref_x_m: r[0],
        ref_y_m: r[1],
        ref_z_m: r[2],
        x_m: p[0],
        y_m: p[1],
        z_m: p[2],
        est_x_m: p[0],
        est_y_m: p[1],
        est_z_m: p[2],
        yaw_rad: 0.5 * t,
        u1_n: 10.0,
        controller: controller.to_string(),
        controller_id: 1,
        ..Default::default()
    }
}

/// A finished run `id` under `root`: two circle flights and an attitude step.
pub fn write_run(root: &Path, id: &str) -> PathBuf {
    let dir = root.join(id);
    std::fs::create_dir_all(dir.join("telemetry")).unwrap();
    let mut metrics = RunMetrics::new(
        "server test (analytic paths, not a simulation)",
        "lock-step",
    );
    metrics.started = "2026-01-01T00:00:00Z".into();
    metrics.complete = true;
    let write = |flight: &str, rows: &[TelemetryRow]| {
        let mut w = csv::Writer::from_path(dir.join(telemetry_file(flight))).unwrap();
        for r in rows {
            w.serialize(r).unwrap();
        }
        w.flush().unwrap();
    };
    for (controller, lag_s) in [("lmpc", 0.8), ("nmpc", 0.3)] {
        let flight = format!("tracking/circle/{controller}");
        let rows: Vec<TelemetryRow> = (0..400).map(|k| circle_row(k, controller, lag_s)).collect();
        write(&flight, &rows);
        metrics.tracking.push(TrackingMetrics {
            flight,
            trajectory: "circle".into(),
            controller: controller.into(),
            ticks: rows.len() as u64,
            complete: true,
            ..Default::default()
        });
    }
    let flight = "attitude/step/nmpc".to_string();
    let rows: Vec<TelemetryRow> = (0..200)
        .map(|k| {
            let t = k as f64 * TS_S;
            TelemetryRow {
                tick: k,
                t_s: t,
                cmd_roll_rad: 0.2,
                roll_rad: 0.2 * (1.0 - (-3.0 * t).exp()),
                controller: "nmpc".into(),
                ..Default::default()
            }
        })
        .collect();
    write(&flight, &rows);
    metrics.attitude.push(AttitudeMetrics {
        flight,
        test: "step".into(),
        controller: "nmpc".into(),
        complete: true,
        ..Default::default()
    });
    std::fs::write(
        dir.join("metrics.json"),
        serde_json::to_string_pretty(&metrics).unwrap(),
    )
    .unwrap();
    dir
}

/// A server on 127.0.0.1:<free port>, stopped when dropped.
pub struct TestServer {
    pub addr: SocketAddr,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<anyhow::Result<()>>>,
}

impl TestServer {
    pub fn start(runs_dir: &Path, web_dir: &Path) -> Self {
        let config = Config {
            runs_dir: runs_dir.to_path_buf(),
            web_dir: web_dir.to_path_buf(),
            token: None,
        };
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let (addr_tx, addr_rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()?;
            rt.block_on(async move {
                let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
                addr_tx.send(listener.local_addr()?).unwrap();
                serve(listener, config, async {
                    let _ = stopped.await;
                })
                .await
            })
        });
        let addr = addr_rx
            .recv_timeout(Duration::from_secs(10))
            .expect("the server started");
        Self {
            addr,
            stop: Some(stop),
            thread: Some(thread),
        }
    }

    /// True while the server thread runs.
    pub fn running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(t) = self.thread.take() {
            let result = t.join().expect("server thread did not panic");
            if !std::thread::panicking() {
                result.expect("the server ended without error");
            }
        }
    }
}

pub struct Reply {
    pub status: u16,
    pub headers: String,
    pub body: Vec<u8>,
}

impl Reply {
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// One HTTP/1.1 request exactly as written (`target` is sent verbatim).
pub fn http(addr: SocketAddr, method: &str, target: &str, body: Option<&str>) -> Reply {
    http_with(addr, method, target, &[], body)
}

/// As [`http`], with extra header lines; a `Host` among them replaces the
/// one the client would send.
pub fn http_with(
    addr: SocketAddr,
    method: &str,
    target: &str,
    headers: &[(&str, &str)],
    body: Option<&str>,
) -> Reply {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let body = body.unwrap_or("");
    let mut head = format!("{method} {target} HTTP/1.1\r\n");
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        head.push_str(&format!("Host: {addr}\r\n"));
    }
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    write!(
        s,
        "{head}Connection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    // Read the head, then Content-Length bytes (some servers keep the connection open).
    let mut raw = Vec::new();
    let mut chunk = [0u8; 65536];
    let split = loop {
        if let Some(i) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            break i;
        }
        let n = s.read(&mut chunk).unwrap();
        assert!(
            n > 0,
            "the connection closed before a complete HTTP head: {:?}",
            String::from_utf8_lossy(&raw)
        );
        raw.extend_from_slice(&chunk[..n]);
    };
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .expect("a status line");
    let length = head.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim()
            .eq_ignore_ascii_case("content-length")
            .then(|| v.trim().parse::<usize>().ok())
            .flatten()
    });
    let mut body = raw[split + 4..].to_vec();
    match length {
        Some(n) => {
            while body.len() < n {
                let got = s.read(&mut chunk).unwrap();
                assert!(
                    got > 0,
                    "the connection closed {} bytes into a {n}-byte body",
                    body.len()
                );
                body.extend_from_slice(&chunk[..got]);
            }
            body.truncate(n);
        }
        None => {
            s.read_to_end(&mut body).unwrap();
        }
    }
    Reply {
        status,
        headers: head,
        body,
    }
}

pub fn get(addr: SocketAddr, target: &str) -> Reply {
    http(addr, "GET", target, None)
}

static NAMESPACES: AtomicU64 = AtomicU64::new(0);

/// A namespace no other test (or test process) uses.
pub fn fresh_namespace(tag: &str) -> String {
    format!(
        "t{tag}-{}-{}",
        std::process::id(),
        NAMESPACES.fetch_add(1, Ordering::Relaxed)
    )
}

pub fn write_live_record(run_dir: &Path, namespace: &str, flight: &str) {
    let record = LiveRun {
        schema: LIVE_SCHEMA.into(),
        scenario: "fake live flight".into(),
        mode: "lock-step".into(),
        started: "2026-01-01T00:00:00Z".into(),
        launcher_pid: std::process::id(),
        flight: flight.into(),
        kind: FlightKind::Tracking,
        namespace: namespace.into(),
        ts_s: TS_S,
    };
    let tmp = run_dir.join("live.json.tmp");
    std::fs::write(&tmp, serde_json::to_string(&record).unwrap()).unwrap();
    std::fs::rename(tmp, run_dir.join(LIVE_FILE)).unwrap();
}

/// Stands in for the process graph of one flight: publishes every topic the
/// recorder reads, one tick every `period`, with NMPC (instance 1) flying;
/// optionally listens for swap requests as the launcher would.
pub struct FakeFlight {
    pub namespace: String,
    stop: Arc<AtomicBool>,
    /// Set: the next tick is the flight's last, and nothing follows it.
    landed: Arc<AtomicBool>,
    pub ticks_sent: Arc<AtomicU64>,
    pub swaps: Arc<std::sync::Mutex<Vec<SwapRequest>>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl FakeFlight {
    pub fn start(namespace: &str, period: Duration, listen_for_swaps: bool) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let landed = Arc::new(AtomicBool::new(false));
        let ticks_sent = Arc::new(AtomicU64::new(0));
        let swaps = Arc::new(std::sync::Mutex::new(Vec::new()));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = {
            let (ns, stop, landed, ticks_sent, swaps) = (
                namespace.to_string(),
                stop.clone(),
                landed.clone(),
                ticks_sent.clone(),
                swaps.clone(),
            );
            std::thread::spawn(move || {
                let node = namespace::node(&ns, "fake-graph").unwrap();
                let tick_out: Outbox<Tick> = Outbox::open(&node, &TICK).unwrap();
                let truth_out: Outbox<TrueState> = Outbox::open(&node, &TRUE_STATE).unwrap();
                let sp_out: Outbox<Setpoint> = Outbox::open(&node, &SETPOINT).unwrap();
                let cmd_out: Outbox<AttitudeCommand> =
                    Outbox::open(&node, &ATTITUDE_COMMAND).unwrap();
                let est_out: Outbox<StateEstimate> = Outbox::open(&node, &ESTIMATE).unwrap();
                let act_out: Outbox<ActuatorCommand> =
                    Outbox::open(&node, &ACTUATOR_COMMAND).unwrap();
                let swap_in: Option<(Inbox<SwapRequest>, Outbox<SwapReply>)> = listen_for_swaps
                    .then(|| {
                        (
                            Inbox::open(&node, &SWAP_REQUEST, RECORDER_BUFFER).unwrap(),
                            Outbox::open(&node, &SWAP_REPLY).unwrap(),
                        )
                    });
                ready_tx.send(()).unwrap();
                let mut k = 0;
                let mut over = false;
                while !stop.load(Ordering::Relaxed) {
                    if over {
                        std::thread::sleep(period);
                        continue;
                    }
                    over = landed.load(Ordering::Relaxed);
                    let row = circle_row(k, "nmpc", 0.3);
                    let stamp = Stamp::new(k, row.t_s);
                    sp_out
                        .send(Setpoint {
                            stamp,
                            position: [row.ref_x_m, row.ref_y_m, row.ref_z_m],
                            ..Default::default()
                        })
                        .unwrap();
                    cmd_out
                        .send(AttitudeCommand {
                            stamp,
                            thrust: 10.0,
                            ..Default::default()
                        })
                        .unwrap();
                    est_out
                        .send(StateEstimate {
                            stamp,
                            position: [row.x_m, row.y_m, row.z_m],
                            ..Default::default()
                        })
                        .unwrap();
                    act_out
                        .send(ActuatorCommand {
                            stamp,
                            controller_id: 1,
                            controller_kind: ControllerKind::Nmpc as u32,
                            u: [10.0, 0.0, 0.0, 0.0],
                            status: 0,
                            iterations: 2,
                        })
                        .unwrap();
                    let state = VehicleState {
                        position: [row.x_m, row.y_m, row.z_m],
                        attitude: [0.0, 0.0, row.yaw_rad],
                        ..Default::default()
                    };
                    truth_out
                        .send(TrueState {
                            stamp,
                            state,
                            applied: [10.0, 0.0, 0.0, 0.0],
                            active_controller: 1,
                            fallback: 0,
                            missed_ticks: 0,
                            ..Default::default()
                        })
                        .unwrap();
                    tick_out
                        .send(Tick {
                            stamp,
                            last: over as u32,
                            _reserved: 0,
                        })
                        .unwrap();
                    ticks_sent.store(k + 1, Ordering::Relaxed);
                    if let Some((inbox, replies)) = &swap_in {
                        while let Some(r) = inbox.receive().unwrap() {
                            swaps.lock().unwrap().push(r);
                            // As the launcher answers: NMPC flies here.
                            let verdict = if r.controller_kind == ControllerKind::Nmpc as u32 {
                                SwapVerdict::AlreadyFlying
                            } else {
                                SwapVerdict::Accepted
                            };
                            replies
                                .send(SwapReply {
                                    seq: r.seq,
                                    requester: r.requester,
                                    verdict: verdict as u32,
                                })
                                .unwrap();
                        }
                    }
                    k += 1;
                    std::thread::sleep(period);
                }
            })
        };
        ready_rx
            .recv_timeout(Duration::from_secs(10))
            .expect("the fake graph started");
        Self {
            namespace: namespace.to_string(),
            stop,
            landed,
            ticks_sent,
            swaps,
            thread: Some(thread),
        }
    }
}

impl FakeFlight {
    /// Sends the last tick; the graph stays (as the launcher's does while
    /// it winds the flight down) but sends nothing more.
    pub fn land(&self) {
        self.landed.store(true, Ordering::Relaxed);
    }
}

/// Nodes of `quadmpc serve` readers in the namespace (alive or dead).
pub fn reader_nodes(ns: &str) -> usize {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::{CallbackProgression, Node, NodeState};
    let mut n = 0;
    let config = namespace::config(ns).unwrap();
    Node::<quadmpc_services::topic::Ipc>::list(&config, |state| {
        let details = match &state {
            NodeState::Alive(v) => v.details().clone(),
            NodeState::Dead(v) => v.details().clone(),
            _ => None,
        };
        if details.is_some_and(|d| d.name().as_str() == "dashboard-server") {
            n += 1;
        }
        CallbackProgression::Continue
    })
    .unwrap();
    n
}

impl Drop for FakeFlight {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = namespace::remove(&self.namespace);
    }
}

/// Waits up to `timeout` for `f` to give `Some`.
pub fn wait_for<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let end = std::time::Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if std::time::Instant::now() > end {
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `quadmpc serve` as its own process (the command line, as a user runs
/// it), on a free port; SIGTERM when dropped.
pub struct ServeProcess {
    child: std::process::Child,
    /// Where to connect: the port it printed, on 127.0.0.1.
    pub addr: SocketAddr,
    /// What it printed on stderr so far.
    pub log: Arc<std::sync::Mutex<Vec<String>>>,
}

impl ServeProcess {
    /// Starts `quadmpc serve DIR --port 0 ARGS...`; its log as the error if
    /// it exited before printing its address.
    pub fn start(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Result<Self, String> {
        use std::io::BufRead;
        let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_quadmpc"));
        command
            .arg("serve")
            .arg(dir)
            .args(["--port", "0"])
            .args(args)
            .env_remove("QUADMPC_SERVE_TOKEN")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped());
        for (k, v) in env {
            command.env(k, v);
        }
        let mut child = command.spawn().expect("quadmpc serve starts");
        let stderr = child.stderr.take().unwrap();
        let log = Arc::new(std::sync::Mutex::new(Vec::new()));
        let (port_tx, port_rx) = std::sync::mpsc::channel();
        {
            let log = log.clone();
            std::thread::spawn(move || {
                for line in std::io::BufReader::new(stderr)
                    .lines()
                    .map_while(Result::ok)
                {
                    // "serve: runs under DIR on http://ADDR:PORT/"
                    if let Some(port) = line
                        .split_once(" on http://")
                        .and_then(|(_, a)| a.trim_end_matches('/').rsplit(':').next())
                        .and_then(|p| p.parse::<u16>().ok())
                    {
                        let _ = port_tx.send(port);
                    }
                    log.lock().unwrap().push(line);
                }
            });
        }
        match port_rx.recv_timeout(Duration::from_secs(30)) {
            Ok(port) => Ok(Self {
                child,
                addr: SocketAddr::from(([127, 0, 0, 1], port)),
                log,
            }),
            Err(_) => {
                let _ = child.kill();
                let _ = child.wait();
                Err(log.lock().unwrap().join("\n"))
            }
        }
    }

    /// SIGKILL: it leaves its iceoryx2 node behind, dead.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// The token it printed (`...?token=TOKEN`), if it printed one.
    pub fn printed_token(&self) -> Option<String> {
        self.log.lock().unwrap().iter().find_map(|l| {
            let (_, t) = l.split_once("?token=")?;
            Some(t.split_whitespace().next()?.to_string())
        })
    }
}

impl Drop for ServeProcess {
    fn drop(&mut self) {
        // SIGTERM: the server leaves any namespace it joined.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let end = std::time::Instant::now() + Duration::from_secs(10);
        while std::time::Instant::now() < end {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The ports the rest of a flight's graph holds beside [`FakeFlight`]'s
/// publishers, in nodes named like its processes: every subscriber of the
/// five services, the MPC with its shadow and a replacement (the most any
/// topic sees at once), each service's status and control ports, and the
/// launcher's recorder and supervision ports. Opening them after the
/// readers attached shows that the readers left the loop's ports free.
pub struct LoopPorts {
    ports: Vec<Box<dyn std::any::Any>>,
    nodes: Vec<iceoryx2::prelude::Node<quadmpc_services::topic::Ipc>>,
}

impl LoopPorts {
    pub fn open(ns: &str) -> anyhow::Result<Self> {
        use quadmpc_services::topic::Subscription;
        use shared_types::services::{
            CONTROL, HANDOVER, LOOP_BUFFER, MAX_MPC_INSTANCES, MAX_RESTARTS_AT_ONCE, SENSOR, STATUS,
        };
        use shared_types::{ControlMessage, Handover, SensorReading, ServiceStatus};
        let mut ports: Vec<Box<dyn std::any::Any>> = Vec::new();
        let mut nodes = Vec::new();
        let mut service = |name: &str| -> anyhow::Result<_> {
            let node = namespace::node(ns, name)?;
            ports.push(Box::new(Outbox::<ServiceStatus>::open(&node, &STATUS)?));
            ports.push(Box::new(Inbox::<ControlMessage>::open(
                &node,
                &CONTROL,
                LOOP_BUFFER,
            )?));
            Ok(node)
        };
        let trajectory = service("trajectory")?;
        let pid = service("position-pid")?;
        let estimator = service("estimator")?;
        let plant = service("plant")?;
        let mpcs: Vec<_> = (0..MAX_MPC_INSTANCES + MAX_RESTARTS_AT_ONCE)
            .map(|i| service(&format!("attitude-mpc-{i}")))
            .collect::<anyhow::Result<_>>()?;
        ports.push(Box::new(Inbox::<Tick>::open(
            &trajectory,
            &TICK,
            LOOP_BUFFER,
        )?));
        ports.push(Box::new(Inbox::<Setpoint>::open(
            &pid,
            &SETPOINT,
            LOOP_BUFFER,
        )?));
        ports.push(Box::new(Inbox::<StateEstimate>::open(
            &pid,
            &ESTIMATE,
            LOOP_BUFFER,
        )?));
        ports.push(Box::new(Inbox::<SensorReading>::open(
            &estimator,
            &SENSOR,
            LOOP_BUFFER,
        )?));
        ports.push(Box::new(Outbox::<SensorReading>::open(&plant, &SENSOR)?));
        ports.push(Box::new(Inbox::<ActuatorCommand>::open(
            &plant,
            &ACTUATOR_COMMAND,
            LOOP_BUFFER,
        )?));
        ports.push(Box::new(Inbox::<AttitudeCommand>::open(
            &plant,
            &ATTITUDE_COMMAND,
            LOOP_BUFFER,
        )?));
        ports.push(Box::new(Inbox::<Handover>::open(
            &plant,
            &HANDOVER,
            LOOP_BUFFER,
        )?));
        for (i, mpc) in mpcs.iter().enumerate() {
            ports.push(Box::new(Inbox::<AttitudeCommand>::open(
                mpc,
                &ATTITUDE_COMMAND,
                LOOP_BUFFER,
            )?));
            ports.push(Box::new(Inbox::<StateEstimate>::open(
                mpc,
                &ESTIMATE,
                LOOP_BUFFER,
            )?));
            // The fake flight publishes as the first MPC.
            if i > 0 {
                ports.push(Box::new(Outbox::<ActuatorCommand>::open(
                    mpc,
                    &ACTUATOR_COMMAND,
                )?));
            }
        }
        let launcher = namespace::node(ns, "launcher")?;
        ports.push(Box::new(Subscription::<TrueState>::open(
            &launcher,
            &TRUE_STATE,
            RECORDER_BUFFER,
        )?));
        ports.push(Box::new(Subscription::<Setpoint>::open(
            &launcher,
            &SETPOINT,
            RECORDER_BUFFER,
        )?));
        ports.push(Box::new(Subscription::<AttitudeCommand>::open(
            &launcher,
            &ATTITUDE_COMMAND,
            RECORDER_BUFFER,
        )?));
        ports.push(Box::new(Subscription::<StateEstimate>::open(
            &launcher,
            &ESTIMATE,
            RECORDER_BUFFER,
        )?));
        ports.push(Box::new(Subscription::<ActuatorCommand>::open(
            &launcher,
            &ACTUATOR_COMMAND,
            RECORDER_BUFFER,
        )?));
        ports.push(Box::new(Inbox::<ServiceStatus>::open(
            &launcher,
            &STATUS,
            RECORDER_BUFFER,
        )?));
        ports.push(Box::new(Outbox::<ControlMessage>::open(
            &launcher, &CONTROL,
        )?));
        ports.push(Box::new(Outbox::<Handover>::open(&launcher, &HANDOVER)?));
        nodes.extend([trajectory, pid, estimator, plant, launcher]);
        nodes.extend(mpcs);
        Ok(Self { ports, nodes })
    }
}

impl Drop for LoopPorts {
    fn drop(&mut self) {
        // Ports before their nodes.
        self.ports.clear();
        self.nodes.clear();
    }
}
