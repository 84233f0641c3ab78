//! `quadmpc bench`: how fast each part is, on its own — one solve of each
//! controller (cold and warm), the FBL mapping, one plant step, horizon
//! scaling — and the process graph: one IPC hop between two processes, and
//! the circle flown in lock-step through the five service processes by the
//! launcher's own flight code (ticks/s, IPC share, each service's compute
//! and resident memory). Medians and p99, never single runs; the project's
//! speed targets are printed beside the values, never asserted.

use crate::flight::{self, FlightContext};
use crate::graph::Binaries;
use anyhow::{Context, Result, bail};
use quadmpc_control::AttitudeController;
use quadmpc_metrics::percentiles;
use quadmpc_model::{AttitudeCoefficients, Plant};
use shared_types::outputs::{
    BENCH_SCHEMA, BenchFlight, BenchQpSolves, BenchReport, BenchScaling, BenchService, BenchSolve,
    BenchTarget, Percentiles, rfc3339_utc,
};
use shared_types::scenario::{MpcSettings, NmpcMode, PlantModel, ReferenceTiming, Scenario};
use shared_types::{AttitudeCommand, ControllerKind, StateEstimate, VehicleParams, thesis};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::{Instant, SystemTime};

/// How many samples each measurement takes.
#[derive(Debug, Clone, Copy)]
pub struct Effort {
    pub solve_steps: usize,
    pub cold_samples: usize,
    pub micro_iterations: usize,
    pub ipc_round_trips: usize,
}

impl Effort {
    pub const FULL: Effort = Effort {
        solve_steps: 2000,
        cold_samples: 200,
        micro_iterations: 20_000,
        ipc_round_trips: 20_000,
    };
    pub const QUICK: Effort = Effort {
        solve_steps: 200,
        cold_samples: 20,
        micro_iterations: 2000,
        ipc_round_trips: 2000,
    };
}

/// A controller under test, with the mode label the schema wants.
struct Case {
    kind: ControllerKind,
    settings: MpcSettings,
    mode: &'static str,
}

fn cases(scenario: &Scenario) -> Vec<Case> {
    let thesis_attitude = |s: &MpcSettings| MpcSettings {
        ts_s: thesis::ATTITUDE_SETTINGS.ts_s,
        np: thesis::ATTITUDE_SETTINGS.np,
        nc: thesis::ATTITUDE_SETTINGS.nc,
        ..s.clone()
    };
    let mut out = Vec::new();
    for kind in ControllerKind::MPC {
        let tracking = scenario
            .controllers
            .get(kind)
            .expect("MPC settings")
            .clone();
        for settings in [thesis_attitude(&tracking), tracking] {
            if kind == ControllerKind::Nmpc {
                for (mode, label) in [(NmpcMode::Rti, "rti"), (NmpcMode::Converged, "converged")] {
                    out.push(Case {
                        kind,
                        settings: MpcSettings {
                            mode,
                            ..settings.clone()
                        },
                        mode: label,
                    });
                }
            } else {
                out.push(Case {
                    kind,
                    settings,
                    mode: "qp",
                });
            }
        }
    }
    out
}

