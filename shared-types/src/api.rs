//! What `quadmpc serve` and the browser dashboard say to each other,
//! and the record by which the launcher announces a live run to the server.
//! Both ends use these types, so the JSON cannot drift apart.

use crate::outputs::TelemetryRow;
use serde::{Deserialize, Serialize};

/// File in the run directory while a run is flying. The server reads it to
/// find the live flight's iceoryx2 namespace and subscribes there; it leaves
/// the namespace when the file names another flight, disappears, or the
/// flight's last tick arrives. So the launcher writes it (to a temporary file,
/// then rename) once a flight's services are started — after any clean-up of
/// the namespace — and rewrites or removes it when the plant is done, before it
/// removes the namespace. A stale file (its `launcher_pid` is gone) means no live run.
pub const LIVE_FILE: &str = "live.json";
pub const LIVE_SCHEMA: &str = "quadmpc.live/1";

/// Contents of [`LIVE_FILE`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiveRun {
    pub schema: String,
    pub scenario: String,
    /// "lock-step" | "real-time".
    pub mode: String,
    /// RFC 3339 UTC time the run started.
    pub started: String,
    pub launcher_pid: u32,
    /// Name of the flight now flying, `<experiment>/<subject>/<controller>[/...]`.
    pub flight: String,
    pub kind: FlightKind,
    /// iceoryx2 namespace of the flight (`--namespace` of its services).
    pub namespace: String,
    /// Control period, s.
    pub ts_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlightKind {
    /// A path flown with the position loop.
    Tracking,
    /// An attitude-only test.
    Attitude,
}

/// One entry of `GET /api/runs`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Directory name under the served directory; the `{id}` of the other routes.
    pub id: String,
    pub scenario: String,
    pub started: String,
    pub mode: String,
    /// metrics.json says the run finished every flight.
    pub complete: bool,
    /// The run is flying now: `/ws/live` streams it.
    pub live: bool,
    /// Flights with metrics, in run order.
    pub flights: Vec<String>,
}

/// Body of `POST /api/swap`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwapBody {
    /// Controller to swap to: "lmpc" | "fbl-lmpc" | "nmpc".
    pub controller: String,
}

/// Characters a run id (a directory name under the served directory) may
/// have: ids go into URLs and paths, so nothing that could escape either.
pub fn valid_run_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= 128
        && !id.starts_with('.')
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.=+:".contains(c))
}

/// `GET` path (relative to the page) of a run's metrics.json.
pub fn run_url(run: &str) -> String {
    format!("api/runs/{run}")
}

/// `GET` path (relative to the page) of a flight's telemetry CSV: the
/// `{flight}` segment is the telemetry file's stem, which needs no escaping
/// (see [`crate::outputs::telemetry_file`]).
pub fn telemetry_url(run: &str, flight: &str) -> String {
    format!("api/runs/{run}/telemetry/{}", telemetry_stem(flight))
}

/// Stem of a flight's telemetry file, `telemetry/<stem>.csv`.
pub fn telemetry_stem(flight: &str) -> String {
    let file = crate::outputs::telemetry_file(flight);
    file.trim_start_matches("telemetry/")
        .trim_end_matches(".csv")
        .to_string()
}

/// One text frame of `/ws/live`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum LiveMessage {
    /// A flight started (also sent first to every new client).
    Flight {
        run: String,
        scenario: String,
        mode: String,
        started: String,
        flight: String,
        kind: FlightKind,
    },
    /// Ticks of the current flight, in order. `dropped` counts ticks this
    /// client lost since the previous frame (the server never holds up the loop).
    Rows {
        flight: String,
        rows: Vec<TelemetryRow>,
        dropped: u64,
    },
    /// The live run ended (or the launcher is gone).
    Ended { run: String },
    /// The server cannot follow the live run (e.g. it has as many viewers
    /// as it may have); `reason` says why and what to do.
    Unavailable { run: String, reason: String },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn live_messages_are_tagged_json() {
        let m = LiveMessage::Ended { run: "r1".into() };
        let text = serde_json::to_string(&m).unwrap();
        assert_eq!(text, r#"{"type":"ended","run":"r1"}"#);
        assert_eq!(serde_json::from_str::<LiveMessage>(&text).unwrap(), m);
    }

    #[test]
    fn run_ids_cannot_leave_the_served_directory() {
        for ok in [
            "20260101-120000",
            "thesis_run.2",
            "a=b+c",
            "2026-01-01T12:00:00Z",
        ] {
            assert!(valid_run_id(ok), "{ok}");
        }
        for bad in [
            "",
            ".",
            "..",
            "../x",
            "a/b",
            "a\\b",
            ".hidden",
            "a b",
            "a%2F",
            &"x".repeat(129),
        ] {
            assert!(!valid_run_id(bad), "{bad}");
        }
    }

    #[test]
    fn telemetry_urls_use_the_file_stem() {
        assert_eq!(
            telemetry_stem("tracking/circle/nmpc"),
            "tracking_circle_nmpc"
        );
        assert_eq!(
            telemetry_url("r1", "tracking/circle/nmpc"),
            "api/runs/r1/telemetry/tracking_circle_nmpc"
        );
    }

    #[test]
    fn swap_body_rejects_unknown_fields() {
        assert!(serde_json::from_str::<SwapBody>(r#"{"controller":"nmpc"}"#).is_ok());
        assert!(serde_json::from_str::<SwapBody>(r#"{"controller":"nmpc","at":3}"#).is_err());
    }
}
