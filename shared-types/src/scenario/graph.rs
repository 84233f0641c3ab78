//! `[graph]`: how the processes of a flight are paced, supervised and
//! placed.

use super::error::{Invalid, invalid, short};
use super::limits::{MAX_PARALLEL_FLIGHTS, MAX_WAIT_MS};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LoopMode {
    /// The plant is the clock and waits for every answer: deterministic.
    #[default]
    LockStep,
    /// The plant paces ticks by the wall clock; late commands are missed ticks.
    RealTime,
}

impl LoopMode {
    /// The name a scenario and metrics.json give it.
    pub fn name(self) -> &'static str {
        match self {
            Self::LockStep => "lock-step",
            Self::RealTime => "real-time",
        }
    }
}

/// What a flight through the graph keeps of its messages beside the
/// telemetry CSV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Record {
    /// Every message of every topic, one MCAP file per flight
    /// (`recordings/<flight>.mcap`, docs/recordings.md).
    #[default]
    Mcap,
    None,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GraphSettings {
    pub mode: LoopMode,
    /// Lock-step: wall-clock wait for the active command before the plant
    /// declares the tick missed and flies the fallback controller, ms.
    pub tick_timeout_ms: f64,
    /// Consecutive on-time answers a new MPC must give before it takes over.
    pub handover_on_time_ticks: u32,
    /// Run the loop services with SCHED_FIFO (needs privileges; optional).
    pub realtime_priority: bool,
    /// Grace period between SIGTERM and SIGKILL when stopping children, ms.
    pub stop_grace_ms: u64,
    /// Flights flown at the same time, each in its own namespace.
    pub parallel_flights: u32,
    /// A flight's services share one CPU (flights flying at once take the
    /// least busy allowed CPU), when a short probe of the machine finds a
    /// hop on one CPU cheaper than across two; `false` never pins.
    pub one_cpu_per_flight: bool,
    /// A loop service that has not answered for this long (wall clock) while
    /// the plant's fallback flies is declared dead: killed and restarted as
    /// a crash is. Long enough that a loaded machine's late ticks do not
    /// kill a healthy service, s.
    pub dead_after_s: f64,
    pub record: Record,
}

impl Default for GraphSettings {
    fn default() -> Self {
        Self {
            mode: LoopMode::LockStep,
            tick_timeout_ms: 250.0,
            handover_on_time_ticks: 20,
            realtime_priority: false,
            stop_grace_ms: 1000,
            parallel_flights: 1,
            one_cpu_per_flight: true,
            dead_after_s: 2.0,
            record: Record::Mcap,
        }
    }
}

impl GraphSettings {
    /// Each of these settings becomes a timer or processes, so each is
    /// bounded to what a timer or the machine can take.
    pub fn validate(&self) -> Result<(), Invalid> {
        let timeout = self.tick_timeout_ms;
        // Below 0.1 ms no service could ever answer in time.
        if !(timeout.is_finite() && (0.1..=MAX_WAIT_MS).contains(&timeout)) {
            return invalid(
                "tick_timeout_ms",
                format!(
                    "must be within [0.1, {MAX_WAIT_MS}] ms, got {}",
                    short(timeout)
                ),
            );
        }
        if self.stop_grace_ms as f64 > MAX_WAIT_MS {
            return invalid(
                "stop_grace_ms",
                format!(
                    "must be within [0, {MAX_WAIT_MS}] ms, got {}",
                    self.stop_grace_ms
                ),
            );
        }
        if self.handover_on_time_ticks == 0 {
            return invalid("handover_on_time_ticks", "must be at least 1");
        }
        if !(1..=MAX_PARALLEL_FLIGHTS).contains(&self.parallel_flights) {
            return invalid(
                "parallel_flights",
                format!(
                    "must be within [1, {MAX_PARALLEL_FLIGHTS}] (each flight is five processes), got {}",
                    self.parallel_flights
                ),
            );
        }
        // Above the stall watchdog's 10 s a frozen service would end the
        // flight before it could be replaced.
        let dead = self.dead_after_s;
        if !(dead.is_finite() && (0.1..=10.0).contains(&dead)) {
            return invalid(
                "dead_after_s",
                format!("must be within [0.1, 10] s, got {dead}"),
            );
        }
        Ok(())
    }
}
