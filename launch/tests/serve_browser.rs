//! The browser dashboard in headless Chromium, driven through chromedriver
//! (WebDriver over plain HTTP): the page served by `quadmpc serve` loads the
//! wasm build, draws a finished run and a sweep (asserted on the page's
//! status element and on the controllers' colours in a screenshot), offers
//! the run's telemetry CSVs, puts a cursor with read-outs on the time plots,
//! draws another run over them, leaves out plots, and follows a live flight.
//!
//! Needs the wasm build (`scripts/build-web.sh`) and `apt-get install -y
//! chromium chromium-driver`; without them the test says why and passes,
//! unless `QUADMPC_REQUIRE_BROWSER=1` (CI sets it) makes that a failure.

mod common;

use base64::Engine;
use common::*;
use quadmpc_dashboard::model::quantities::Series;
use quadmpc_dashboard::view::controller_color;
use serde_json::{Value, json};
use shared_types::outputs::TelemetryRow;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
/// SwiftShader on a shared 2-core machine: compiling the wasm and the first frames take a while.
const PAGE_TIMEOUT: Duration = Duration::from_secs(240);

/// Why the browser test cannot run here, if it cannot.
fn missing() -> Option<String> {
    let web = quadmpc::serve::Config::default_web_dir();
    if !web.join("quadmpc_dashboard_bg.wasm").is_file() || !web.join("index.html").is_file() {
        return Some(format!(
            "the wasm build is missing in {} (run scripts/build-web.sh)",
            web.display()
        ));
    }
    for tool in [CHROMIUM, CHROMEDRIVER] {
        if !std::path::Path::new(tool).exists() {
            return Some(format!(
                "{tool} is missing (apt-get install -y chromium chromium-driver)"
            ));
        }
    }
    None
}

#[derive(Debug)]
struct Status {
    state: String,
    text: String,
    live_rows: u64,
    follow: bool,
    /// Time of the last tick shown, s.
    time: f64,
    /// URLs (relative to the page) of the telemetry CSVs offered for download.
    csv: Vec<String>,
    /// Time of the time plots' cursor, s (NaN without one).
    cursor: f64,
    /// What the time plots read at the cursor: `[{plot, flight, t_s, value}]`.
    readout: Vec<Value>,
    /// The run drawn over the time plots, and its flights drawn.
    overlay: String,
    overlaid: Vec<String>,
    /// Titles of the time plots left out, `;`-separated.
    hidden: String,
}

struct Driver {
    child: Child,
    addr: SocketAddr,
    session: String,
}

