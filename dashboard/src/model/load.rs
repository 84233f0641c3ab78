//! Reading a run directory (its files' schemas are in `shared_types::outputs`),
//! or the same files from another source such as HTTP in the browser.

use super::{DashboardModel, FlightKind};
use shared_types::outputs::{METRICS_SCHEMA, RunMetrics, TelemetryRow, telemetry_file};
#[cfg(not(target_arch = "wasm32"))]
use std::path::Path;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{dir} is not a run directory: {dir}/metrics.json does not exist")]
    NoMetrics { dir: PathBuf },
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not valid metrics JSON: {source}")]
    MetricsJson {
        path: String,
        source: serde_json::Error,
    },
    #[error("{path} has schema \"{found}\", expected \"{METRICS_SCHEMA}\"")]
    Schema { path: String, found: String },
    #[error("{path} lists no flights (its \"tracking\" and \"attitude\" lists are both empty)")]
    NoFlights { path: String },
    #[error("flight name \"{name}\" is not <experiment>/<trajectory or test>/<controller>[/...]")]
    FlightName { name: String },
    #[error("flight \"{flight}\" appears twice")]
    DuplicateFlight { flight: String },
    #[error("telemetry of flight \"{flight}\": {file} is missing")]
    MissingTelemetry { flight: String, file: String },
    #[error("{file}: {message}")]
    Telemetry { file: String, message: String },
    #[error("no flight named \"{flight}\" (start it with begin_flight)")]
    UnknownFlight { flight: String },
    #[error("{dir} is not a sweep directory: {dir}/{file} does not exist")]
    NoSweep { dir: PathBuf, file: &'static str },
    #[error("{file}: {message}")]
    Sweep { file: String, message: String },
}

impl DashboardModel {
    /// Reads `DIR/metrics.json` and every flight's `DIR/telemetry/*.csv`.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn load(dir: &Path) -> Result<Self, LoadError> {
        let metrics_path = dir.join("metrics.json");
        if !metrics_path.is_file() {
            return Err(LoadError::NoMetrics {
                dir: dir.to_path_buf(),
            });
        }
        let read = |p: &Path| {
            std::fs::read_to_string(p).map_err(|source| LoadError::Io {
                path: p.to_path_buf(),
                source,
            })
        };
        let metrics = read(&metrics_path)?;
        Self::from_sources(&metrics_path.display().to_string(), &metrics, |file| {
            let p = dir.join(file);
            if p.is_file() {
                read(&p).map(Some)
            } else {
                Ok(None)
            }
        })
    }

    /// Builds the model from the text of `metrics.json` (`origin` names it in
    /// errors) and a reader that returns a telemetry file's text by its path
    /// relative to the run directory (`None` if it does not exist). The browser
    /// fetches the same files over HTTP.
    pub fn from_sources(
        origin: &str,
        metrics_json: &str,
        mut read_telemetry: impl FnMut(&str) -> Result<Option<String>, LoadError>,
    ) -> Result<Self, LoadError> {
        let metrics: RunMetrics =
            serde_json::from_str(metrics_json).map_err(|source| LoadError::MetricsJson {
                path: origin.to_string(),
                source,
            })?;
        if metrics.schema != METRICS_SCHEMA {
            return Err(LoadError::Schema {
                path: origin.to_string(),
                found: metrics.schema,
            });
        }
        let names = metrics
            .tracking
            .iter()
            .map(|m| (m.flight.clone(), FlightKind::Tracking))
            .chain(
                metrics
                    .attitude
                    .iter()
                    .map(|m| (m.flight.clone(), FlightKind::Attitude)),
            )
            .collect::<Vec<_>>();
        if names.is_empty() {
            return Err(LoadError::NoFlights {
                path: origin.to_string(),
            });
        }
        let mut model = Self {
            metrics,
            ..Default::default()
        };
        for (name, kind) in names {
            model.begin_flight(&name, kind)?;
            let file = telemetry_file(&name);
            let text = read_telemetry(&file)?.ok_or_else(|| LoadError::MissingTelemetry {
                flight: name.clone(),
                file: file.clone(),
            })?;
            let flight = model.flights.last_mut().expect("begun above");
            flight.rows = parse_telemetry(&file, &text)?;
        }
        model.revision += 1;
        Ok(model)
    }
}

/// Parses one telemetry CSV; every error names the file and the line.
pub fn parse_telemetry(file: &str, text: &str) -> Result<Vec<TelemetryRow>, LoadError> {
    let err = |message: String| LoadError::Telemetry {
        file: file.to_string(),
        message,
    };
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for record in reader.deserialize::<TelemetryRow>() {
        let row = record.map_err(|e| {
            let line = e
                .position()
                .map(|p| format!("line {}: ", p.line()))
                .unwrap_or_default();
            err(format!("{line}{e}"))
        })?;
        if !row.t_s.is_finite() {
            return Err(err(format!("tick {}: time is {}", row.tick, row.t_s)));
        }
        if let Some(prev) = rows.last().map(|r: &TelemetryRow| r.t_s)
            && row.t_s <= prev
        {
            return Err(err(format!(
                "tick {}: time {} s does not follow {} s",
                row.tick, row.t_s, prev
            )));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(err("has no rows".to_string()));
    }
    Ok(rows)
}
