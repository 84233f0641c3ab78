//! The bounds a scenario is held to: what the launcher, the services and the
//! run directory can take, and what a name may be.

use super::error::{Invalid, shown};

/// Largest scenario file read: far above any real scenario (the thesis
/// matrix is 4 KiB), and small enough that junk is refused at once.
pub const MAX_SCENARIO_BYTES: usize = 1 << 20;

/// Longest experiment or trajectory name, in characters: names become
/// parts of flight names, telemetry file names and log directories.
pub const MAX_NAME_CHARS: usize = 64;

/// Most control ticks of one flight. The launcher keeps a flight's telemetry
/// rows in memory until it ends, so this bounds that memory.
pub const MAX_FLIGHT_TICKS: u64 = 1_000_000;

/// Memory one control tick of telemetry takes while a flight flies (the row
/// and its controller name), for the cost stated when a flight is too long.
pub const TELEMETRY_BYTES_PER_TICK: u64 =
    std::mem::size_of::<crate::outputs::TelemetryRow>() as u64 + 16;

/// Most flights of one scenario.
pub const MAX_FLIGHTS: usize = 10_000;

/// Longest wait a `graph` setting may ask for, ms: every one of them is
/// turned into a timer, and a longer one only hides a hung flight.
pub const MAX_WAIT_MS: f64 = 60_000.0;

/// Most flights flown at once (each is five processes).
pub const MAX_PARALLEL_FLIGHTS: u32 = 64;

/// Distance from the origin beyond which the plant declares a flight lost, m.
pub const ENVELOPE_RADIUS_M: f64 = 1000.0;

/// Largest size or coordinate of a path, m: far beyond the envelope, and
/// small enough that no error of a flight's metrics overflows when squared.
pub const MAX_PATH_EXTENT_M: f64 = 1.0e6;

/// Largest rate of a path or test signal, rad/s (ten turns a tick at 100 Hz
/// would be a typo, not a study).
pub const MAX_RATE_RAD_S: f64 = 100.0;

/// Most timed events of one experiment: each flight carries its own copy,
/// and each kill restarts a process.
pub const MAX_EVENTS: usize = 100;

/// Most plant (RK4) steps of one flight: minutes of integration (a plant
/// step's cost is in docs/performance.md).
pub const MAX_PLANT_STEPS: f64 = 1.0e9;

/// Why `name` cannot be an experiment or trajectory name, if it cannot.
pub(super) fn name_problem(name: &str, max_chars: usize, one_segment: bool) -> Option<String> {
    let chars = name.chars().count();
    if name.is_empty() {
        return Some("must not be empty".into());
    }
    if chars > max_chars {
        return Some(format!(
            "'{}' is {chars} characters long; at most {max_chars}",
            shown(name)
        ));
    }
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return Some(format!(
            "'{}' contains the control character {}",
            shown(name),
            c.escape_unicode()
        ));
    }
    if one_segment && name.starts_with('.') {
        return Some(format!(
            "'{}' must not start with '.' (its files would be hidden)",
            shown(name)
        ));
    }
    if one_segment && name.contains('/') {
        return Some(format!(
            "'{}' must not contain '/', which separates the parts of a flight name",
            shown(name)
        ));
    }
    None
}

/// The first of `(key, σ)` that is not a standard deviation.
pub(super) fn standard_deviations(values: &[(&str, f64)]) -> Result<(), Invalid> {
    for &(key, v) in values {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Invalid::new(
                key,
                format!("a standard deviation must be >= 0, got {v}"),
            ));
        }
    }
    Ok(())
}
