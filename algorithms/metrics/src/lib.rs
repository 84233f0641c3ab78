//! Tracking, transient, effort and timing metrics.
//!
//! The signal functions work on uniformly sampled control ticks. Integrals use
//! the rectangle rule, which is exact for the commands (held constant over
//! each tick by the zero-order hold) and consistent for the errors.
//! [`tracking`] and [`attitude`] turn a flight's telemetry into the
//! `metrics.json` records; the in-process runner and the process-graph
//! launcher both use them, so both report the same numbers.
//! [`findings`] turns a run's metrics into the verdicts on the thesis's
//! claims, and [`format`] prints any of these numbers, for `report.md` and
//! the dashboard alike. [`recovery()`] measures how a flight recovers from a
//! disturbance at a given time.

pub mod findings;
pub mod format;
pub mod recovery;
pub mod robustness;
pub mod signals;
pub mod stats;
pub mod trace;

pub use recovery::{RECOVERY_BAND_M, recovery};
pub use robustness::{outcome, robustness};

use shared_types::outputs::{
    AttitudeMetrics, FlownShare, Percentiles, Rpy, TelemetryRow, TrackingMetrics, U234, U1234, Xyz,
};
use shared_types::scenario::{AttitudeTest, FlightPlan, FlightReference};

/// Root mean square of `e` (0 for an empty signal).
pub fn rmse(e: &[f64]) -> f64 {
    if e.is_empty() {
        return 0.0;
    }
    (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
}

/// Integral of |e| over time, samples `dt` apart.
pub fn iae(e: &[f64], dt: f64) -> f64 {
    e.iter().map(|v| v.abs()).sum::<f64>() * dt
}

/// Largest |e| (0 for an empty signal).
pub fn max_abs(e: &[f64]) -> f64 {
    e.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Control effort of one input held over ticks `dt` long.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Effort {
    /// ∫|U| dt.
    pub abs: f64,
    /// ∫U² dt.
    pub sq: f64,
    /// |∫U dt|, the thesis's measure (Tables 5.4–5.5); it cancels for
    /// symmetric manoeuvres, so it is reported beside the other two only.
    pub signed_abs: f64,
}

pub fn effort(u: &[f64], dt: f64) -> Effort {
    Effort {
        abs: u.iter().map(|v| v.abs()).sum::<f64>() * dt,
        sq: u.iter().map(|v| v * v).sum::<f64>() * dt,
        signed_abs: (u.iter().sum::<f64>() * dt).abs(),
    }
}

/// Relative tolerance for "at the limit": the mixer's round trip of a clamped
/// command loses a few ulps, and a command within 0.5 % of its limit is
/// saturated for every practical purpose.
pub const AT_LIMIT: f64 = 0.995;

/// Share of samples with |u| at its limit (within [`AT_LIMIT`]).
pub fn saturation_share(u: &[f64], limit: f64) -> f64 {
    if u.is_empty() {
        return 0.0;
    }
    u.iter().filter(|v| v.abs() >= AT_LIMIT * limit).count() as f64 / u.len() as f64
}

/// Median, 99th percentile and maximum, with linear interpolation between
/// order statistics (the common "type 7" definition). All zero for an empty
/// sample; non-finite values are ignored.
pub fn percentiles(samples: &[f64]) -> Percentiles {
    let mut s: Vec<f64> = samples.iter().copied().filter(|v| v.is_finite()).collect();
    if s.is_empty() {
        return Percentiles::default();
    }
    s.sort_by(f64::total_cmp);
    Percentiles {
        median: quantile(&s, 0.5),
        p99: quantile(&s, 0.99),
        max: s[s.len() - 1],
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, frac) = (pos.floor() as usize, pos.fract());
    match sorted.get(lo + 1) {
        Some(hi) => sorted[lo] + frac * (hi - sorted[lo]),
        None => sorted[lo],
    }
}

/// Transient measures of a step from `y0` to `target`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepResponse {
    /// Peak beyond the target, % of the step (0 if it never passes the target).
    pub overshoot_pct: f64,
    /// Time after the step from which the response stays within ±2 % of the
    /// step around the target; `None` if it is still outside at the end.
    pub settling_s: Option<f64>,
    /// Time from 10 % to 90 % of the step; `None` if it never reaches 90 %.
    pub rise_s: Option<f64>,
}

/// Band of the settling time, share of the step.
pub const SETTLING_BAND: f64 = 0.02;

/// Transient measures of samples `(t[i], y[i])` for a step applied at `t_step`.
/// Crossing times are interpolated linearly between samples.
pub fn step_response(t: &[f64], y: &[f64], y0: f64, target: f64, t_step: f64) -> StepResponse {
    let span = target - y0;
    let start = t.partition_point(|&ti| ti < t_step);
    let (t, y) = (
        &t[start..t.len().min(y.len())],
        &y[start..t.len().min(y.len())],
    );
    if span == 0.0 || t.is_empty() {
        return StepResponse::default();
    }
    // Progress towards the target: 0 at y0, 1 at the target.
    let p: Vec<f64> = y.iter().map(|v| (v - y0) / span).collect();
    let peak = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let overshoot_pct = ((peak - 1.0) * 100.0).max(0.0);

    let outside = |v: f64| (v - 1.0).abs() > SETTLING_BAND;
    let settling_s = match p.iter().rposition(|&v| outside(v)) {
        None => Some(0.0),
        Some(last) if last + 1 == p.len() => None,
        Some(last) => {
            // Where the response enters the band between samples `last` and `last + 1`.
            let edge = if p[last] > 1.0 {
                1.0 + SETTLING_BAND
            } else {
                1.0 - SETTLING_BAND
            };
            Some(crossing(t, &p, last, edge) - t_step)
        }
    };

    let first_above = |level: f64| p.iter().position(|&v| v >= level);
    let rise_s = match (first_above(0.1), first_above(0.9)) {
        (Some(i10), Some(i90)) => {
            let at = |i: usize, level: f64| {
                if i == 0 {
                    t[0]
                } else {
                    crossing(t, &p, i - 1, level)
                }
            };
            Some(at(i90, 0.9) - at(i10, 0.1))
        }
        _ => None,
    };
    StepResponse {
        overshoot_pct,
        settling_s,
        rise_s,
    }
}

/// Time at which the line through samples `i` and `i + 1` passes `level`.
fn crossing(t: &[f64], p: &[f64], i: usize, level: f64) -> f64 {
    let (a, b) = (p[i], p[i + 1]);
    if a == b {
        return t[i + 1];
    }
    t[i] + (level - a) / (b - a) * (t[i + 1] - t[i])
}

/// Angle `i`'s (roll, pitch, yaw) fine trace in a row: min, max, mean, mean square.
fn angle_trace(r: &TelemetryRow, i: usize) -> [f64; 4] {
    match i {
        0 => [
            r.roll_min_rad,
            r.roll_max_rad,
            r.roll_mean_rad,
            r.roll_mean_sq_rad2,
        ],
        1 => [
            r.pitch_min_rad,
            r.pitch_max_rad,
            r.pitch_mean_rad,
            r.pitch_mean_sq_rad2,
        ],
        _ => [
            r.yaw_min_rad,
            r.yaw_max_rad,
            r.yaw_mean_rad,
            r.yaw_mean_sq_rad2,
        ],
    }
}

fn column(rows: &[TelemetryRow], f: impl Fn(&TelemetryRow) -> f64) -> Vec<f64> {
    rows.iter().map(f).collect()
}

/// Tracking metrics of a flight from its telemetry (errors = reference − true
/// position); torque saturation against the plan's vehicle limits. The caller
/// sets what the telemetry cannot know: `diverged`, `diagnosis`, `wall_s`, and
/// `controller` when another controller than the plan's flew.
pub fn tracking(plan: &FlightPlan, rows: &[TelemetryRow]) -> TrackingMetrics {
    let dt = plan.ts_s();
    let errors = |rows: &[TelemetryRow]| {
        [
            column(rows, |r| r.ref_x_m - r.x_m),
            column(rows, |r| r.ref_y_m - r.y_m),
            column(rows, |r| r.ref_z_m - r.z_m),
        ]
    };
    let xyz = |e: &[Vec<f64>; 3], f: &dyn Fn(&[f64]) -> f64| Xyz {
        x: f(&e[0]),
        y: f(&e[1]),
        z: f(&e[2]),
    };
    let whole = errors(rows);
    let window_start_s = plan.reference_timing.tracking_window_start_s;
    // A row's time is a whole number of samples: the window starts at the
    // first tick at or after its start (not one lost to rounding).
    let first = rows.partition_point(|r| r.t_s < window_start_s - dt * 1e-6);
    let window = (first < rows.len()).then(|| errors(&rows[first..]));
    let iae_dt = |e: &[f64]| iae(e, dt);
    let u = [
        column(rows, |r| r.u1_n),
        column(rows, |r| r.u2_nm),
        column(rows, |r| r.u3_nm),
        column(rows, |r| r.u4_nm),
    ];
    let e = u.each_ref().map(|u| effort(u, dt));
    let trajectory = match &plan.reference {
        FlightReference::Path { name, .. } => name.clone(),
        FlightReference::Attitude(t) => t.name().to_string(),
    };
    TrackingMetrics {
        flight: plan.name.clone(),
        trajectory,
        controller: plan.controller.name().to_string(),
        disturbance_sigma_rad: plan.disturbance_sigma_rad,
        position_feedforward: plan.position_feedforward,
        rmse_m: xyz(&whole, &rmse),
        iae_m_s: xyz(&whole, &iae_dt),
        max_err_m: xyz(&whole, &max_abs),
        window_start_s,
        rmse_window_m: window.as_ref().map(|e| xyz(e, &rmse)),
        iae_window_m_s: window.as_ref().map(|e| xyz(e, &iae_dt)),
        max_err_window_m: window.as_ref().map(|e| xyz(e, &max_abs)),
        effort_abs: U1234 {
            u1: e[0].abs,
            u2: e[1].abs,
            u3: e[2].abs,
            u4: e[3].abs,
        },
        effort_sq: U1234 {
            u1: e[0].sq,
            u2: e[1].sq,
            u3: e[2].sq,
            u4: e[3].sq,
        },
        effort_signed_abs: U1234 {
            u1: e[0].signed_abs,
            u2: e[1].signed_abs,
            u3: e[2].signed_abs,
            u4: e[3].signed_abs,
        },
        ticks: rows.len() as u64,
        missed_ticks: rows.last().map_or(0, |r| r.missed_ticks),
        diverged: false,
        diagnosis: None,
        torque_sat_frac: torque_saturation(plan, rows),
        torque_sat_frac_commanded: commanded_torque_saturation(plan, rows),
        chatter_per_s: torque_chatter(plan, rows),
        flown_by: signals::controller_shares(rows.iter())
            .into_iter()
            .map(|(controller, share)| FlownShare { controller, share })
            .collect(),
        ts_s: plan.ts_s(),
        np: plan.flying().np,
        nc: plan.flying().nc,
        wall_s: 0.0,
        complete: rows.len() as u64 == plan.ticks(),
    }
}

/// Switches per second of each delivered torque, against its limit range.
fn torque_chatter(plan: &FlightPlan, rows: &[TelemetryRow]) -> U234 {
    let [u2, u3, u4] = signals::torque_chatter_per_s(rows, plan.vehicle.torque_limits_nm());
    U234 { u2, u3, u4 }
}

/// Share of ticks with each delivered torque at its limit (the plan's
/// vehicle's).
pub fn torque_saturation(plan: &FlightPlan, rows: &[TelemetryRow]) -> U234 {
    saturation_of(plan, rows, signals::DELIVERED_TORQUES)
}

/// Share of ticks with each torque the MPC commanded at its limit.
pub fn commanded_torque_saturation(plan: &FlightPlan, rows: &[TelemetryRow]) -> U234 {
    saturation_of(
        plan,
        rows,
        [|r| r.mpc_u2_nm, |r| r.mpc_u3_nm, |r| r.mpc_u4_nm],
    )
}

fn saturation_of(
    plan: &FlightPlan,
    rows: &[TelemetryRow],
    torques: [fn(&TelemetryRow) -> f64; 3],
) -> U234 {
    let limits = plan.vehicle.torque_limits_nm();
    let [u2, u3, u4] = [0, 1, 2].map(|i| saturation_share(&column(rows, torques[i]), limits[i]));
    U234 { u2, u3, u4 }
}

/// Attitude-test metrics from telemetry. The reference is the attitude the
/// position loop passed through (`cmd_*_rad`). Overshoot, settling and rise
/// are defined for the step test only; for the sine test they are 0 / `None`
/// and `rmse_rad` is the measure. The caller sets `diverged`, `diagnosis` and
/// `controller` as for [`tracking`].
pub fn attitude(plan: &FlightPlan, rows: &[TelemetryRow]) -> AttitudeMetrics {
    let dt = plan.ts_s();
    let settings = &plan.attitude_tests;
    let t = column(rows, |r| r.t_s);
    let angles = [
        column(rows, |r| r.roll_rad),
        column(rows, |r| r.pitch_rad),
        column(rows, |r| r.yaw_rad),
    ];
    let refs = [
        column(rows, |r| r.cmd_roll_rad),
        column(rows, |r| r.cmd_pitch_rad),
        column(rows, |r| r.cmd_yaw_rad),
    ];
    let test = match plan.reference {
        FlightReference::Attitude(t) => t,
        FlightReference::Path { .. } => AttitudeTest::Step,
    };
    let step = |i: usize| match test {
        AttitudeTest::Step => {
            let y0 = angles[i].first().copied().unwrap_or(0.0);
            step_response(&t, &angles[i], y0, settings.step_rad, settings.step_at_s)
        }
        AttitudeTest::Sine => StepResponse::default(),
    };
    let s = [step(0), step(1), step(2)];
    let err =
        |i: usize| -> Vec<f64> { refs[i].iter().zip(&angles[i]).map(|(r, y)| r - y).collect() };
    // The fine trace, where every tick after the first has one.
    let traced = rows.len() > 1 && rows[1..].iter().all(|r| r.trace_step_s > 0.0);
    let intervals = |i: usize| -> Vec<trace::Interval> {
        rows[1..]
            .iter()
            .map(|r| {
                let [min, max, mean, mean_sq] = angle_trace(r, i);
                trace::Interval {
                    t_end_s: r.t_s,
                    min,
                    max,
                    mean,
                    mean_sq,
                }
            })
            .collect()
    };
    let fine = traced.then(|| {
        [0, 1, 2].map(|i| {
            let iv = intervals(i);
            let (overshoot_pct, settling_s) = match test {
                AttitudeTest::Step => trace::step(
                    &iv,
                    angles[i].first().copied().unwrap_or(0.0),
                    settings.step_rad,
                    settings.step_at_s,
                ),
                AttitudeTest::Sine => (0.0, None),
            };
            // Interval k flies the command of tick k − 1.
            (overshoot_pct, settling_s, trace::rmse(&iv, &refs[i]))
        })
    });
    let rpy = |f: &dyn Fn(usize) -> f64| Rpy {
        roll: f(0),
        pitch: f(1),
        yaw: f(2),
    };
    let rpy_opt = |f: &dyn Fn(usize) -> Option<f64>| Rpy {
        roll: f(0),
        pitch: f(1),
        yaw: f(2),
    };
    let u = [
        column(rows, |r| r.u2_nm),
        column(rows, |r| r.u3_nm),
        column(rows, |r| r.u4_nm),
    ];
    let e = u.each_ref().map(|u| effort(u, dt));
    AttitudeMetrics {
        flight: plan.name.clone(),
        test: test.name().to_string(),
        controller: plan.controller.name().to_string(),
        trace_step_s: traced.then(|| rows[1].trace_step_s),
        overshoot_pct: rpy(&|i| fine.map_or(s[i].overshoot_pct, |f| f[i].0)),
        overshoot_sampled_pct: rpy(&|i| s[i].overshoot_pct),
        settling_s: rpy_opt(&|i| fine.map_or(s[i].settling_s, |f| f[i].1)),
        rise_s: rpy_opt(&|i| s[i].rise_s),
        rmse_rad: rpy(&|i| fine.map_or_else(|| rmse(&err(i)), |f| f[i].2)),
        effort_abs: U234 {
            u2: e[0].abs,
            u3: e[1].abs,
            u4: e[2].abs,
        },
        effort_sq: U234 {
            u2: e[0].sq,
            u3: e[1].sq,
            u4: e[2].sq,
        },
        effort_signed_abs: U234 {
            u2: e[0].signed_abs,
            u3: e[1].signed_abs,
            u4: e[2].signed_abs,
        },
        solve_us: percentiles(&column(rows, |r| r.attitude_mpc_us)),
        ts_s: plan.ts_s(),
        np: plan.flying().np,
        nc: plan.flying().nc,
        diverged: false,
        diagnosis: None,
        complete: rows.len() as u64 == plan.ticks(),
    }
}

#[cfg(test)]
mod tests;
