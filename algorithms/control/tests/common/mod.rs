//! Attitude-only closed loop on the thesis plant, shared by the tests and
//! the `attitude_tables` example: the controller sees the true state (as the
//! thesis's did) and the command the rotors really produced.
#![allow(dead_code)] // each test binary uses a different part

use quadmpc_control::AttitudeController;
use quadmpc_model::Plant;
use shared_types::scenario::PlantModel;
use shared_types::{AttitudeCommand, Stamp, StateEstimate, VehicleParams, VehicleState};
use std::time::Instant;

pub struct Trace {
    pub ts: f64,
    pub t: Vec<f64>,
    pub reference: Vec<[f64; 3]>,
    pub attitude: Vec<[f64; 3]>,
    /// Command as the controller gave it, `[U1..U4]`.
    pub commanded: Vec<[f64; 4]>,
    /// What the rotors produced over the interval.
    pub applied: Vec<[f64; 4]>,
    pub solve_us: Vec<f64>,
    pub iterations: Vec<u32>,
}

/// Flies `duration_s` at the controller's sample time `ts` from `start`.
pub fn fly(
    ctrl: &mut dyn AttitudeController,
    vehicle: &VehicleParams,
    ts: f64,
    duration_s: f64,
    start: &VehicleState,
    reference: impl Fn(f64) -> [f64; 3],
) -> Trace {
    let mut plant = Plant::new(PlantModel::Thesis, vehicle, 0.001, true).with_state(start);
    let n = (duration_s / ts).round() as usize;
    let mut tr = Trace {
        ts,
        t: Vec::with_capacity(n),
        reference: Vec::with_capacity(n),
        attitude: Vec::with_capacity(n),
        commanded: Vec::with_capacity(n),
        applied: Vec::with_capacity(n),
        solve_us: Vec::with_capacity(n),
        iterations: Vec::with_capacity(n),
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
            attitude_disturbance: [0.0; 3],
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
        applied = plant.advance(out.u, ts);
        tr.t.push(t);
        tr.reference.push([roll, pitch, yaw]);
        tr.attitude.push(s.attitude);
        tr.commanded.push(out.u);
        tr.applied.push(applied);
        tr.iterations.push(out.iterations);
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
        abs += u[i].abs() * tr.ts;
        sq += u[i] * u[i] * tr.ts;
        signed += u[i] * tr.ts;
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