/// Flies the attitude-only 1 rad step (plant in the loop, so the solver sees
/// the states and active constraints a real flight gives) and times every
/// controller step. Returns the per-step times (µs), iterations, and the
/// estimates met along the way (the cold-start sample points).
fn closed_loop_step(
    controller: &mut dyn AttitudeController,
    settings: &MpcSettings,
    vehicle: &VehicleParams,
    steps: usize,
) -> (Vec<f64>, Vec<f64>, Vec<StateEstimate>) {
    let mut plant = Plant::new(PlantModel::Thesis, vehicle, 0.001, true);
    let cmd = AttitudeCommand {
        thrust: vehicle.weight_n(),
        roll: 1.0,
        pitch: 1.0,
        yaw: 1.0,
        ..Default::default()
    };
    let mut applied = [vehicle.weight_n(), 0.0, 0.0, 0.0];
    let (mut times, mut iterations, mut states) = (
        Vec::with_capacity(steps),
        Vec::with_capacity(steps),
        Vec::with_capacity(steps),
    );
    for _ in 0..steps {
        let s = plant.state();
        let est = StateEstimate {
            attitude: s.attitude,
            euler_rates: s.euler_rates,
            position: s.position,
            velocity: s.velocity,
            applied,
            ..Default::default()
        };
        let t0 = Instant::now();
        let out = controller.step(&cmd, &est);
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        iterations.push(f64::from(out.iterations));
        states.push(est);
        applied = plant.advance(out.u, settings.ts_s);
    }
    (times, iterations, states)
}

fn build(case: &Case, scenario: &Scenario) -> Result<Box<dyn AttitudeController>> {
    Ok(quadmpc_control::build(
        case.kind,
        &case.settings,
        &scenario.controllers.fallback,
        &scenario.vehicle,
    )?)
}

/// The QP solves `f` makes with `ctrl`, by method.
fn counting_qp_solves<R>(
    ctrl: &mut dyn AttitudeController,
    f: impl FnOnce(&mut dyn AttitudeController) -> R,
) -> (R, BenchQpSolves) {
    let before = ctrl.qp_solves();
    let r = f(ctrl);
    let n = ctrl.qp_solves() - before;
    (
        r,
        BenchQpSolves {
            unconstrained: n.unconstrained,
            active_set: n.active_set,
            interior_point: n.interior_point,
        },
    )
}

pub fn solves(scenario: &Scenario, effort: Effort) -> Result<Vec<BenchSolve>> {
    let mut rows = Vec::new();
    for case in cases(scenario) {
        let mut ctrl = build(&case, scenario)?;
        let ((times, iterations, states), warm_qps) = counting_qp_solves(ctrl.as_mut(), |c| {
            closed_loop_step(c, &case.settings, &scenario.vehicle, effort.solve_steps)
        });
        let row = |warm: bool, times: &[f64], iterations: &[f64], qp_solves| BenchSolve {
            controller: case.kind.name().to_string(),
            ts_s: case.settings.ts_s,
            np: case.settings.np,
            nc: case.settings.nc,
            mode: case.mode.to_string(),
            warm,
            solve_us: percentiles(times),
            iterations_median: percentiles(iterations).median,
            samples: times.len(),
            qp_solves,
        };
        rows.push(row(true, &times, &iterations, warm_qps));
        // Cold: a fresh controller (no warm start, no previous plan) at states of the flight.
        let stride = (states.len() / effort.cold_samples.max(1)).max(1);
        let cmd = AttitudeCommand {
            thrust: scenario.vehicle.weight_n(),
            roll: 1.0,
            pitch: 1.0,
            yaw: 1.0,
            ..Default::default()
        };
        let (mut cold_t, mut cold_it) = (Vec::new(), Vec::new());
        let mut cold_qps = BenchQpSolves::default();
        for est in states.iter().step_by(stride) {
            let mut fresh = build(&case, scenario)?;
            let t0 = Instant::now();
            let (out, qps) = counting_qp_solves(fresh.as_mut(), |c| c.step(&cmd, est));
            cold_t.push(t0.elapsed().as_secs_f64() * 1e6);
            cold_it.push(f64::from(out.iterations));
            cold_qps += qps;
        }
        rows.push(row(false, &cold_t, &cold_it, cold_qps));
    }
    Ok(rows)
}

