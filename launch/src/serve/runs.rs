//! The run and sweep directories under the served directory. Requests name
//! runs, sweeps and flights by id; ids are only ever compared with the directory entries that
//! exist, never joined onto a path, so a request cannot reach outside. What
//! is on the disk may: a file or directory under DIR can be a symlink to
//! anywhere, so every file is read through [`open_inside`], which refuses
//! what does not resolve into the canonical DIR.

use super::ApiError;
use quadmpc_dashboard::model::sweep::{
    ROWS_FILE, SUMMARY_FILE, SweepData, SweepListing, parse_rows, parse_summary,
};
use shared_types::api::{LIVE_FILE, LiveRun, RunSummary, telemetry_stem, valid_run_id};
use shared_types::outputs::RunMetrics;
use std::fs::File;
use std::io::Read;
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

/// One run directory: `metrics.json`, `telemetry/*.csv`, and `live.json` while it flies.
#[derive(Debug, Clone, PartialEq)]
pub struct RunDir {
    pub id: String,
    pub path: PathBuf,
    /// The canonical served directory, which everything read must be in.
    root: PathBuf,
}

/// The served directory: a directory of runs, or one run directory itself.
#[derive(Debug, Clone)]
pub struct RunsDir {
    root: PathBuf,
}

fn is_run_dir(root: &Path, path: &Path) -> bool {
    ["metrics.json", LIVE_FILE]
        .iter()
        .any(|f| open_inside(root, &path.join(f)).is_ok())
}

/// A directory of `quadmpc sweep`: its summary and its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepDir {
    pub id: String,
    pub path: PathBuf,
    root: PathBuf,
}

fn is_sweep_dir(root: &Path, path: &Path) -> bool {
    [SUMMARY_FILE, ROWS_FILE]
        .iter()
        .all(|f| open_inside(root, &path.join(f)).is_ok())
}

/// Why a file under DIR is not read.
#[derive(Debug)]
pub enum Unreadable {
    NotFound,
    /// It resolves (through a symlink) to somewhere outside DIR.
    Outside(PathBuf),
    Io(std::io::Error),
}

/// Opens the regular file `path` if what it resolves to is inside `root`
/// (canonical). The check is on the file actually opened (its
/// `/proc/self/fd` link), so a symlink swapped in between a check and the
/// open cannot escape. Non-blocking, so that a FIFO put in DIR cannot hang
/// the request (it is then refused as not a regular file).
pub fn open_inside(root: &Path, path: &Path) -> Result<File, Unreadable> {
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => Unreadable::NotFound,
            _ => Unreadable::Io(e),
        })?;
    let real = std::fs::read_link(format!("/proc/self/fd/{}", file.as_raw_fd()))
        .map_err(Unreadable::Io)?;
    if !real.starts_with(root) {
        return Err(Unreadable::Outside(real));
    }
    if !file.metadata().map_err(Unreadable::Io)?.is_file() {
        return Err(Unreadable::NotFound);
    }
    Ok(file)
}

/// Text of `path`, if it is inside `root`.
pub fn read_inside(root: &Path, path: &Path) -> Result<String, Unreadable> {
    let mut text = String::new();
    open_inside(root, path)?
        .read_to_string(&mut text)
        .map_err(Unreadable::Io)?;
    Ok(text)
}

/// Bytes of `path`, if it is inside `root`.
pub fn read_bytes_inside(root: &Path, path: &Path) -> Result<Vec<u8>, Unreadable> {
    let mut bytes = Vec::new();
    open_inside(root, path)?
        .read_to_end(&mut bytes)
        .map_err(Unreadable::Io)?;
    Ok(bytes)
}

