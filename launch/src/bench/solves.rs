//! Solve times of each controller, horizon scaling, the FBL map and a plant step.

use super::Effort;
use anyhow::Result;
use quadmpc_control::AttitudeController;
use quadmpc_metrics::percentiles;
use quadmpc_model::{AttitudeCoefficients, Plant};
use shared_types::outputs::{BenchQpSolves, BenchScaling, BenchSolve, Percentiles};
use shared_types::scenario::{
    MpcSettings, NmpcMode, NmpcPrediction, PlantModel, RotorLimits, Scenario,
};
use shared_types::{AttitudeCommand, ControllerKind, StateEstimate, VehicleParams, thesis};
use std::collections::BTreeMap;
use std::time::Instant;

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
    let coupled: Vec<Case> = out.iter().map(Case::with_coupled_rotor_limits).collect();
    out.extend(coupled);
    let rigid_body: Vec<Case> = out.iter().filter_map(Case::with_rigid_body).collect();
    out.extend(rigid_body);
    out
}

impl Case {
    /// The same case with `rotor_limits = "coupled"` (one QP over the three
    /// axes; FBL+LMPC then bounds v by the torques and the rotors through
    /// its map), labelled `MODE+rotors`.
    fn with_coupled_rotor_limits(&self) -> Case {
        let mode = match self.mode {
            "rti" => "rti+rotors",
            "converged" => "converged+rotors",
            _ => "qp+rotors",
        };
        Case {
            kind: self.kind,
            settings: MpcSettings {
                rotor_limits: RotorLimits::Coupled,
                ..self.settings.clone()
            },
            mode,
        }
    }

    /// An NMPC case with `prediction = "rigid-body"`, labelled
    /// `MODE+rigid-body`; `None` for the other controllers.
    fn with_rigid_body(&self) -> Option<Case> {
        let mode = match self.mode {
            "rti" => "rti+rigid-body",
            "converged" => "converged+rigid-body",
            "rti+rotors" => "rti+rotors+rigid-body",
            "converged+rotors" => "converged+rotors+rigid-body",
            _ => return None,
        };
        Some(Case {
            kind: self.kind,
            settings: MpcSettings {
                prediction: NmpcPrediction::RigidBody,
                ..self.settings.clone()
            },
            mode,
        })
    }
}

/// Flies the attitude-only 1 rad step (plant in the loop, so the solver sees
/// the states and active constraints a real flight gives) and times every
/// controller step. The plant is the thesis's, or the full rigid body for
/// an NMPC that predicts with it (on the other plant either NMPC's model is
/// wrong at 1 rad and the flight diverges). Returns the per-step times (µs), iterations, and the
/// estimates met along the way (the cold-start sample points).
fn closed_loop_step(
    controller: &mut dyn AttitudeController,
    settings: &MpcSettings,
    vehicle: &VehicleParams,
    steps: usize,
) -> (Vec<f64>, Vec<f64>, Vec<StateEstimate>) {
    let model = match settings.prediction {
        NmpcPrediction::Thesis => PlantModel::Thesis,
        NmpcPrediction::RigidBody => PlantModel::Full,
    };
    let mut plant = Plant::new(model, vehicle, 0.001, true);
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
