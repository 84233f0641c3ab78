//! Per-service compute time and the run's events (swaps, faults).

use super::{table_head, table_row};
use quadmpc_metrics::format::{MISSING, num, or_missing, pct, percentiles};
use shared_types::ServiceKind;
use shared_types::outputs::{EventRecord, FlightServices};
use std::fmt::Write as _;

pub(super) fn services_section(s: &mut String, flights: &[FlightServices]) {
    if flights.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Per-service compute time\n");
    let _ = writeln!(
        s,
        "Each service measures its own compute time per message (µs, median / p99 / max); \
         `ticks/s` is the graph's throughput, `IPC share` the part of a tick not spent computing in a service.\n"
    );
    let mut columns = vec!["flight"];
    columns.extend(ServiceKind::ALL.map(ServiceKind::name));
    columns.extend(["ticks/s", "IPC share"]);
    table_head(s, &columns);
    for f in flights {
        let mut cells = vec![f.flight.clone()];
        cells.extend(ServiceKind::ALL.map(|k| {
            f.services
                .get(k.name())
                .map_or_else(|| MISSING.into(), |sv| percentiles(&sv.compute_us))
        }));
        cells.extend([num(f.ticks_per_s), pct(f.ipc_share)]);
        table_row(s, &cells);
    }
    let _ = writeln!(s);
}

pub(super) fn events_section(s: &mut String, events: &[EventRecord]) {
    if events.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Events\n");
    table_head(
        s,
        &[
            "flight",
            "at (s)",
            "kind",
            "from",
            "to",
            "missed ticks",
            "recovered",
            "handover (ms)",
            "detail",
        ],
    );
    for e in events {
        table_row(
            s,
            &[
                e.flight.clone(),
                num(e.at_s),
                e.kind.clone(),
                e.from.clone(),
                e.to.clone(),
                e.missed_ticks.to_string(),
                (if e.recovered { "yes" } else { "no" }).into(),
                or_missing(e.handover_ms),
                e.detail.clone(),
            ],
        );
    }
    let _ = writeln!(s);
}
