//! Helpers for the integration tests: locating the built binaries, running
//! `quadmpc run` in its own temp directory, reading what it wrote, and making
//! sure its shared memory is gone afterwards — also when a test fails.
//!
//! Every run is a separate `quadmpc` process, so parallel tests never share
//! a namespace (the launcher's pid is part of each flight's namespace).
//!
//! The tests use the binaries of the workspace build: `cargo test
//! --workspace` builds them; with `-p quadmpc-tests` alone run `cargo build
//! -p quadmpc -p quadmpc-services` first.

use quadmpc_services::namespace;
use shared_types::outputs::{RunMetrics, TelemetryRow, telemetry_file};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

/// Directory of the `quadmpc` and service binaries: `$QUADMPC_BIN_DIR`, or
/// the profile directory this test executable was built into.
pub fn bin_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("QUADMPC_BIN_DIR") {
        return PathBuf::from(dir);
    }
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test>-<hash>
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>")
        .to_path_buf();
    let missing: Vec<&str> = [
        "quadmpc",
        "trajectory",
        "position-pid",
        "attitude-mpc",
        "plant",
        "estimator",
    ]
    .into_iter()
    .filter(|b| !dir.join(b).is_file())
    .collect();
    assert!(
        missing.is_empty(),
        "{} lacks {}: run `cargo build -p quadmpc -p quadmpc-services` (same profile) or set QUADMPC_BIN_DIR",
        dir.display(),
        missing.join(", ")
    );
    dir
}

/// Shared-memory files and iceoryx2 directories of every flight of the
/// launcher process `pid` (namespaces `q<pid>r<run>f<flight>`).
pub fn leftovers_of(pid: u32) -> Vec<PathBuf> {
    let start = format!("q{pid}r");
    // Shared memory is named `qmpc_<namespace>_...`, with or without a root directory.
    let shm = format!("qmpc_{start}");
    let mut found: Vec<PathBuf> = std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&shm))
        .map(|e| e.path())
        .collect();
    found.extend(
        namespace::existing(&start)
            .iter()
            .map(|ns| namespace::root_dir(ns)),
    );
    found
}

fn remove_all(paths: &[PathBuf]) {
    for p in paths {
        let _ = if p.is_dir() {
            std::fs::remove_dir_all(p)
        } else {
            std::fs::remove_file(p)
        };
    }
}

/// A `quadmpc run` in its own temp directory. Dropping it kills the
/// launcher if it still runs and removes its shared memory.
pub struct Run {
    pub dir: tempfile::TempDir,
    child: Option<Child>,
    pub pid: u32,
}

impl Run {
    /// Starts `quadmpc run` on the scenario text.
    pub fn start(scenario: &str) -> Self {
        Self::launch(Some(scenario))
    }

    /// Starts `quadmpc run` with no scenario: the embedded default job.
    pub fn start_default() -> Self {
        Self::launch(None)
    }

    fn launch(scenario: Option<&str>) -> Self {
        let dir = tempfile::tempdir().expect("temp dir");
        let mut command = Command::new(bin_dir().join("quadmpc"));
        command.arg("run");
        if let Some(text) = scenario {
            let file = dir.path().join("input.toml");
            std::fs::write(&file, text).expect("write scenario");
            command.arg(file);
        }
        // Files, not pipes: nobody reads a pipe while the run goes on.
        let out = std::fs::File::create(dir.path().join("stdout.txt")).expect("stdout file");
        let err = std::fs::File::create(dir.path().join("stderr.txt")).expect("stderr file");
        let child = command
            .arg("--out")
            .arg(dir.path().join("run"))
            // Its own placement probe: nothing cached by other runs.
            .env("QUADMPC_CACHE_DIR", dir.path().join("cache"))
            .stdout(out)
            .stderr(err)
            .spawn()
            .expect("quadmpc starts");
        let pid = child.id();
        Self {
            dir,
            child: Some(child),
            pid,
        }
    }

    pub fn run_dir(&self) -> PathBuf {
        self.dir.path().join("run")
    }

