//! `quadmpc bench`: how fast each part is, on its own — one solve of each
//! controller (cold and warm), the FBL mapping, one plant step, horizon
//! scaling — and the process graph: one IPC hop between two processes, and
//! the circle flown in lock-step through the five service processes by the
//! launcher's own flight code (ticks/s, IPC share, each service's compute
//! and resident memory), and that flight with and without its recording.
//! Medians and p99, never single runs; the project's speed targets are
//! printed beside the values, never asserted.

mod print;
mod process_graph;
mod solves;
mod sweeps;

pub use print::print_table;
pub use process_graph::{RecordingOverhead, graph_flight, ipc_hop, recording_overhead};
pub use solves::{fbl_mapping, horizon_scaling, plant_step, solves};
pub use sweeps::sweep_rate;

use crate::graph::Binaries;
use anyhow::Result;
use quadmpc_metrics::percentiles;
use shared_types::outputs::{BENCH_SCHEMA, BenchReport, BenchTarget};
use shared_types::scenario::Scenario;
use shared_types::thesis;

/// How many samples each measurement takes.
#[derive(Debug, Clone, Copy)]
pub struct Effort {
    pub solve_steps: usize,
    pub cold_samples: usize,
    pub micro_iterations: usize,
    pub ipc_round_trips: usize,
    /// Samples of the sweep rate, LMPC and NMPC.
    pub sweep_samples: [u32; 2],
    /// Flights of the circle with and without recording, each.
    pub recording_pairs: usize,
}

impl Effort {
    pub const FULL: Effort = Effort {
        solve_steps: 2000,
        cold_samples: 200,
        micro_iterations: 20_000,
        ipc_round_trips: 20_000,
        sweep_samples: [400, 100],
        recording_pairs: 5,
    };
    pub const QUICK: Effort = Effort {
        solve_steps: 200,
        cold_samples: 20,
        micro_iterations: 2000,
        ipc_round_trips: 2000,
        sweep_samples: [40, 10],
        recording_pairs: 1,
    };
}

/// 1-minute load average (0 where `/proc/loadavg` is missing).
fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|t| t.split_whitespace().next()?.parse().ok())
        .unwrap_or(0.0)
}

/// The project's speed targets (docs/performance.md) beside the measured
/// values.
fn targets(r: &BenchReport) -> Vec<BenchTarget> {
    let mut out = Vec::new();
    let mut add = |what: String, target: String, measured: String, met: bool| {
        out.push(BenchTarget {
            what,
            target,
            measured,
            met,
        })
    };
    // At the tracking settings: the thesis's attitude tests sample slower.
    let solve = |controller: &str, mode: &str| {
        r.solves.iter().find(|s| {
            s.warm
                && s.controller == controller
                && s.mode == mode
                && s.ts_s < thesis::ATTITUDE_SETTINGS.ts_s - 1e-9
        })
    };
    if let Some(s) = solve("lmpc", "qp") {
        add(
            format!("LMPC solve p99 (Np {}, Ts {} s)", s.np, s.ts_s),
            "≤ 50 µs".into(),
            format!("{:.1} µs", s.solve_us.p99),
            s.solve_us.p99 <= 50.0,
        );
    }
    if let Some(s) = solve("nmpc", "rti") {
        add(
            format!("NMPC RTI p99 (Np {}, Ts {} s)", s.np, s.ts_s),
            "≤ 500 µs".into(),
            format!("{:.1} µs", s.solve_us.p99),
            s.solve_us.p99 <= 500.0,
        );
    }
    if let Some(s) = solve("nmpc", "converged") {
        add(
            format!("NMPC converged median (Np {}, Ts {} s)", s.np, s.ts_s),
            "≤ 2000 µs".into(),
            format!("{:.1} µs", s.solve_us.median),
            s.solve_us.median <= 2000.0,
        );
    }
    for (s, limit_s) in r.sweeps.iter().zip([300.0, 600.0]) {
        add(
            format!(
                "10 000 flights of the {:.0} s circle, {}, in-process sweep",
                s.flight_s, s.controller
            ),
            format!("≤ {limit_s:.0} s"),
            format!(
                "{:.0} s at {:.1} flights/s ({:.1} per core)",
                s.ten_thousand_flights_s, s.flights_per_s, s.flights_per_s_per_core
            ),
            s.ten_thousand_flights_s <= limit_s,
        );
    }
    if let Some(f) = &r.flight {
        add(
            format!("lock-step circle, {:.0} s, lmpc, wall", f.sim_s),
            "≤ 2 s (≥ 20× real time)".into(),
            format!("{:.2} s ({:.1}×)", f.wall_s, f.realtime_factor),
            f.wall_s <= 2.0,
        );
        add(
            "IPC share of a tick".into(),
            "≤ 10 %".into(),
            format!("{:.1} %", 100.0 * f.ipc_share),
            f.ipc_share <= 0.10,
        );
    }
    out
}

