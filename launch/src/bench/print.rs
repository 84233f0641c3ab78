//! `quadmpc bench` as a table.

use shared_types::outputs::{BenchFlight, BenchReport};

/// Prints the report as a table.
pub fn print_table(r: &BenchReport) {
    crate::say!(
        "load average (1 min) {:.2} before, {:.2} after",
        r.load_average[0],
        r.load_average[1]
    );
    solves(r);
    unit_costs(r);
    sweeps(r);
    if let Some(f) = &r.flight {
        flight(f);
    }
    if let Some(e) = &r.process_graph_error {
        crate::say!("\nprocess graph: not measured: {e}");
    }
    targets(r);
}

fn sweeps(r: &BenchReport) {
    if r.sweeps.is_empty() {
        return;
    }
    crate::say!("\nin-process sweep (scenarios/circle-sweep.toml, one controller, every CPU)");
    crate::say!(
        "{:<10} {:>8} {:>8} {:>5} {:>8} {:>10} {:>14} {:>16}",
        "controller",
        "flight s",
        "flights",
        "jobs",
        "wall s",
        "flights/s",
        "per core",
        "10 000 flights s"
    );
    for s in &r.sweeps {
        crate::say!(
            "{:<10} {:>8.0} {:>8} {:>5} {:>8.1} {:>10.1} {:>14.1} {:>16.0}",
            s.controller,
            s.flight_s,
            s.flights,
            s.jobs,
            s.wall_s,
            s.flights_per_s,
            s.flights_per_s_per_core,
            s.ten_thousand_flights_s
        );
    }
}

fn solves(r: &BenchReport) {
    crate::say!(
        "\none solve per controller (µs; warm = closed loop with warm start, cold = fresh controller)"
    );
    crate::say!(
        "{:<10} {:>6} {:>4} {:>4} {:>16} {:>5} {:>10} {:>10} {:>10} {:>6}  QPs: free / active set / clarabel",
        "controller",
        "ts_s",
        "np",
        "nc",
        "mode",
        "warm",
        "median",
        "p99",
        "max",
        "iters"
    );
    for s in &r.solves {
        crate::say!(
            "{:<10} {:>6} {:>4} {:>4} {:>16} {:>5} {:>10.1} {:>10.1} {:>10.1} {:>6.1}  {} / {} / {}",
            s.controller,
            s.ts_s,
            s.np,
            s.nc,
            s.mode,
            s.warm,
            s.solve_us.median,
            s.solve_us.p99,
            s.solve_us.max,
            s.iterations_median,
            s.qp_solves.unconstrained,
            s.qp_solves.active_set,
            s.qp_solves.interior_point
        );
    }
    crate::say!("\nhorizon scaling (warm, µs median)");
    for s in &r.horizon_scaling {
        crate::say!(
            "{:<10} {:>10} np {:>3}: {:>10.1}",
            s.controller,
            s.mode,
            s.np,
            s.solve_us.median
        );
    }
    for (k, v) in &r.horizon_order {
        crate::say!("  {k}: solve time grows as Np^{v:.2}");
    }
}

/// The FBL map, a plant step, the IPC hop.
fn unit_costs(r: &BenchReport) {
    crate::say!(
        "\nFBL mapping: median {:.0} ns, p99 {:.0} ns",
        r.fbl_mapping_ns.median,
        r.fbl_mapping_ns.p99
    );
    crate::say!(
        "plant RK4 step (1 ms): median {:.0} ns, p99 {:.0} ns",
        r.plant_rk4_step_ns.median,
        r.plant_rk4_step_ns.p99
    );
    for (h, cpus) in [
        (&r.ipc_hop_us, "one CPU"),
        (&r.ipc_hop_two_cpus_us, "two CPUs"),
    ] {
        if let Some(h) = h {
            crate::say!(
                "IPC hop (publish → event → receive between two processes on {cpus}, half a round trip, {} trips): median {:.1} µs, p99 {:.1} µs, max {:.1} µs",
                r.ipc_hop_samples,
                h.median,
                h.p99,
                h.max
            );
        }
    }
}

fn flight(f: &BenchFlight) {
    crate::say!("\nprocess graph: {} ({})", f.flight, f.source);
    crate::say!(
        "  {} ticks, {:.1} s simulated in {:.2} s wall ({:.0} ticks/s, {:.1}× real time; {:.2} s with start-up and shutdown)",
        f.ticks,
        f.sim_s,
        f.wall_s,
        f.ticks_per_s,
        f.realtime_factor,
        f.total_wall_s
    );
    crate::say!(
        "  per tick (mean): round trip {:.1} µs, compute on the critical path {:.1} µs, IPC share {:.1} %",
        f.tick_us,
        f.critical_compute_us,
        100.0 * f.ipc_share
    );
    crate::say!(
        "  {:<13} {:>12} {:>12} {:>14} {:>10}",
        "service",
        "compute med",
        "compute p99",
        "peak RSS KiB",
        "RSS KiB"
    );
    for (svc, s) in &f.services {
        crate::say!(
            "  {svc:<13} {:>10.1}µs {:>10.1}µs {:>14} {:>10}",
            s.compute_us.median,
            s.compute_us.p99,
            s.peak_rss_kib,
            s.rss_kib
        );
    }
}

fn targets(r: &BenchReport) {
    crate::say!("\ntargets (a shared machine: read with the load average)");
    for t in &r.targets {
        crate::say!(
            "  {:<44} {:>24}  measured {:>16}  {}",
            t.what,
            t.target,
            t.measured,
            if t.met { "met" } else { "NOT MET" }
        );
    }
}