pub fn horizon_scaling(
    scenario: &Scenario,
    effort: Effort,
) -> Result<(Vec<BenchScaling>, BTreeMap<String, f64>)> {
    let mut rows = Vec::new();
    let mut order = BTreeMap::new();
    for (kind, mode, label) in [
        (ControllerKind::Lmpc, NmpcMode::Rti, "qp"),
        (ControllerKind::Nmpc, NmpcMode::Rti, "rti"),
    ] {
        let base = scenario
            .controllers
            .get(kind)
            .expect("MPC settings")
            .clone();
        let mut points = Vec::new();
        for np in [10u32, 20, 30, 40, 60] {
            let case = Case {
                kind,
                settings: MpcSettings {
                    np,
                    nc: base.nc.min(np),
                    mode,
                    ..base.clone()
                },
                mode: label,
            };
            let mut ctrl = build(&case, scenario)?;
            let (times, _, _) = closed_loop_step(
                ctrl.as_mut(),
                &case.settings,
                &scenario.vehicle,
                effort.solve_steps / 2,
            );
            let p = percentiles(&times);
            points.push((f64::from(np).ln(), p.median.ln()));
            rows.push(BenchScaling {
                controller: kind.name().to_string(),
                mode: label.to_string(),
                np,
                solve_us: p,
            });
        }
        order.insert(format!("{}/{label}", kind.name()), slope(&points));
    }
    Ok((rows, order))
}

/// Least-squares slope of y over x.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let num: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = points.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    num / den
}

fn time_ns(iterations: usize, mut f: impl FnMut()) -> Percentiles {
    let mut samples = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let t0 = Instant::now();
        f();
        samples.push(t0.elapsed().as_nanos() as f64);
    }
    percentiles(&samples)
}

pub fn fbl_mapping(vehicle: &VehicleParams, effort: Effort) -> Percentiles {
    let c = AttitudeCoefficients::new(vehicle);
    let mut k = 0.0_f64;
    time_ns(effort.micro_iterations, || {
        k += 1e-6;
        std::hint::black_box(quadmpc_control::fbl::fbl_torques(
            &c,
            std::hint::black_box([1.0, -2.0, 0.5]),
            [0.3 + k, -0.2, 0.1],
        ));
    })
}

pub fn plant_step(vehicle: &VehicleParams, effort: Effort) -> Percentiles {
    let mut plant = Plant::new(PlantModel::Thesis, vehicle, 0.001, false);
    let u = [vehicle.weight_n() * 1.01, 0.01, -0.01, 0.001];
    time_ns(effort.micro_iterations, || {
        std::hint::black_box(plant.advance(u, 0.001));
    })
}

/// The circle of `scenarios/circle.toml`, flown by the bench: its first
/// experiment, LMPC only, for the thesis's full reference length (43 s,
/// docs/thesis.md), in lock-step.
const CIRCLE_TOML: &str = include_str!("../../scenarios/circle.toml");

/// The bench's flight: `scenarios/circle.toml` cut to LMPC and the full
/// reference length. Returns the scenario text, parsed scenario and what changed.
fn circle_scenario() -> Result<(String, Scenario, String)> {
    let mut doc: toml_edit::DocumentMut = CIRCLE_TOML
        .parse()
        .context("scenarios/circle.toml is not TOML")?;
    let duration = ReferenceTiming::default().duration_s;
    doc["reference"]["duration_s"] = toml_edit::value(duration);
    doc["graph"]["mode"] = toml_edit::value("lock-step");
    doc["graph"]["parallel_flights"] = toml_edit::value(1);
    let experiments = doc["experiments"]
        .as_array_of_tables_mut()
        .context("scenarios/circle.toml has no [[experiments]]")?;
    experiments.retain(|e| e.get("kind").and_then(|k| k.as_str()) == Some("tracking"));
    while experiments.len() > 1 {
        experiments.remove(1);
    }
    let first = experiments
        .get_mut(0)
        .context("scenarios/circle.toml has no tracking experiment")?;
    first["controllers"] = toml_edit::value(toml_edit::Array::from_iter(["lmpc"]));
    let text = doc.to_string();
    let scenario = Scenario::parse(&text)
        .map_err(|e| anyhow::anyhow!("bench flight from scenarios/circle.toml: {e}"))?;
    let source = format!(
        "scenarios/circle.toml, first tracking experiment, lmpc only, reference.duration_s = {duration}, lock-step"
    );
    Ok((text, scenario, source))
}

