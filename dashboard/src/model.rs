//! What the dashboard shows: a run's metrics and telemetry, read from a run
//! directory (SPEC §7) or fed row by row from a live run. The view reads only
//! this model, so the off-screen report and the browser draw the same thing.

use shared_types::outputs::{
    AttitudeMetrics, FlightServices, METRICS_SCHEMA, RunMetrics, TelemetryRow, TrackingMetrics,
    telemetry_file,
};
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
}

pub use shared_types::api::FlightKind;

/// The parts of a flight name `<experiment>/<subject>/<controller>[/variant...]`
/// (as `Scenario::flights` makes them), e.g. `tracking/circle/nmpc/sigma=0.02`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FlightKey {
    pub experiment: String,
    /// Trajectory name or attitude test.
    pub subject: String,
    pub controller: String,
    /// What is left of the name ("sigma=0.02/ff"), empty if nothing.
    pub variant: String,
}

impl FlightKey {
    pub fn parse(name: &str) -> Result<Self, LoadError> {
        let parts: Vec<&str> = name.split('/').collect();
        if parts.len() < 3 || parts[..3].iter().any(|p| p.is_empty()) {
            return Err(LoadError::FlightName {
                name: name.to_string(),
            });
        }
        Ok(Self {
            experiment: parts[0].to_string(),
            subject: parts[1].to_string(),
            controller: parts[2].to_string(),
            variant: parts[3..].join("/"),
        })
    }

    /// The overview page a flight belongs to: the same experiment, subject and
    /// variant, all controllers together.
    pub fn group(&self) -> String {
        let mut g = format!("{}/{}", self.experiment, self.subject);
        if !self.variant.is_empty() {
            g.push('/');
            g.push_str(&self.variant);
        }
        g
    }
}

#[derive(Debug, Clone)]
pub struct Flight {
    pub name: String,
    pub key: FlightKey,
    pub kind: FlightKind,
    pub rows: Vec<TelemetryRow>,
}

/// One page of the dashboard.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Page {
    /// All controllers of one experiment/subject/variant: 3D paths, time plots, tables.
    Overview { group: String },
    /// Every flight of one experiment family side by side.
    Comparison { experiment: String },
}

impl Page {
    /// File name (without extension) of the page's image.
    pub fn file_stem(&self) -> String {
        let raw = match self {
            Page::Overview { group } => format!("overview-{group}"),
            Page::Comparison { experiment } => format!("comparison-{experiment}"),
        };
        raw.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_.=".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    }
}

#[derive(Debug, Clone, Default)]
pub struct DashboardModel {
    /// `metrics.json`; for a live run, its header only until the run ends.
    pub metrics: RunMetrics,
    /// In the order the run flew them.
    pub flights: Vec<Flight>,
    /// Changes whenever the data changes, so that views can cache what they draw.
    revision: u64,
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

    /// An empty model for a live run; add flights with [`Self::begin_flight`].
    pub fn live(scenario: &str, mode: &str) -> Self {
        Self {
            metrics: RunMetrics::new(scenario, mode),
            ..Default::default()
        }
    }

    pub fn begin_flight(&mut self, name: &str, kind: FlightKind) -> Result<(), LoadError> {
        if self.flight(name).is_some() {
            return Err(LoadError::DuplicateFlight {
                flight: name.to_string(),
            });
        }
        let key = FlightKey::parse(name)?;
        self.flights.push(Flight {
            name: name.to_string(),
            key,
            kind,
            rows: Vec::new(),
        });
        self.revision += 1;
        Ok(())
    }

    /// Appends one tick of a live flight.
    pub fn push_row(&mut self, flight: &str, row: TelemetryRow) -> Result<(), LoadError> {
        let f = self
            .flights
            .iter_mut()
            .find(|f| f.name == flight)
            .ok_or_else(|| LoadError::UnknownFlight {
                flight: flight.to_string(),
            })?;
        f.rows.push(row);
        self.revision += 1;
        Ok(())
    }

    pub fn revision(&self) -> u64 {
        self.revision
    }

    pub fn flight(&self, name: &str) -> Option<&Flight> {
        self.flights.iter().find(|f| f.name == name)
    }

    pub fn tracking(&self, flight: &str) -> Option<&TrackingMetrics> {
        self.metrics.tracking.iter().find(|m| m.flight == flight)
    }

    pub fn attitude(&self, flight: &str) -> Option<&AttitudeMetrics> {
        self.metrics.attitude.iter().find(|m| m.flight == flight)
    }

    pub fn services(&self, flight: &str) -> Option<&FlightServices> {
        self.metrics.services.iter().find(|m| m.flight == flight)
    }

    /// The flights of one overview page, in run order.
    pub fn group(&self, group: &str) -> Vec<&Flight> {
        self.flights
            .iter()
            .filter(|f| f.key.group() == group)
            .collect()
    }

    /// The flights of one experiment family, in run order.
    pub fn experiment(&self, experiment: &str) -> Vec<&Flight> {
        self.flights
            .iter()
            .filter(|f| f.key.experiment == experiment)
            .collect()
    }

    /// Every page: an overview per group, then a comparison per experiment, in run order.
    pub fn pages(&self) -> Vec<Page> {
        let mut groups: Vec<String> = Vec::new();
        let mut experiments: Vec<String> = Vec::new();
        for f in &self.flights {
            let g = f.key.group();
            if !groups.contains(&g) {
                groups.push(g);
            }
            if !experiments.contains(&f.key.experiment) {
                experiments.push(f.key.experiment.clone());
            }
        }
        groups
            .into_iter()
            .map(|group| Page::Overview { group })
            .chain(
                experiments
                    .into_iter()
                    .map(|experiment| Page::Comparison { experiment }),
            )
            .collect()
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