    /// Waits for the launcher to exit (at most `limit`).
    pub fn wait(mut self, limit: Duration) -> Finished {
        let until = Instant::now() + limit;
        let child = self.child.as_mut().expect("running");
        let status = loop {
            if let Some(status) = child.try_wait().expect("wait") {
                break status;
            }
            assert!(
                Instant::now() < until,
                "quadmpc run did not finish within {limit:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        self.child = None;
        Finished { status, run: self }
    }

    /// Sends a signal to the launcher.
    pub fn signal(&self, signal: libc::c_int) {
        // SAFETY: kill(2) on our own, not yet reaped child.
        unsafe { libc::kill(self.pid as libc::pid_t, signal) };
    }

    /// The launcher's record of the flight in the air (`live.json`).
    pub fn live(&self) -> shared_types::api::LiveRun {
        let path = self.run_dir().join(shared_types::api::LIVE_FILE);
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        serde_json::from_str(&text).expect("live.json parses")
    }

    /// Polls until `ready` holds for the run directory (at most `limit`).
    pub fn wait_for(&self, limit: Duration, mut ready: impl FnMut(&Path) -> bool) {
        let until = Instant::now() + limit;
        while !ready(&self.run_dir()) {
            assert!(
                Instant::now() < until,
                "condition not reached within {limit:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        remove_all(&leftovers_of(self.pid));
    }
}

/// A run whose launcher has exited.
pub struct Finished {
    pub status: ExitStatus,
    pub run: Run,
}

impl Finished {
    pub fn stdout(&self) -> String {
        std::fs::read_to_string(self.run.dir.path().join("stdout.txt")).unwrap_or_default()
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(self.run.dir.path().join("stderr.txt")).unwrap_or_default()
    }

    /// Panics with the launcher's output unless it succeeded.
    pub fn expect_success(&self) -> &Self {
        assert!(
            self.status.success(),
            "quadmpc run failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
            self.status,
            self.stdout(),
            self.stderr()
        );
        self
    }

    pub fn metrics(&self) -> RunMetrics {
        let path = self.run.run_dir().join("metrics.json");
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        serde_json::from_str(&text).expect("metrics.json parses")
    }

    pub fn telemetry(&self, flight: &str) -> Vec<TelemetryRow> {
        read_telemetry(&self.run.run_dir().join(telemetry_file(flight)))
    }

    /// What the run left in shared memory (should be nothing).
    pub fn leftovers(&self) -> Vec<PathBuf> {
        leftovers_of(self.run.pid)
    }
}

pub fn read_telemetry(path: &Path) -> Vec<TelemetryRow> {
    let mut reader =
        csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    reader
        .deserialize()
        .map(|r| r.expect("telemetry row parses"))
        .collect()
}

/// Largest horizontal or vertical tracking error over rows from `t0` on, m.
pub fn max_error_from(rows: &[TelemetryRow], t0: f64) -> f64 {
    rows.iter()
        .filter(|r| r.t_s >= t0)
        .map(|r| {
            (r.ref_x_m - r.x_m)
                .abs()
                .max((r.ref_y_m - r.y_m).abs())
                .max((r.ref_z_m - r.z_m).abs())
        })
        .fold(0.0, f64::max)
}

/// A scenario of circles through the graph, for a test: `head` (tables
/// such as `[estimator]` or `[mismatch]`), the reference's `duration_s`, a
/// `[graph]` generous enough for a loaded machine (a slow answer is no
/// missed tick) and its `graph` lines, and one circle experiment flown by
/// `controllers` with `events` (the TOML lists' items).
#[derive(Debug, Clone, Copy)]
pub struct Circle<'a> {
    pub name: &'a str,
    pub head: &'a str,
    pub duration_s: f64,
    pub graph: &'a str,
    pub controllers: &'a str,
    pub events: &'a str,
}

impl Default for Circle<'_> {
    fn default() -> Self {
        Self {
            name: "graph-test",
            head: "",
            duration_s: 5.0,
            graph: "",
            controllers: r#""lmpc""#,
            events: "",
        }
    }
}

impl Circle<'_> {
    pub fn toml(&self) -> String {
        let Circle {
            name,
            head,
            duration_s,
            graph,
            controllers,
            events,
        } = self;
        format!(
            r#"
name = "{name}"
{head}
[reference]
duration_s = {duration_s:?}
[graph]
tick_timeout_ms = 1000.0
handover_on_time_ticks = 10
{graph}

[[experiments]]
name = "circle"
kind = "tracking"
trajectories = ["circle"]
controllers = [{controllers}]
events = [{events}]
"#
        )
    }
}