/// Flies the circle through the five service processes with the
/// launcher's flight code, in a namespace of this process that is removed
/// afterwards (and swept by a later run if this process is killed).
pub fn graph_flight(bins: &Binaries) -> Result<BenchFlight> {
    let (text, scenario, source) = circle_scenario()?;
    let flights = scenario.flights();
    let [plan] = flights.as_slice() else {
        bail!(
            "the bench flight should be one flight, got {}",
            flights.len()
        );
    };
    let dir = std::env::temp_dir().join(format!("quadmpc-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let result = fly_in(&dir, &text, &scenario, plan, bins, source);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn fly_in(
    dir: &Path,
    text: &str,
    scenario: &Scenario,
    plan: &shared_types::scenario::FlightPlan,
    bins: &Binaries,
    source: String,
) -> Result<BenchFlight> {
    std::fs::create_dir_all(dir.join("telemetry"))?;
    let scenario_file = dir.join("scenario.toml");
    std::fs::write(&scenario_file, text)
        .with_context(|| format!("cannot write {}", scenario_file.display()))?;
    let namespace = format!("q{}rbench", std::process::id());
    let progress = indicatif::ProgressBar::hidden();
    let cancel = AtomicBool::new(false);
    let ctx = FlightContext {
        plan,
        run_dir: dir,
        namespace: &namespace,
        bins,
        progress: &progress,
        mode: "lock-step",
        started: &rfc3339_utc(SystemTime::now()),
        cancel: &cancel,
        cpu: crate::placement::Placer::new(
            crate::placement::decide(&scenario.graph, false).policy,
        )?
        .place(),
        checkpoint: &|_| {},
    };
    let o = flight::fly(&ctx)?;
    if o.interrupted || o.fatal || o.diverged || o.rows.len() as u64 != plan.ticks() {
        bail!(
            "the bench flight did not fly through ({} of {} ticks){}",
            o.rows.len(),
            plan.ticks(),
            o.diagnosis
                .as_deref()
                .map_or(String::new(), |d| format!(": {d}"))
        );
    }
    if !o.leftovers.is_empty() {
        bail!(
            "the bench flight left shared memory behind: {:?}",
            o.leftovers
        );
    }
    let ticks = o.rows.len() as u64;
    let wall_s = ticks as f64 / o.services.ticks_per_s;
    let tick_us = wall_s * 1e6 / ticks as f64;
    let critical_compute_us = o
        .rows
        .iter()
        .map(shared_types::graph::critical_path_us)
        .sum::<f64>()
        / ticks as f64;
    let services = o
        .services
        .services
        .iter()
        .map(|(label, m)| {
            let mem = o.memory.get(label).copied().unwrap_or_default();
            (
                label.clone(),
                BenchService {
                    compute_us: m.compute_us,
                    peak_rss_kib: mem.peak_kib,
                    rss_kib: mem.now_kib,
                },
            )
        })
        .collect();
    Ok(BenchFlight {
        source,
        flight: plan.name.clone(),
        ticks,
        sim_s: plan.duration_s,
        wall_s,
        total_wall_s: o.wall_s,
        ticks_per_s: o.services.ticks_per_s,
        realtime_factor: plan.duration_s / wall_s,
        tick_us,
        critical_compute_us,
        ipc_share: (tick_us - critical_compute_us) / tick_us,
        services,
    })
}

/// The hidden subcommand the bench starts as the echo side of the IPC hop.
pub const ECHO_SUBCOMMAND: &str = "ipc-echo";

/// One IPC hop with this thread on the first allowed CPU and the echo side
/// (this executable's [`ECHO_SUBCOMMAND`]) on the same CPU, or on the second
/// if `across`; `None` when there is no second CPU.
pub fn ipc_hop(round_trips: usize, across: bool) -> Result<Option<Vec<f64>>> {
    let exe = std::env::current_exe().context("cannot find the quadmpc executable")?;
    let cpus = quadmpc_services::cpu::allowed()?;
    let (Some(&here), Some(&there)) = (cpus.first(), cpus.get(usize::from(across))) else {
        return Ok(None);
    };
    let namespace = format!("q{}rhop", std::process::id());
    quadmpc_services::cpu::on_cpu(here, || {
        quadmpc_services::hop::measure(&namespace, round_trips, |ns| {
            let mut cmd = Command::new(&exe);
            cmd.args([ECHO_SUBCOMMAND, "--namespace", ns])
                .stdin(Stdio::null())
                .stdout(Stdio::null());
            quadmpc_services::cpu::pin(&mut cmd, there);
            cmd.spawn()
                .with_context(|| format!("cannot start {} {ECHO_SUBCOMMAND}", exe.display()))
        })
    })?
    .map(Some)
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

/// Prints the report as a table.
pub fn print_table(r: &BenchReport) {
    crate::say!(
        "load average (1 min) {:.2} before, {:.2} after",
        r.load_average[0],
        r.load_average[1]
    );
    crate::say!(
        "\none solve per controller (µs; warm = closed loop with warm start, cold = fresh controller)"
    );
    crate::say!(
        "{:<10} {:>6} {:>4} {:>4} {:>10} {:>5} {:>10} {:>10} {:>10} {:>6}  QPs: free / active set / clarabel",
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
            "{:<10} {:>6} {:>4} {:>4} {:>10} {:>5} {:>10.1} {:>10.1} {:>10.1} {:>6.1}  {} / {} / {}",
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
    if let Some(f) = &r.flight {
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
    if let Some(e) = &r.process_graph_error {
        crate::say!("\nprocess graph: not measured: {e}");
    }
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

/// Every measurement; `graph` adds the IPC hop and the process-graph flight.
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
    if graph {
        let measured = ipc_hop(effort.ipc_round_trips, false).and_then(|one| {
            let two = ipc_hop(effort.ipc_round_trips, true)?;
            r.ipc_hop_samples = one.as_ref().map_or(0, Vec::len);
            r.ipc_hop_us = one.as_deref().map(percentiles);
            r.ipc_hop_two_cpus_us = two.as_deref().map(percentiles);
            graph_flight(&Binaries::locate()?)
        });
        match measured {
            Ok(f) => r.flight = Some(f),
            Err(e) => r.process_graph_error = Some(format!("{e:#}")),
        }
    }
    r.load_average = [load_before, load_average()];
    r.targets = targets(&r);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_recovers_a_power_law() {
        let pts: Vec<(f64, f64)> = [10.0f64, 20.0, 40.0]
            .iter()
            .map(|n| (n.ln(), (3.0 * n.powf(1.5)).ln()))
            .collect();
        assert!((slope(&pts) - 1.5).abs() < 1e-12);
    }

    #[test]
    fn every_solve_row_counts_the_qps_its_samples_solved() {
        let (scenario, _) = crate::scenario_file::load(None).unwrap();
        let rows = solves(&scenario, Effort::QUICK).unwrap();
        for r in &rows {
            let q = r.qp_solves;
            let total = q.unconstrained + q.active_set + q.interior_point;
            let what = format!("{} {} warm {}: {q:?}", r.controller, r.ts_s, r.warm);
            // One QP a step at least (the NMPC's converged mode may take more).
            assert!(total >= r.samples as u64, "{what}");
            // The 1 rad step saturates the LMPC's torques on its first steps.
            if r.controller == "lmpc" && r.warm {
                assert!(q.active_set > 0, "{what}");
            }
        }
    }
}
