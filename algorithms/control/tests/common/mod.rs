//! Attitude-only closed loop on the thesis plant, shared by the tests and
//! the `attitude_tables` example: the controller sees the true state (as the
//! thesis's did) and the command the rotors really produced.
#![allow(dead_code)] // each test binary uses a different part

use quadmpc_control::AttitudeController;
use quadmpc_model::Plant;
use shared_types::scenario::PlantModel;
use shared_types::{AttitudeCommand, Stamp, StateEstimate, VehicleParams, VehicleState};
use std::time::Instant;

/// A flight, sampled at the plant step (`t`, `reference`, `attitude`,
/// `applied`) and at the controller's sample time (`commanded`,
/// `solve_us`, `iterations`).
pub struct Trace {
    pub dt: f64,
    pub t: Vec<f64>,
    pub reference: Vec<[f64; 3]>,
    pub attitude: Vec<[f64; 3]>,
    /// What the rotors produced, `[U1..U4]`.
    pub applied: Vec<[f64; 4]>,
    /// Command as the controller gave it, `[U1..U4]`.
    pub commanded: Vec<[f64; 4]>,
    pub solve_us: Vec<f64>,
    pub iterations: Vec<u32>,
    /// What the controller saw at each step.
    pub estimates: Vec<StateEstimate>,
    pub commands: Vec<AttitudeCommand>,
}

const PLANT_STEP_S: f64 = 0.001;

/// Flies `duration_s` at the controller's sample time `ts` from `start`.
pub fn fly(
    ctrl: &mut dyn AttitudeController,
    vehicle: &VehicleParams,
    ts: f64,
    duration_s: f64,
    start: &VehicleState,
    reference: impl Fn(f64) -> [f64; 3],
) -> Trace {
    fly_on(
        PlantModel::Thesis,
        ctrl,
        vehicle,
        ts,
        duration_s,
        start,
        reference,
    )
}

/// [`fly`] on the plant `model` (attitude only).
pub fn fly_on(
    model: PlantModel,
    ctrl: &mut dyn AttitudeController,
    vehicle: &VehicleParams,
    ts: f64,
    duration_s: f64,
    start: &VehicleState,
    reference: impl Fn(f64) -> [f64; 3],
) -> Trace {
    let mut plant = Plant::new(model, vehicle, PLANT_STEP_S, true).with_state(start);
    let n = (duration_s / ts).round() as usize;
    let sub = (ts / PLANT_STEP_S).round() as usize;
    let mut tr = Trace {
        dt: PLANT_STEP_S,
        t: Vec::with_capacity(n * sub),
        reference: Vec::with_capacity(n * sub),
        attitude: Vec::with_capacity(n * sub),
        applied: Vec::with_capacity(n * sub),
        commanded: Vec::with_capacity(n),
        solve_us: Vec::with_capacity(n),
        iterations: Vec::with_capacity(n),
        estimates: Vec::with_capacity(n),
        commands: Vec::with_capacity(n),
    };
    let mut applied = [vehicle.weight_n(), 0.0, 0.0, 0.0];
    for k in 0..n {
        let t = k as f64 * ts;
        let s = plant.state();
        let est = StateEstimate {
            stamp: Stamp::new(k as u64, t),
            position: s.position,
            velocity: s.velocity,
            attitude: s.attitude,
            euler_rates: s.euler_rates,
            angular_accel_disturbance: [0.0; 3],
            accel_disturbance: [0.0; 3],
            applied,
        };
        let [roll, pitch, yaw] = reference(t);
        let cmd = AttitudeCommand {
            stamp: Stamp::new(k as u64, t),
            thrust: vehicle.weight_n(),
            roll,
            pitch,
            yaw,
        };
        let started = Instant::now();
        let out = ctrl.step(&cmd, &est);
        tr.solve_us.push(started.elapsed().as_secs_f64() * 1e6);
        assert!(
            out.u.iter().all(|v| v.is_finite()),
            "non-finite command at t = {t}"
        );
        tr.commanded.push(out.u);
        tr.iterations.push(out.iterations);
        tr.estimates.push(est);
        tr.commands.push(cmd);
        for j in 0..sub {
            let tj = t + j as f64 * PLANT_STEP_S;
            tr.t.push(tj);
            tr.reference.push(reference(tj));
            tr.attitude.push(plant.state().attitude);
            applied = plant.advance(out.u, PLANT_STEP_S);
            tr.applied.push(applied);
        }
    }
    tr
}

/// Overshoot beyond a step of size `step` on `axis`, percent of the step.
pub fn overshoot_pct(tr: &Trace, axis: usize, step: f64) -> f64 {
    let peak = tr
        .attitude
        .iter()
        .map(|a| a[axis] * step.signum())
        .fold(f64::MIN, f64::max);
    ((peak - step.abs()) / step.abs() * 100.0).max(0.0)
}

/// First time after which the angle stays within 2 % of the step; `None`
/// if it is outside the band at the end.
pub fn settling_s(tr: &Trace, axis: usize, step: f64) -> Option<f64> {
    let band = 0.02 * step.abs();
    let outside = |a: &[f64; 3]| (a[axis] - step).abs() > band;
    match tr.attitude.iter().rposition(outside) {
        None => Some(0.0),
        Some(k) if k + 1 == tr.attitude.len() => None,
        Some(k) => Some(tr.t[k + 1]),
    }
}

pub fn rmse(tr: &Trace, axis: usize) -> f64 {
    let s: f64 = tr
        .attitude
        .iter()
        .zip(&tr.reference)
        .map(|(a, r)| (a[axis] - r[axis]).powi(2))
        .sum();
    (s / tr.attitude.len() as f64).sqrt()
}

/// `(∫|U|dt, ∫U²dt, |∫U dt|)` of input `i` (1..=3 for the torques), applied.
pub fn effort(tr: &Trace, i: usize) -> (f64, f64, f64) {
    let (mut abs, mut sq, mut signed) = (0.0, 0.0, 0.0);
    for u in &tr.applied {
        abs += u[i].abs() * tr.dt;
        sq += u[i] * u[i] * tr.dt;
        signed += u[i] * tr.dt;
    }
    (abs, sq, signed.abs())
}

pub fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let k = ((p / 100.0) * (v.len() - 1) as f64).round() as usize;
    v[k]
}

pub fn max_abs_torque(tr: &Trace, i: usize) -> f64 {
    tr.commanded.iter().map(|u| u[i].abs()).fold(0.0, f64::max)
}
