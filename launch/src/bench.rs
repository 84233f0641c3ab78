//! `quadmpc bench`: how fast each part is, on its own — one solve of each
//! controller (cold and warm), the FBL mapping, one plant step, horizon
//! scaling; the process-graph parts (IPC hop, whole flight, resident memory)
//! come from the process graph. Medians and p99, never single runs.

use anyhow::Result;
use quadmpc_control::AttitudeController;
use quadmpc_metrics::percentiles;
use quadmpc_model::{AttitudeCoefficients, Plant};
use serde::Serialize;
use shared_types::outputs::{BENCH_SCHEMA, Percentiles};
use shared_types::scenario::{MpcSettings, NmpcMode, PlantModel, Scenario};
use shared_types::{AttitudeCommand, ControllerKind, StateEstimate, VehicleParams};
use std::collections::BTreeMap;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct SolveRow {
    pub controller: String,
    pub ts_s: f64,
    pub np: u32,
    pub nc: u32,
    /// "qp" (LMPC, FBL+LMPC), "rti" or "converged" (NMPC).
    pub mode: String,
    pub warm: bool,
    pub solve_us: Percentiles,
    pub iterations_median: f64,
    pub samples: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct ScalingRow {
    pub controller: String,
    pub mode: String,
    pub np: u32,
    pub solve_us: Percentiles,
}

#[derive(Debug, Clone, Serialize, Default)]
pub struct FlightRow {
    pub trajectory: String,
    pub controller: String,
    pub sim_s: f64,
    pub wall_s: f64,
    pub realtime_factor: f64,
    pub ipc_share: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub schema: &'static str,
    pub solves: Vec<SolveRow>,
    pub horizon_scaling: Vec<ScalingRow>,
    /// Fitted exponent k of solve time ∝ Np^k per controller/mode.
    pub horizon_order: BTreeMap<String, f64>,
    pub fbl_mapping_ns: Percentiles,
    pub plant_rk4_step_ns: Percentiles,
    pub ipc_hop_us: Percentiles,
    pub flight: FlightRow,
    pub services_rss_kib: BTreeMap<String, u64>,
}

/// How many samples each measurement takes.
#[derive(Debug, Clone, Copy)]
pub struct Effort {
    pub solve_steps: usize,
    pub cold_samples: usize,
    pub micro_iterations: usize,
}

impl Effort {
    pub const FULL: Effort = Effort {
        solve_steps: 2000,
        cold_samples: 200,
        micro_iterations: 20_000,
    };
    pub const QUICK: Effort = Effort {
        solve_steps: 200,
        cold_samples: 20,
        micro_iterations: 2000,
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
        ts_s: 0.1,
        np: 20,
        nc: 3,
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

pub fn solves(scenario: &Scenario, effort: Effort) -> Result<Vec<SolveRow>> {
    let mut rows = Vec::new();
    for case in cases(scenario) {
        let mut ctrl = build(&case, scenario)?;
        let (times, iterations, states) = closed_loop_step(
            ctrl.as_mut(),
            &case.settings,
            &scenario.vehicle,
            effort.solve_steps,
        );
        let row = |warm: bool, times: &[f64], iterations: &[f64]| SolveRow {
            controller: case.kind.name().to_string(),
            ts_s: case.settings.ts_s,
            np: case.settings.np,
            nc: case.settings.nc,
            mode: case.mode.to_string(),
            warm,
            solve_us: percentiles(times),
            iterations_median: percentiles(iterations).median,
            samples: times.len(),
        };
        rows.push(row(true, &times, &iterations));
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
        for est in states.iter().step_by(stride) {
            let mut fresh = build(&case, scenario)?;
            let t0 = Instant::now();
            let out = fresh.step(&cmd, est);
            cold_t.push(t0.elapsed().as_secs_f64() * 1e6);
            cold_it.push(f64::from(out.iterations));
        }
        rows.push(row(false, &cold_t, &cold_it));
    }
    Ok(rows)
}

pub fn horizon_scaling(
    scenario: &Scenario,
    effort: Effort,
) -> Result<(Vec<ScalingRow>, BTreeMap<String, f64>)> {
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
            rows.push(ScalingRow {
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

/// Prints the report as a table.
pub fn print_table(r: &BenchReport) {
    println!(
        "one solve per controller (µs; warm = closed loop with warm start, cold = fresh controller)"
    );
    println!(
        "{:<10} {:>6} {:>4} {:>4} {:>10} {:>5} {:>10} {:>10} {:>10} {:>6}",
        "controller", "ts_s", "np", "nc", "mode", "warm", "median", "p99", "max", "iters"
    );
    for s in &r.solves {
        println!(
            "{:<10} {:>6} {:>4} {:>4} {:>10} {:>5} {:>10.1} {:>10.1} {:>10.1} {:>6.1}",
            s.controller,
            s.ts_s,
            s.np,
            s.nc,
            s.mode,
            s.warm,
            s.solve_us.median,
            s.solve_us.p99,
            s.solve_us.max,
            s.iterations_median
        );
    }
    println!("\nhorizon scaling (warm, µs median)");
    for s in &r.horizon_scaling {
        println!(
            "{:<10} {:>10} np {:>3}: {:>10.1}",
            s.controller, s.mode, s.np, s.solve_us.median
        );
    }
    for (k, v) in &r.horizon_order {
        println!("  {k}: solve time grows as Np^{v:.2}");
    }
    println!(
        "\nFBL mapping: median {:.0} ns, p99 {:.0} ns",
        r.fbl_mapping_ns.median, r.fbl_mapping_ns.p99
    );
    println!(
        "plant RK4 step (1 ms): median {:.0} ns, p99 {:.0} ns",
        r.plant_rk4_step_ns.median, r.plant_rk4_step_ns.p99
    );
    // The process-graph rows are not measured by this version: say so
    // rather than print zeros that read like results.
    if r.ipc_hop_us.max > 0.0 {
        println!(
            "IPC hop (publish → event → receive, two processes): median {:.1} µs, p99 {:.1} µs, max {:.1} µs",
            r.ipc_hop_us.median, r.ipc_hop_us.p99, r.ipc_hop_us.max
        );
    } else {
        println!(
            "IPC hop: not measured by `quadmpc bench` yet (a process-graph run's metrics.json has ticks/s and the IPC share per flight)"
        );
    }
    let f = &r.flight;
    if f.wall_s > 0.0 {
        println!(
            "lock-step flight {} with {}: {:.1} s simulated in {:.2} s wall ({:.1}× real time), IPC share {:.1} %",
            f.trajectory,
            f.controller,
            f.sim_s,
            f.wall_s,
            f.realtime_factor,
            100.0 * f.ipc_share
        );
    }
    for (svc, kib) in &r.services_rss_kib {
        println!("  {svc:<13} peak RSS {kib} KiB");
    }
}

pub fn report(scenario: &Scenario, effort: Effort) -> Result<BenchReport> {
    let solves = solves(scenario, effort)?;
    let (horizon_scaling, horizon_order) = horizon_scaling(scenario, effort)?;
    Ok(BenchReport {
        schema: BENCH_SCHEMA,
        solves,
        horizon_scaling,
        horizon_order,
        fbl_mapping_ns: fbl_mapping(&scenario.vehicle, effort),
        plant_rk4_step_ns: plant_step(&scenario.vehicle, effort),
        ipc_hop_us: Percentiles::default(),
        flight: FlightRow::default(),
        services_rss_kib: BTreeMap::new(),
    })
}

/// `quadmpc bench`.
pub fn main(scenario: Option<&std::path::Path>, json: bool, quick: bool) -> Result<()> {
    let (scenario, _) = crate::scenario_file::load(scenario)?;
    let effort = if quick { Effort::QUICK } else { Effort::FULL };
    let report = report(&scenario, effort)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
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
}
