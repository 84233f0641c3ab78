//! What a flight hands the run: its outcome at the end, and while it flies
//! every [`CHECKPOINT_PERIOD`] (what a killed launcher leaves in
//! metrics.json); the services' metrics and the graph's throughput; and
//! `live.json`, which announces the flight to a live viewer.

use super::{CHECKPOINT_PERIOD, Flight, FlightContext};
use crate::graph::Memory;
use crate::recorder::Gaps;
use anyhow::{Context, Result};
use shared_types::api::{FlightKind, LIVE_FILE, LIVE_SCHEMA, LiveRun};
use shared_types::graph;
use shared_types::outputs::{EventRecord, FlightServices, ServiceMetrics, TelemetryRow};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// Everything one flight produced.
#[derive(Debug)]
pub struct FlightOutcome {
    pub rows: Vec<TelemetryRow>,
    pub services: FlightServices,
    pub events: Vec<EventRecord>,
    pub diverged: bool,
    /// What ended the flight early or went wrong on the way (with where).
    pub diagnosis: Option<String>,
    /// Ctrl-C / SIGTERM, or stopped because another flight ended the run.
    pub interrupted: bool,
    /// Stopped because another flight ended the run.
    pub cancelled: bool,
    /// The flight could not go on (plant lost, service restarted too often,
    /// graph stuck); the run ends after it.
    pub fatal: bool,
    pub wall_s: f64,
    pub gaps: Gaps,
    /// Shared memory of the namespace still present after cleanup.
    pub leftovers: Vec<PathBuf>,
    /// Resident memory of each process alive when the plant finished, by label.
    pub memory: BTreeMap<String, Memory>,
}

/// What stopped a flight before its end, if anything.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Interruption {
    None,
    /// Ctrl-C / SIGTERM.
    Signal,
    /// Another flight ended the run.
    Cancelled,
}

/// The processes' own counts and the flight's clocks, for the outcome.
pub(super) struct Tally {
    /// Running counts by pid, as the processes report them.
    pub(super) rejected: BTreeMap<u32, u64>,
    pub(super) lost: BTreeMap<u32, u64>,
    /// The plant's wall time for the flight, from its last status.
    pub(super) plant_wall_ns: u64,
    /// Resident memory of each process alive when the plant finished.
    pub(super) memory: BTreeMap<String, Memory>,
    started: Instant,
    checkpointed: Instant,
}

impl Tally {
    pub(super) fn new(started: Instant) -> Self {
        Self {
            rejected: BTreeMap::new(),
            lost: BTreeMap::new(),
            plant_wall_ns: 0,
            memory: BTreeMap::new(),
            started,
            checkpointed: Instant::now(),
        }
    }
}