impl RunsDir {
    /// `root` is resolved once: the real directory is what paths must stay in.
    pub fn new(root: PathBuf) -> Self {
        Self {
            root: root.canonicalize().unwrap_or(root),
        }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Every run: the served directory itself if it is a run, and each
    /// subdirectory that is one and has a usable id, ordered by id.
    pub fn list(&self) -> Vec<RunDir> {
        self.dirs(is_run_dir, "run")
            .into_iter()
            .map(|(id, path)| RunDir {
                id,
                path,
                root: self.root.clone(),
            })
            .collect()
    }

    /// Every sweep, found as [`Self::list`] finds runs.
    pub fn sweeps(&self) -> Vec<SweepDir> {
        self.dirs(is_sweep_dir, "sweep")
            .into_iter()
            .map(|(id, path)| SweepDir {
                id,
                path,
                root: self.root.clone(),
            })
            .collect()
    }

    /// (id, path) of the served directory itself if `is` says it is one
    /// (its name, else `root_id`), then of each subdirectory that is one and
    /// has a usable id, ordered by id.
    fn dirs(&self, is: fn(&Path, &Path) -> bool, root_id: &str) -> Vec<(String, PathBuf)> {
        let mut found = Vec::new();
        if is(&self.root, &self.root) {
            let name = self
                .root
                .file_name()
                .map(|n| n.to_string_lossy().into_owned());
            let id = name
                .filter(|n| valid_run_id(n))
                .unwrap_or_else(|| root_id.to_string());
            found.push((id, self.root.clone()));
        }
        let entries = std::fs::read_dir(&self.root)
            .into_iter()
            .flatten()
            .flatten();
        // `file_type` does not follow symlinks: a linked directory is not listed.
        let mut subdirs: Vec<(String, PathBuf)> = entries
            .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
            .filter_map(|e| {
                let id = e.file_name().into_string().ok()?;
                (valid_run_id(&id) && is(&self.root, &e.path())).then(|| (id, e.path()))
            })
            .collect();
        subdirs.sort_by(|a, b| a.0.cmp(&b.0));
        found.extend(subdirs);
        found
    }

    /// The run `id`: 400 if `id` cannot be a run id, 404 if there is no such run.
    pub fn find(&self, id: &str) -> Result<RunDir, ApiError> {
        check_id(id, "run")?;
        self.list().into_iter().find(|r| r.id == id).ok_or_else(|| {
            ApiError::NotFound(format!("no run '{id}' under {}", self.root.display()))
        })
    }

    /// The sweep `id`: 400 if `id` cannot be an id, 404 if there is no such sweep.
    pub fn find_sweep(&self, id: &str) -> Result<SweepDir, ApiError> {
        check_id(id, "sweep")?;
        self.sweeps()
            .into_iter()
            .find(|s| s.id == id)
            .ok_or_else(|| {
                ApiError::NotFound(format!("no sweep '{id}' under {}", self.root.display()))
            })
    }

    /// The run flying now, if any.
    pub fn live(&self) -> Option<(RunDir, LiveRun)> {
        self.list()
            .into_iter()
            .find_map(|r| r.live_record().map(|l| (r, l)))
    }
}

/// Ids of runs and sweeps are directory names: 400 for what cannot be one.
fn check_id(id: &str, what: &str) -> Result<(), ApiError> {
    if valid_run_id(id) {
        return Ok(());
    }
    Err(ApiError::BadRequest(format!(
        "'{id}' is not a {what} id (letters, digits and -_.=+: only, not starting with '.')"
    )))
}

fn process_alive(pid: u32) -> bool {
    pid != 0 && Path::new("/proc").join(pid.to_string()).exists()
}

impl RunDir {
    fn metrics_path(&self) -> PathBuf {
        self.path.join("metrics.json")
    }

    /// `live.json` of the run, if it is there, readable, inside DIR and its
    /// launcher is alive (a launcher that died leaves a stale file behind).
    pub fn live_record(&self) -> Option<LiveRun> {
        let text = read_inside(&self.root, &self.path.join(LIVE_FILE)).ok()?;
        let record: LiveRun = serde_json::from_str(&text).ok()?;
        process_alive(record.launcher_pid).then_some(record)
    }

    /// Text of metrics.json; 404 while a live run has not written it yet.
    pub fn metrics_json(&self) -> Result<String, ApiError> {
        let path = self.metrics_path();
        match read_inside(&self.root, &path) {
            Ok(text) => Ok(text),
            Err(Unreadable::NotFound) => Err(ApiError::NotFound(format!(
                "run '{}' has no metrics.json yet (it is still flying: follow it on /ws/live)",
                self.id
            ))),
            Err(e) => Err(self.refusal("metrics.json", e)),
        }
    }

    /// The error for a file of this run that is there but not served.
    fn refusal(&self, what: &str, e: Unreadable) -> ApiError {
        refusal(&format!("run '{}'", self.id), what, e)
    }

    pub fn summary(&self) -> RunSummary {
        let metrics: Option<RunMetrics> = read_inside(&self.root, &self.metrics_path())
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let live = self.live_record();
        let m = metrics.unwrap_or_default();
        let flights = m
            .tracking
            .iter()
            .map(|t| t.flight.clone())
            .chain(m.attitude.iter().map(|a| a.flight.clone()))
            .collect();
        let pick = |from_metrics: &str, from_live: Option<&str>| {
            if from_metrics.is_empty() {
                from_live.unwrap_or_default().to_string()
            } else {
                from_metrics.to_string()
            }
        };
        RunSummary {
            id: self.id.clone(),
            scenario: pick(&m.scenario, live.as_ref().map(|l| l.scenario.as_str())),
            started: pick(&m.started, live.as_ref().map(|l| l.started.as_str())),
            mode: pick(&m.mode, live.as_ref().map(|l| l.mode.as_str())),
            complete: m.complete,
            live: live.is_some(),
            flights,
        }
    }