/// What recording costs a lock-step flight (docs/performance.md,
/// 'Recording'), every figure in the target's words.
fn recording_target(o: &RecordingOverhead) -> BenchTarget {
    let limit = 1.10;
    BenchTarget {
        what: "lock-step flight with recording, wall".into(),
        target: format!("≤ {limit:.2} × without"),
        measured: format!(
            "{:.3}× (median {:.2} s vs {:.2} s, loop {:.2} s vs {:.2} s, {} of each; MCAP {:.1} MB a flight, {:.0} B a tick, {} lost)",
            o.ratio(),
            o.with_s,
            o.without_s,
            o.loop_with_s,
            o.loop_without_s,
            o.flights,
            o.mcap_bytes as f64 / 1e6,
            o.mcap_bytes as f64 / o.ticks as f64,
            o.lost_messages
        ),
        met: o.ratio() <= limit,
    }
}

/// Every measurement; `graph` adds the IPC hop and the process-graph
/// flights.
pub fn report(scenario: &Scenario, effort: Effort, graph: bool) -> Result<BenchReport> {
    let load_before = load_average();
    let solves = solves(scenario, effort)?;
    let (horizon_scaling, horizon_order) = horizon_scaling(scenario, effort)?;
    let mut r = BenchReport {
        schema: BENCH_SCHEMA.to_string(),
        solves,
        horizon_scaling,
        horizon_order,
        fbl_mapping_ns: fbl_mapping(&scenario.vehicle, effort),
        plant_rk4_step_ns: plant_step(&scenario.vehicle, effort),
        ..Default::default()
    };
    for (controller, samples) in ["lmpc", "nmpc"].into_iter().zip(effort.sweep_samples) {
        r.sweeps.push(sweep_rate(controller, samples)?);
    }
    let mut overhead = None;
    if graph {
        let measured = ipc_hop(effort.ipc_round_trips, false).and_then(|one| {
            let two = ipc_hop(effort.ipc_round_trips, true)?;
            r.ipc_hop_samples = one.as_ref().map_or(0, Vec::len);
            r.ipc_hop_us = one.as_deref().map(percentiles);
            r.ipc_hop_two_cpus_us = two.as_deref().map(percentiles);
            let bins = Binaries::locate()?;
            r.flight = Some(graph_flight(&bins)?);
            recording_overhead(&bins, effort.recording_pairs)
        });
        match measured {
            Ok(o) => overhead = Some(o),
            Err(e) => r.process_graph_error = Some(format!("{e:#}")),
        }
    }
    r.load_average = [load_before, load_average()];
    r.targets = targets(&r);
    r.targets.extend(overhead.as_ref().map(recording_target));
    Ok(r)
}

/// `quadmpc bench`.
pub fn main(scenario: Option<&std::path::Path>, json: bool, quick: bool) -> Result<()> {
    let (scenario, _) = crate::scenario_file::load(scenario)?;
    let effort = if quick { Effort::QUICK } else { Effort::FULL };
    let report = report(&scenario, effort, true)?;
    if json {
        crate::say!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}