impl Flight<'_> {
    /// The outcome of the flight as it stands, with telemetry `rows`.
    pub(super) fn outcome(
        &self,
        rows: Vec<TelemetryRow>,
        how: Interruption,
        fatal: bool,
    ) -> FlightOutcome {
        FlightOutcome {
            services: self.services(&rows),
            events: self.logbook.events.clone(),
            diverged: self.logbook.diverged,
            diagnosis: self.logbook.diagnosis.clone(),
            interrupted: how != Interruption::None,
            cancelled: how == Interruption::Cancelled,
            fatal,
            wall_s: self.tally.started.elapsed().as_secs_f64(),
            gaps: self.recorder.gaps.clone(),
            leftovers: Vec::new(),
            memory: self.tally.memory.clone(),
            rows,
        }
    }

    /// What the flight has so far, as the outcome of a flight that has not
    /// finished: what a killed launcher leaves in metrics.json.
    pub(super) fn snapshot(&self) -> FlightOutcome {
        let mut diagnosis = self
            .logbook
            .diagnosis
            .clone()
            .map_or(String::new(), |d| d + "; ");
        diagnosis.push_str(&format!(
            "in the air at tick {} of {} when this was written (the telemetry CSV may hold more)",
            self.tick(),
            self.ctx.plan.ticks()
        ));
        FlightOutcome {
            diagnosis: Some(diagnosis),
            ..self.outcome(self.recorder.rows.clone(), Interruption::None, false)
        }
    }

    /// Hands the run a snapshot every [`CHECKPOINT_PERIOD`].
    pub(super) fn checkpoint_when_due(&mut self) -> Result<()> {
        if self.tally.checkpointed.elapsed() >= CHECKPOINT_PERIOD {
            self.tally.checkpointed = Instant::now();
            (self.ctx.checkpoint)(&self.snapshot());
            self.recorder.flush_recording()?;
        }
        Ok(())
    }

    /// Per process: pid, messages, compute time, rejections; and the
    /// throughput of the graph from the plant's own clock.
    fn services(&self, rows: &[TelemetryRow]) -> FlightServices {
        let mut services = BTreeMap::new();
        for p in &self.graph.procs {
            let timing = self
                .recorder
                .timing
                .get(&p.pid)
                .cloned()
                .unwrap_or_default();
            services.insert(
                p.label(),
                ServiceMetrics {
                    pid: p.pid,
                    messages: timing.messages,
                    compute_us: quadmpc_metrics::percentiles(&timing.compute_us),
                    rejected: self.tally.rejected.get(&p.pid).copied().unwrap_or(0),
                    lost: self.tally.lost.get(&p.pid).copied().unwrap_or(0),
                },
            );
        }
        let (ticks_per_s, ipc_share) = throughput(rows, self.tally.plant_wall_ns);
        FlightServices {
            flight: self.ctx.plan.name.clone(),
            services,
            ticks_per_s,
            ipc_share,
            placement: self.watch.placement.clone(),
            answer_latency_us: quadmpc_metrics::percentiles(&self.recorder.answer_latency_us),
            late_ticks: self.recorder.late_ticks.clone(),
            recording: None,
        }
    }
}

/// Ticks per wall second, and the share of that wall time not spent
/// computing on a tick's critical path ([`graph::critical_path_us`]): what the
/// messages and the waiting between the processes cost.
pub fn throughput(rows: &[TelemetryRow], plant_wall_ns: u64) -> (f64, f64) {
    if rows.is_empty() || plant_wall_ns == 0 {
        return (0.0, 0.0);
    }
    let wall_us = plant_wall_ns as f64 / 1000.0;
    let compute_us: f64 = rows.iter().map(graph::critical_path_us).sum();
    (
        rows.len() as f64 / (wall_us / 1e6),
        (1.0 - compute_us / wall_us).clamp(0.0, 1.0),
    )
}

/// Announces the flight to a live viewer (temporary file, then rename).
pub(super) fn write_live(ctx: &FlightContext) -> Result<()> {
    let live = LiveRun {
        schema: LIVE_SCHEMA.to_string(),
        scenario: ctx.plan.scenario.clone(),
        mode: ctx.mode.to_string(),
        started: ctx.started.to_string(),
        launcher_pid: std::process::id(),
        flight: ctx.plan.name.clone(),
        kind: if ctx.plan.is_attitude_only() {
            FlightKind::Attitude
        } else {
            FlightKind::Tracking
        },
        namespace: ctx.namespace.to_string(),
        ts_s: ctx.plan.ts_s(),
    };
    // One temporary file per flight: flights in parallel write at once.
    let (tmp, path) = (
        ctx.run_dir.join(format!("live.json.{}.tmp", ctx.namespace)),
        ctx.run_dir.join(LIVE_FILE),
    );
    std::fs::write(&tmp, serde_json::to_string_pretty(&live)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))
}

/// Removes `live.json` if it still names this flight (with flights in
/// parallel, the newest flight owns it).
pub(super) fn remove_live(ctx: &FlightContext) {
    let path = ctx.run_dir.join(LIVE_FILE);
    let live: Option<LiveRun> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    if live.is_some_and(|l| l.namespace == ctx.namespace) {
        let _ = std::fs::remove_file(path);
    }
}
