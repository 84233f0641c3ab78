//! The flight's logbook: its event records (swaps, kills, freezes, crashes,
//! unresponsive services, fallback episodes), the events still waiting to
//! learn whether they were recovered from, and what went wrong.

use super::Flight;
use quadmpc_services::authority::FALLBACK_ID;
use shared_types::ControllerKind;
use shared_types::outputs::{EventRecord, TelemetryRow};
use std::collections::BTreeMap;
use std::time::Instant;

/// Missed ticks of an event are counted this far either side of it, s.
const EVENT_WINDOW_S: f64 = 0.5;

#[derive(Debug, Default)]
pub(super) struct Logbook {
    pub(super) events: Vec<EventRecord>,
    /// Events whose outcome is not known yet.
    open: Vec<OpenEvent>,
    pub(super) diverged: bool,
    /// What ended the flight early or went wrong on the way (with where).
    pub(super) diagnosis: Option<String>,
    /// The flight could not go on.
    pub(super) fatal: bool,
}

/// An event whose outcome is not known yet: it is resolved when the plant
/// applies `target` and the process `needs_ready` has reported Ready.
#[derive(Debug)]
struct OpenEvent {
    record: usize,
    target: u32,
    needs_ready: usize,
    since: Instant,
}

impl Logbook {
    /// Adds to the diagnosis.
    pub(super) fn note(&mut self, text: String) {
        match &mut self.diagnosis {
            Some(d) => {
                d.push_str("; ");
                d.push_str(&text);
            }
            None => self.diagnosis = Some(text),
        }
    }

    /// Adds to the detail of event `record`.
    pub(super) fn detail(&mut self, record: usize, text: String) {
        push_detail(&mut self.events[record], text);
    }

    /// Event `record` is recovered from once instance `target` flies and
    /// process `needs_ready` is ready.
    pub(super) fn await_recovery(&mut self, record: usize, target: u32, needs_ready: usize) {
        self.open.push(OpenEvent {
            record,
            target,
            needs_ready,
            since: Instant::now(),
        });
    }

    /// After the flight: the events never recovered from say so, the
    /// fallback's episodes join the record, and each event counts the
    /// ticks missed around it.
    pub(super) fn close(
        &mut self,
        flight: &str,
        rows: &[TelemetryRow],
        names: &BTreeMap<u32, ControllerKind>,
    ) {
        for o in &self.open {
            let e = &mut self.events[o.record];
            push_detail(e, "not recovered before the flight ended".to_string());
        }
        self.events.extend(fallback_episodes(flight, rows, names));
        for e in &mut self.events {
            let until = e.until_s.unwrap_or(e.at_s);
            e.missed_ticks = missed_at(rows, until + EVENT_WINDOW_S)
                .saturating_sub(missed_at(rows, e.at_s - EVENT_WINDOW_S));
        }
    }
}

impl Flight<'_> {
    /// Adds an event to the record; its index.
    pub(super) fn record(&mut self, at_s: f64, kind: &str, from: String, detail: String) -> usize {
        self.logbook.events.push(EventRecord {
            flight: self.ctx.plan.name.clone(),
            at_s,
            kind: kind.into(),
            from,
            detail,
            ..Default::default()
        });
        self.logbook.events.len() - 1
    }

    /// The open events whose instance flies, with its process ready: how
    /// long that took, and how long the handover they caused.
    pub(super) fn resolve_events(&mut self) {
        let active = self.active();
        for o in std::mem::take(&mut self.logbook.open) {
            if !(self.graph.procs[o.needs_ready].ready && active == Some(o.target)) {
                self.logbook.open.push(o);
                continue;
            }
            let total_ms = o.since.elapsed().as_secs_f64() * 1000.0;
            // Only a handover the event caused (a restarted estimator may
            // leave the MPC flying without one).
            let handover_ms = self
                .swaps
                .handover_sent
                .get(&o.target)
                .filter(|t| **t >= o.since)
                .map(|t| t.elapsed().as_secs_f64() * 1000.0);
            let name = self.swaps.names.get(&o.target).map_or("?", |c| c.name());
            let e = &mut self.logbook.events[o.record];
            e.recovered = true;
            e.handover_ms = handover_ms;
            push_detail(
                e,
                format!(
                    "{name} #{} flying {total_ms:.0} ms after the event",
                    o.target
                ),
            );
        }
    }
}

fn push_detail(e: &mut EventRecord, text: String) {
    if !e.detail.is_empty() {
        e.detail.push_str("; ");
    }
    e.detail.push_str(&text);
}

/// The runs of ticks the plant's fallback flew, each as a "fallback" event:
/// from the controller before it to the one after it (nothing after it:
/// the flight ended in the fallback).
fn fallback_episodes(
    flight: &str,
    rows: &[TelemetryRow],
    names: &BTreeMap<u32, ControllerKind>,
) -> Vec<EventRecord> {
    let describe = |r: Option<&TelemetryRow>| {
        r.map_or(String::new(), |r| match names.get(&r.controller_id) {
            Some(c) => format!("attitude-mpc ({c} #{})", r.controller_id),
            None => r.controller.clone(),
        })
    };
    let mut episodes = Vec::new();
    let mut k = 0;
    while k < rows.len() {
        if rows[k].controller_id != FALLBACK_ID {
            k += 1;
            continue;
        }
        let start = k;
        while k < rows.len() && rows[k].controller_id == FALLBACK_ID {
            k += 1;
        }
        let (first, last) = (&rows[start], &rows[k - 1]);
        episodes.push(EventRecord {
            flight: flight.to_string(),
            at_s: first.t_s,
            kind: "fallback".into(),
            from: describe(start.checked_sub(1).map(|i| &rows[i])),
            to: describe(rows.get(k)),
            recovered: k < rows.len(),
            detail: format!(
                "fallback-pd flew ticks {}..={} ({} ticks)",
                first.tick,
                last.tick,
                k - start
            ),
            until_s: Some(last.t_s),
            ticks: Some((k - start) as u64),
            ..Default::default()
        });
    }
    episodes
}

/// Cumulative missed ticks at sim time `t` (0 before the first row).
fn missed_at(rows: &[TelemetryRow], t: f64) -> u64 {
    rows.iter()
        .take_while(|r| r.t_s <= t)
        .last()
        .map_or(0, |r| r.missed_ticks)
}