impl Driver {
    fn start() -> Self {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let child = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts");
        let addr: SocketAddr = ([127, 0, 0, 1], port).into();
        let mut driver = Self {
            child,
            addr,
            session: String::new(),
        };
        wait_for(Duration::from_secs(30), || {
            std::net::TcpStream::connect(addr).ok()?;
            (call(addr, "GET", "/status", None)["value"]["ready"] == json!(true)).then_some(())
        })
        .expect("chromedriver became ready");
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": CHROMIUM,
                "args": ["--headless", "--no-sandbox", "--window-size=1280,800", "--disable-dev-shm-usage"],
            },
        }}});
        let reply = call(addr, "POST", "/session", Some(caps));
        driver.session = reply["value"]["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session: {reply}"))
            .to_string();
        driver
    }

    fn command(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let reply = call(
            self.addr,
            method,
            &format!("/session/{}{path}", self.session),
            body,
        );
        if reply["value"].get("error").is_some() {
            panic!("WebDriver {method} {path}: {reply}");
        }
        reply["value"].clone()
    }

    /// A left-button drag from `from` to `to` (CSS pixels of the window).
    fn drag(&self, from: [i64; 2], to: [i64; 2]) {
        let actions = json!({"actions": [{
            "type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"},
            "actions": [
                {"type": "pointerMove", "x": from[0], "y": from[1], "duration": 0},
                {"type": "pointerDown", "button": 0},
                {"type": "pointerMove", "x": (from[0] + to[0]) / 2, "y": (from[1] + to[1]) / 2, "duration": 150},
                {"type": "pointerMove", "x": to[0], "y": to[1], "duration": 150},
                {"type": "pointerUp", "button": 0},
            ],
        }]});
        self.command("POST", "/actions", Some(actions));
        self.command("DELETE", "/actions", None);
    }

    /// A left click at `at` (CSS pixels of the window).
    fn click(&self, at: [i64; 2]) {
        let actions = json!({"actions": [{
            "type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"},
            "actions": [
                {"type": "pointerMove", "x": at[0], "y": at[1], "duration": 0},
                {"type": "pointerDown", "button": 0},
                {"type": "pause", "duration": 50},
                {"type": "pointerUp", "button": 0},
            ],
        }]});
        self.command("POST", "/actions", Some(actions));
        self.command("DELETE", "/actions", None);
    }

    fn open(&self, url: &str) {
        self.command("POST", "/url", Some(json!({ "url": url })));
    }

    /// What the page's `#status` element says.
    fn status(&self) -> Status {
        let v = self.command(
            "POST",
            "/execute/sync",
            Some(json!({"script": "const s = document.getElementById('status'); return [s.dataset.state || '', s.textContent, s.dataset.liveRows || '0', s.dataset.follow || '', s.dataset.time || '', s.dataset.csv || '', s.dataset.cursor || '', s.dataset.readout || '[]', s.dataset.overlay || '', s.dataset.overlaid || '', s.dataset.hidden || ''];", "args": []})),
        );
        let text = |i: usize| v[i].as_str().unwrap_or_default().to_string();
        Status {
            state: text(0),
            text: text(1),
            live_rows: text(2).parse().unwrap_or(0),
            follow: text(3) == "true",
            time: text(4).parse().unwrap_or(f64::NAN),
            csv: text(5).split_whitespace().map(String::from).collect(),
            cursor: text(6).parse().unwrap_or(f64::NAN),
            readout: serde_json::from_str(&text(7)).unwrap_or_default(),
            overlay: text(8),
            overlaid: text(9).split_whitespace().map(String::from).collect(),
            hidden: text(10),
        }
    }

    /// Waits until the status satisfies `ok`; fails with what the page said.
    fn wait(&self, what: &str, ok: impl Fn(&Status) -> bool) -> Status {
        let start = Instant::now();
        loop {
            let s = self.status();
            assert_ne!(
                s.state, "error",
                "the page reports an error while {what}: {}",
                s.text
            );
            if ok(&s) {
                eprintln!(
                    "{what}: after {:.1} s ({})",
                    start.elapsed().as_secs_f64(),
                    s.text
                );
                return s;
            }
            assert!(start.elapsed() < PAGE_TIMEOUT, "timed out {what}: {s:?}");
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// The window as PNG; also written to `$QUADMPC_BROWSER_SHOTS/<name>.png` if that is set.
    fn screenshot(&self, name: &str) -> png::Reader<std::io::Cursor<Vec<u8>>> {
        let b64 = self.command("GET", "/screenshot", None);
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(b64.as_str().unwrap())
            .unwrap();
        if let Some(dir) = std::env::var_os("QUADMPC_BROWSER_SHOTS") {
            let path = PathBuf::from(dir).join(format!("{name}.png"));
            std::fs::write(&path, &bytes).unwrap();
            eprintln!("screenshot: {}", path.display());
        }
        png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap()
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let _ = call(
                self.addr,
                "DELETE",
                &format!("/session/{}", self.session),
                None,
            );
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A run as [`write_run`] writes it but flown 1 m further along x, so that
/// its lines show apart from the other's.
fn write_shifted_run(root: &std::path::Path, id: &str) {
    let dir = write_run(root, id);
    for entry in std::fs::read_dir(dir.join("telemetry")).unwrap() {
        let path = entry.unwrap().path();
        let rows: Vec<TelemetryRow> = csv::Reader::from_path(&path)
            .unwrap()
            .deserialize()
            .collect::<Result<_, _>>()
            .unwrap();
        let mut w = csv::Writer::from_path(&path).unwrap();
        for mut r in rows {
            r.x_m += 1.0;
            w.serialize(r).unwrap();
        }
        w.flush().unwrap();
    }
}

/// What the time plots read at the cursor (x, y and yaw of each flight of
/// the page) is the telemetry CSV's last tick at or before the cursor.
fn assert_read_at_cursor(addr: SocketAddr, s: &Status) {
    let series: [(&str, Series); 3] = [
        ("x [m]", |r| r.x_m),
        ("y [m]", |r| r.y_m),
        ("yaw ψ [rad]", |r| r.yaw_rad),
    ];
    assert!(!s.csv.is_empty(), "{s:?}");
    for url in &s.csv {
        let rows = telemetry(addr, url);
        let row = rows.iter().rev().find(|r| r.t_s <= s.cursor).unwrap();
        let flight = format!("tracking/circle/{}", url.rsplit('_').next().unwrap());
        for (plot, value) in series {
            let read = s
                .readout
                .iter()
                .find(|r| r["plot"] == plot && r["flight"] == flight.as_str())
                .unwrap_or_else(|| panic!("no read-out of {plot} of {flight}: {s:?}"));
            assert_eq!(read["t_s"].as_f64(), Some(row.t_s), "{plot} of {flight}");
            assert_eq!(
                read["value"].as_f64(),
                Some(value(row)),
                "{plot} of {flight}"
            );
        }
    }
}

/// The rows of the telemetry CSV at `url` (relative to the page).
fn telemetry(addr: SocketAddr, url: &str) -> Vec<TelemetryRow> {
    let reply = get(addr, &format!("/{url}"));
    let text = reply.text();
    assert_eq!(reply.status, 200, "{url}: {text}");
    assert!(
        text.starts_with("tick,t_s,"),
        "{url} is not a telemetry CSV: {}",
        &text[..text.len().min(80)]
    );
    csv::Reader::from_reader(text.as_bytes())
        .deserialize()
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("{url}: {e}"))
}

fn call(addr: SocketAddr, method: &str, path: &str, body: Option<Value>) -> Value {
    let body = body.map(|b| b.to_string());
    let reply = http(addr, method, path, body.as_deref());
    serde_json::from_slice(&reply.body)
        .unwrap_or_else(|e| panic!("WebDriver {method} {path}: {e}: {}", reply.text()))
}

struct Shot {
    width: usize,
    height: usize,
    channels: usize,
    pixels: Vec<u8>,
}

impl Shot {
    fn take(driver: &Driver, name: &str) -> Self {
        let mut reader = driver.screenshot(name);
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        pixels.truncate(info.buffer_size());
        Self {
            width: info.width as usize,
            height: info.height as usize,
            channels: info.color_type.samples(),
            pixels,
        }
    }

    /// Pixels of the part `x`, `y` (fractions of the size) that differ from `other`.
    fn differing(&self, other: &Shot, x: [f64; 2], y: [f64; 2]) -> usize {
        self.region(x, y)
            .filter(|&i| self.pixels[i..i + 3] != other.pixels[i..i + 3])
            .count()
    }

    /// Byte offsets of the pixels of the part `x`, `y`.
    fn region(&self, x: [f64; 2], y: [f64; 2]) -> impl Iterator<Item = usize> + '_ {
        let (x0, x1) = (
            (x[0] * self.width as f64) as usize,
            (x[1] * self.width as f64) as usize,
        );
        let (y0, y1) = (
            (y[0] * self.height as f64) as usize,
            (y[1] * self.height as f64) as usize,
        );
        (y0..y1)
            .flat_map(move |row| (x0..x1).map(move |col| (row * self.width + col) * self.channels))
    }

    /// Pixels within a small distance of `color` in the part `x`, `y` (fractions of the size).
    fn count(&self, color: [u8; 3], x: [f64; 2], y: [f64; 2]) -> usize {
        self.region(x, y)
            .filter(|&i| {
                (0..3).all(|c| (i32::from(self.pixels[i + c]) - i32::from(color[c])).abs() <= 12)
            })
            .count()
    }
}

fn rgb(controller: &str) -> [u8; 3] {
    let c = controller_color(controller).to_array();
    [c[0], c[1], c[2]]
}

/// Where the overview page puts its 3D view: the left third, below the title.
const SCENE_X: [f64; 2] = [0.0, 0.33];
const SCENE_Y: [f64; 2] = [0.15, 0.75];
const ALL: [f64; 2] = [0.0, 1.0];
/// Where it puts its time plots.
const PLOTS_X: [f64; 2] = [0.23, 1.0];
const PLOTS_Y: [f64; 2] = [0.12, 0.55];

/// A controller's colour drawn at 55 % opacity on white (an overlay's lines).
fn lighter(c: [u8; 3]) -> [u8; 3] {
    c.map(|v| (0.55 * f64::from(v) + 0.45 * 255.0).round() as u8)
}

#[test]
fn the_page_draws_a_finished_run_and_follows_a_live_one() {
    if let Some(why) = missing() {
        if std::env::var_os("QUADMPC_REQUIRE_BROWSER").is_some_and(|v| v == "1") {
            panic!("QUADMPC_REQUIRE_BROWSER=1 but {why}");
        }
        eprintln!("skipped: {why}");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let runs: PathBuf = tmp.path().join("runs");
    write_run(&runs, "r1");
    write_shifted_run(&runs, "r2");
    let server = TestServer::start(&runs, &quadmpc::serve::Config::default_web_dir());
    let driver = Driver::start();

    // A finished run: the overview page of the circle, 3D view and plots.
    driver.open(&format!("http://{}/?run=r1", server.addr));
    let drawn = driver.wait("drawing run r1", |s| s.state == "drawn");
    // The overview page offers each of its flights' CSVs, and they are the CSVs.
    assert_eq!(
        drawn.csv,
        [
            "api/runs/r1/telemetry/tracking_circle_lmpc",
            "api/runs/r1/telemetry/tracking_circle_nmpc"
        ],
        "{drawn:?}"
    );
    for url in &drawn.csv {
        assert_eq!(telemetry(server.addr, url).len(), 400, "{url}");
    }
    assert!(
        drawn.cursor.is_nan() && drawn.readout.is_empty(),
        "{drawn:?}"
    );
    std::thread::sleep(Duration::from_millis(500));
    let shot = Shot::take(&driver, "finished-run");
    assert!(
        shot.width >= 1000 && shot.height >= 600,
        "{}x{}",
        shot.width,
        shot.height
    );
    for controller in ["lmpc", "nmpc"] {
        let n = shot.count(rgb(controller), ALL, ALL);
        assert!(
            n > 300,
            "only {n} pixels of {controller}'s colour: its path and plots were not drawn"
        );
    }
    let in_scene = shot.count(rgb("nmpc"), SCENE_X, SCENE_Y);
    assert!(
        in_scene > 100,
        "only {in_scene} pixels of the NMPC path in the 3D view"
    );
    let white = shot.count([255, 255, 255], ALL, ALL);
    let total = shot.width * shot.height;
    assert!(
        white < total * 97 / 100,
        "the page is almost blank ({white} of {total} pixels white)"
    );

    // Dragging in the 3D view turns its camera; the time plots stay as they are.
    let (w, h) = (shot.width as f64, shot.height as f64);
    let at = |fx: f64, fy: f64| [(fx * w) as i64, (fy * h) as i64];
    driver.drag(at(0.12, 0.45), at(0.24, 0.40));
    driver.wait("redrawing the turned 3D view", |s| s.state == "drawn");
    std::thread::sleep(Duration::from_millis(500));
    let turned = Shot::take(&driver, "finished-run-turned");
    let scene_px = ((SCENE_X[1] - SCENE_X[0]) * w * (SCENE_Y[1] - SCENE_Y[0]) * h) as usize;
    let changed = turned.differing(&shot, SCENE_X, SCENE_Y);
    assert!(
        changed > scene_px / 50,
        "the drag changed only {changed} of {scene_px} pixels of the 3D view"
    );
    let plots = turned.differing(&shot, [0.40, 1.0], [0.15, 0.60]);
    assert!(
        plots < 50,
        "the drag changed {plots} pixels of the time plots"
    );

    // `t=` puts the cursor at a time: a shorter path in the 3D view.
    driver.open(&format!("http://{}/?run=r1&t=2.5", server.addr));
    driver.wait("drawing run r1 at 2.5 s", |s| s.state == "drawn");
    std::thread::sleep(Duration::from_millis(500));
    let at_cut = driver.status();
    assert!(
        (2.4..=2.5).contains(&at_cut.time),
        "the page shows up to {} s, not 2.5 s",
        at_cut.time
    );
    // There the time plots have a cursor, and what they read at it is the
    // telemetry CSV's last tick at or before 2.5 s.
    assert_eq!(at_cut.cursor, 2.5, "{at_cut:?}");
    assert_eq!(
        at_cut.readout.len(),
        12 * 2,
        "12 plots of 2 flights: {at_cut:?}"
    );
    assert_read_at_cursor(server.addr, &at_cut);
    let cut = Shot::take(&driver, "finished-run-at-2.5s");
    let changed = cut.differing(&shot, SCENE_X, SCENE_Y);
    assert!(
        changed > scene_px / 50,
        "the cut changed only {changed} of {scene_px} pixels of the 3D view"
    );

    // A click in the y plot, about 5 s in, moves the cursor there.
    driver.click(at(0.55, 0.21));
    let clicked = driver.wait("moving the cursor to the click", |s| {
        s.state == "drawn" && s.cursor != 2.5 && !s.readout.is_empty()
    });
    assert!(
        (3.0..7.0).contains(&clicked.cursor),
        "the click put the cursor at {} s",
        clicked.cursor
    );
    assert_read_at_cursor(server.addr, &clicked);

    // Plots left out are not drawn: nothing is read off them at the cursor.
    driver.open(&format!(
        "http://{}/?run=r1&t=2.5&hide=x%20%5Bm%5D;yaw%20%CF%88%20%5Brad%5D",
        server.addr
    ));
    let fewer = driver.wait("drawing run r1 without two plots", |s| {
        s.state == "drawn" && !s.readout.is_empty()
    });
    assert_eq!(fewer.hidden, "x [m];yaw ψ [rad]", "{fewer:?}");
    assert_eq!(
        fewer.readout.len(),
        10 * 2,
        "10 plots of 2 flights: {fewer:?}"
    );
    let plots: Vec<&str> = fewer
        .readout
        .iter()
        .filter_map(|r| r["plot"].as_str())
        .collect();
    assert!(plots.contains(&"y [m]"), "{plots:?}");
    assert!(
        !plots.contains(&"x [m]") && !plots.contains(&"yaw ψ [rad]"),
        "{plots:?}"
    );

    // Run r2 over r1's time plots: its flights of the same names, dotted in
    // the lighter colours of their controllers.
    driver.open(&format!("http://{}/?run=r1&overlay=r2", server.addr));
    let over = driver.wait("drawing run r2 over r1", |s| {
        s.state == "drawn" && !s.overlaid.is_empty()
    });
    assert_eq!(over.overlay, "r2", "{over:?}");
    assert_eq!(
        over.overlaid,
        ["tracking/circle/lmpc", "tracking/circle/nmpc"],
        "{over:?}"
    );
    std::thread::sleep(Duration::from_millis(500));
    let overlaid = Shot::take(&driver, "finished-run-overlay-r2");
    for controller in ["lmpc", "nmpc"] {
        let light = lighter(rgb(controller));
        let (with, without) = (
            overlaid.count(light, PLOTS_X, PLOTS_Y),
            shot.count(light, PLOTS_X, PLOTS_Y),
        );
        eprintln!("{controller}'s overlay colour: {with} pixels, {without} without the overlay");
        assert!(
            with > without + 100,
            "{with} pixels of {controller}'s overlay colour, {without} without the overlay"
        );
    }

    // A sweep: its page, each controller's box plot, CDF and failure map.
    let sweep_dir = runs.join("sweep-a");
    std::fs::create_dir_all(&sweep_dir).unwrap();
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../dashboard/tests/fixtures/sweep"
    );
    for f in ["summary.json", "rows.csv"] {
        std::fs::copy(std::path::Path::new(fixture).join(f), sweep_dir.join(f)).unwrap();
    }
    driver.open(&format!("http://{}/?sweep=sweep-a", server.addr));
    driver.wait("drawing sweep sweep-a", |s| {
        s.state == "drawn" && s.text.contains("sweep sweep-a")
    });
    std::thread::sleep(Duration::from_millis(500));
    let shot = Shot::take(&driver, "sweep");
    // NMPC's thin box, CDF steps and dots come to about 275 pixels.
    for controller in ["lmpc", "nmpc"] {
        let n = shot.count(rgb(controller), ALL, ALL);
        assert!(
            n > 200,
            "only {n} pixels of {controller}'s colour on the sweep page"
        );
    }

    // A live flight: the page picks it up, follows it and draws its path as it grows.
    let run_dir = runs.join("live1");
    std::fs::create_dir_all(&run_dir).unwrap();
    let ns = fresh_namespace("web");
    let _flight = FakeFlight::start(&ns, Duration::from_millis(10), false);
    write_live_record(&run_dir, &ns, "tracking/circle/nmpc");
    driver.open(&format!("http://{}/?live", server.addr));
    let s = driver.wait("following the live run", |s| {
        s.state == "drawn" && s.live_rows >= 100 && s.text.contains("live1")
    });
    assert!(s.follow, "the page left follow-live mode by itself: {s:?}");
    let later = driver.wait("receiving more ticks", |t| t.live_rows >= s.live_rows + 100);
    assert!(later.follow, "{later:?}");
    std::thread::sleep(Duration::from_millis(300));
    let shot = Shot::take(&driver, "live-run");
    let in_scene = shot.count(rgb("nmpc"), SCENE_X, SCENE_Y);
    assert!(
        in_scene > 100,
        "only {in_scene} pixels of the live NMPC path in the 3D view"
    );
    // The run ends: the page is told, and the server has left the flight's namespace.
    std::fs::remove_file(run_dir.join(shared_types::api::LIVE_FILE)).unwrap();
    driver.wait("seeing the live run end", |s| s.text.contains("ended"));
}
