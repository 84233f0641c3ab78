//! The run directories under the served directory. Requests name runs and
//! flights by id; ids are only ever compared with the directory entries that
//! exist, never joined onto a path, so a request cannot reach outside.

use super::ApiError;
use shared_types::api::{LIVE_FILE, LiveRun, RunSummary, telemetry_stem, valid_run_id};
use shared_types::outputs::RunMetrics;
use std::path::{Path, PathBuf};

/// One run directory: `metrics.json`, `telemetry/*.csv`, and `live.json` while it flies.
#[derive(Debug, Clone, PartialEq)]
pub struct RunDir {
    pub id: String,
    pub path: PathBuf,
}

/// The served directory: a directory of runs, or one run directory itself.
#[derive(Debug, Clone)]
pub struct RunsDir {
    root: PathBuf,
}

fn is_run_dir(path: &Path) -> bool {
    path.join("metrics.json").is_file() || path.join(LIVE_FILE).is_file()
}

impl RunsDir {
    pub fn new(root: PathBuf) -> Self {
        Self { root }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Every run: the served directory itself if it is a run, and each
    /// subdirectory that is one and has a usable id, ordered by id.
    pub fn list(&self) -> Vec<RunDir> {
        let mut runs = Vec::new();
        if is_run_dir(&self.root) {
            let name = self
                .root
                .canonicalize()
                .ok()
                .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()));
            let id = name
                .filter(|n| valid_run_id(n))
                .unwrap_or_else(|| "run".to_string());
            runs.push(RunDir {
                id,
                path: self.root.clone(),
            });
        }
        let entries = std::fs::read_dir(&self.root)
            .into_iter()
            .flatten()
            .flatten();
        let mut subdirs: Vec<RunDir> = entries
            .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
            .filter_map(|e| {
                let id = e.file_name().into_string().ok()?;
                (valid_run_id(&id) && is_run_dir(&e.path())).then(|| RunDir { id, path: e.path() })
            })
            .collect();
        subdirs.sort_by(|a, b| a.id.cmp(&b.id));
        runs.extend(subdirs);
        runs
    }

    /// The run `id`: 400 if `id` cannot be a run id, 404 if there is no such run.
    pub fn find(&self, id: &str) -> Result<RunDir, ApiError> {
        if !valid_run_id(id) {
            return Err(ApiError::BadRequest(format!(
                "'{id}' is not a run id (letters, digits and -_.=+: only, not starting with '.')"
            )));
        }
        self.list().into_iter().find(|r| r.id == id).ok_or_else(|| {
            ApiError::NotFound(format!("no run '{id}' under {}", self.root.display()))
        })
    }

    /// The run flying now, if any.
    pub fn live(&self) -> Option<(RunDir, LiveRun)> {
        self.list()
            .into_iter()
            .find_map(|r| live_record(&r.path).map(|l| (r, l)))
    }
}

/// `live.json` of a run directory, if it is there, readable and its launcher
/// is alive (a launcher that died leaves a stale file behind).
pub fn live_record(run: &Path) -> Option<LiveRun> {
    let text = std::fs::read_to_string(run.join(LIVE_FILE)).ok()?;
    let record: LiveRun = serde_json::from_str(&text).ok()?;
    process_alive(record.launcher_pid).then_some(record)
}

fn process_alive(pid: u32) -> bool {
    pid != 0 && Path::new("/proc").join(pid.to_string()).exists()
}

impl RunDir {
    fn metrics_path(&self) -> PathBuf {
        self.path.join("metrics.json")
    }

    /// Text of metrics.json; 404 while a live run has not written it yet.
    pub fn metrics_json(&self) -> Result<String, ApiError> {
        let path = self.metrics_path();
        match std::fs::read_to_string(&path) {
            Ok(text) => Ok(text),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(ApiError::NotFound(format!(
                "run '{}' has no metrics.json yet (it is still flying: follow it on /ws/live)",
                self.id
            ))),
            Err(e) => Err(ApiError::Internal(format!(
                "cannot read {}: {e}",
                path.display()
            ))),
        }
    }

    pub fn summary(&self) -> RunSummary {
        let metrics: Option<RunMetrics> = std::fs::read_to_string(self.metrics_path())
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let live = live_record(&self.path);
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
        let found = std::fs::read_dir(&dir)
            .into_iter()
            .flatten()
            .flatten()
            .find(|e| {
                e.file_name().to_str() == Some(wanted.as_str())
                    && e.file_type().is_ok_and(|t| t.is_file())
            });
        match found {
            Some(entry) => std::fs::read_to_string(entry.path()).map_err(|e| {
                ApiError::Internal(format!("cannot read {}: {e}", entry.path().display()))
            }),
            None => Err(ApiError::NotFound(format!(
                "run '{}' has no telemetry for flight '{flight}'",
                self.id
            ))),
        }
    }
}
