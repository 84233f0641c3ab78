//! What the dashboard shows, with no UI: a run's metrics and telemetry, read
//! from a run directory or fed row by row from a live run, and the pages that
//! present them; and a sweep's summary and rows ([`sweep`]). The view reads
//! only this model, so the off-screen report and the browser draw the same thing.

mod load;
pub mod quantities;
pub mod sweep;

pub use load::{LoadError, parse_telemetry};
pub use shared_types::api::FlightKind;
pub use sweep::SweepModel;

use shared_types::outputs::{
    AttitudeMetrics, FlightServices, RunMetrics, TelemetryRow, TrackingMetrics,
};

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

impl Flight {
    /// The last tick at or before `t_s`: what the flight showed at that time.
    pub fn at(&self, t_s: f64) -> Option<&TelemetryRow> {
        self.rows[..self.ticks_until(t_s)].last()
    }

    /// The flight as it was at `t_s`: its ticks up to that time.
    pub fn until(&self, t_s: f64) -> Flight {
        Flight {
            name: self.name.clone(),
            key: self.key.clone(),
            kind: self.kind,
            rows: self.rows[..self.ticks_until(t_s)].to_vec(),
        }
    }

    fn ticks_until(&self, t_s: f64) -> usize {
        self.rows.partition_point(|r| r.t_s <= t_s)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flight_at_a_time_is_its_last_tick_until_then() {
        let mut model = DashboardModel::default();
        model
            .begin_flight("tracking/circle/nmpc", FlightKind::Tracking)
            .unwrap();
        for tick in 0..5 {
            let row = TelemetryRow {
                tick,
                t_s: 0.25 * tick as f64,
                ..Default::default()
            };
            model.push_row("tracking/circle/nmpc", row).unwrap();
        }
        let f = model.flight("tracking/circle/nmpc").unwrap();
        assert_eq!(f.at(0.6).map(|r| r.tick), Some(2));
        assert_eq!(f.at(0.75).map(|r| r.tick), Some(3));
        assert_eq!(f.at(-1.0).map(|r| r.tick), None);
        assert_eq!(f.until(0.6).rows.len(), 3);
        assert_eq!(f.until(9.0).rows.len(), 5);
    }
}