    /// CSV of one flight. `flight` is the telemetry file's stem
    /// (`tracking_circle_nmpc`, optionally with `.csv`) or the flight's name
    /// (`tracking/circle/nmpc`, its slashes percent-encoded in the URL).
    pub fn telemetry(&self, flight: &str) -> Result<String, ApiError> {
        if flight.is_empty()
            || flight.contains("..")
            || flight.chars().any(|c| c == '\\' || c.is_control())
            || flight.starts_with('.')
        {
            return Err(ApiError::BadRequest(format!(
                "'{flight}' is not a flight name"
            )));
        }
        // A flight name has '/' in it; a stem never does.
        let stem = if flight.contains('/') {
            telemetry_stem(flight)
        } else {
            flight.to_string()
        };
        let stem = stem.strip_suffix(".csv").unwrap_or(&stem);
        let wanted = format!("{stem}.csv");
        let dir = self.path.join("telemetry");
        // A telemetry directory that leads outside is not even listed.
        if let Ok(real) = dir.canonicalize()
            && !real.starts_with(&self.root)
        {
            return Err(self.refusal("telemetry", Unreadable::Outside(real)));
        }
        let found = std::fs::read_dir(&dir)
            .into_iter()
            .flatten()
            .flatten()
            .find(|e| {
                e.file_name().to_str() == Some(wanted.as_str())
                    && e.file_type().is_ok_and(|t| t.is_file())
            });
        match found {
            Some(entry) => read_inside(&self.root, &entry.path())
                .map_err(|e| self.refusal(&format!("telemetry/{wanted}"), e)),
            None => Err(ApiError::NotFound(format!(
                "run '{}' has no telemetry for flight '{flight}'",
                self.id
            ))),
        }
    }
}

/// The error for a file `what` of `dir` ("run 'r1'") that is there but not served.
fn refusal(dir: &str, what: &str, e: Unreadable) -> ApiError {
    match e {
        Unreadable::NotFound => ApiError::NotFound(format!("{dir} has no {what}")),
        // Where it leads is for the server's operator, not the client.
        Unreadable::Outside(real) => {
            eprintln!(
                "serve: refused {what} of {dir}: it leads outside the served directory, to {}",
                real.display()
            );
            ApiError::Forbidden(format!(
                "{what} of {dir} leads outside the served directory"
            ))
        }
        Unreadable::Io(e) => ApiError::Internal(format!("cannot read {what} of {dir}: {e}")),
    }
}

impl SweepDir {
    fn read(&self, file: &str) -> Result<String, ApiError> {
        read_inside(&self.root, &self.path.join(file))
            .map_err(|e| refusal(&format!("sweep '{}'", self.id), file, e))
    }

    /// Its entry in the list; a summary that cannot be read leaves it
    /// listed with empty fields (fetching it says what is wrong).
    pub fn listing(&self) -> SweepListing {
        let summary = self
            .read(SUMMARY_FILE)
            .ok()
            .and_then(|text| parse_summary(SUMMARY_FILE, &text).ok());
        SweepListing {
            id: self.id.clone(),
            scenario: summary
                .as_ref()
                .map(|s| s.scenario.clone())
                .unwrap_or_default(),
            samples: summary.as_ref().map_or(0, |s| s.samples),
            samples_flown: summary.as_ref().map_or(0, |s| s.samples_flown),
            complete: summary.is_some_and(|s| s.complete),
        }
    }

    /// summary.json and rows.csv as one [`SweepData`] JSON object; files
    /// that do not parse are 500 with what is wrong.
    pub fn data_json(&self) -> Result<String, ApiError> {
        let bad = |e: quadmpc_dashboard::LoadError| {
            ApiError::Internal(format!("sweep '{}': {e}", self.id))
        };
        let data = SweepData {
            summary: parse_summary(SUMMARY_FILE, &self.read(SUMMARY_FILE)?).map_err(bad)?,
            rows: parse_rows(ROWS_FILE, &self.read(ROWS_FILE)?).map_err(bad)?,
        };
        Ok(serde_json::to_string(&data).expect("plain data"))
    }
}
