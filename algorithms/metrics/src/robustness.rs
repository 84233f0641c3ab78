//! A flight beyond the thesis's regime (docs/robustness.md): how it came
//! through each disturbance that struck at a set time, how far it strayed,
//! how hard it leant on the rotors, and whether it failed — diverged, left
//! the envelope or touched the ground after take-off.

use crate::{column, max_abs, percentiles, recovery, rmse};
use shared_types::outputs::{RobustnessMetrics, TelemetryRow, TimedRecovery};
use shared_types::scenario::{FlightPlan, FlightReference, RotorLimits};

/// Window after a disturbance over which the altitude offset is averaged, s.
pub const OFFSET_WINDOW_S: f64 = 2.0;

/// Height the vehicle must have reached before a return to the ground
/// counts as touching it, m.
const AIRBORNE_M: f64 = 0.1;

/// The record of a flight of `plan` beyond the thesis, `None` for one within
/// it. `diagnosis` is why the flight diverged, if it did.
pub fn robustness(
    plan: &FlightPlan,
    rows: &[TelemetryRow],
    diagnosis: Option<&str>,
) -> Option<RobustnessMetrics> {
    plan.beyond_thesis().then(|| outcome(plan, rows, diagnosis))
}

/// The same record for any flight: what a sweep judges each sample by.
pub fn outcome(
    plan: &FlightPlan,
    rows: &[TelemetryRow],
    diagnosis: Option<&str>,
) -> RobustnessMetrics {
    let (errors, unit) = errors(plan, rows);
    let failure = diagnosis
        .map(|d| format!("diverged: {d}"))
        .or_else(|| touched_ground(rows).map(|t| format!("touched the ground at {t:.2} s")));
    let rotor_max = plan.plant_vehicle().max_rotor_rpm;
    let saturated = rows
        .iter()
        .filter(|r| {
            [r.rotor1_rpm, r.rotor2_rpm, r.rotor3_rpm, r.rotor4_rpm]
                .iter()
                .any(|w| *w <= 0.0 || *w >= crate::AT_LIMIT * rotor_max)
        })
        .count();
    RobustnessMetrics {
        flight: plan.name.clone(),
        experiment: plan.experiment.clone(),
        reference: match &plan.reference {
            FlightReference::Path { name, .. } => name.clone(),
            FlightReference::Attitude(test) => test.name().to_string(),
        },
        controller: plan.controller.name().to_string(),
        offset_free: plan.position.offset_free || plan.flying().offset_free,
        rotor_limits: match plan.flying().rotor_limits {
            RotorLimits::Boxes => "boxes",
            RotorLimits::Coupled => "coupled",
        }
        .to_string(),
        conditions: plan.conditions(),
        recoveries: if plan.is_attitude_only() {
            Vec::new()
        } else {
            recoveries(plan, rows)
        },
        rmse: rmse(&errors),
        max_err: max_abs(&errors),
        unit: unit.to_string(),
        max_tilt_rad: rows.iter().map(tilt).fold(0.0, f64::max),
        rotor_sat_frac: saturated as f64 / rows.len().max(1) as f64,
        solve_us: percentiles(&column(rows, |r| r.attitude_mpc_us)),
        failed: failure.is_some(),
        failure,
    }
}

/// The error the flight is judged by: 3-D position from the path's start on
/// (the take-off is not what a disturbance is measured against), or the
/// attitude error's norm in an attitude test.
fn errors(plan: &FlightPlan, rows: &[TelemetryRow]) -> (Vec<f64>, &'static str) {
    if plan.is_attitude_only() {
        let e = column(rows, |r| {
            let e = [
                r.cmd_roll_rad - r.roll_rad,
                r.cmd_pitch_rad - r.pitch_rad,
                r.cmd_yaw_rad - r.yaw_rad,
            ];
            e.iter().map(|v| v * v).sum::<f64>().sqrt()
        });
        return (e, "rad");
    }
    let from = if plan.start.is_some() {
        0.0
    } else {
        plan.reference_timing.path_start_s
    };
    let after = &rows[rows.partition_point(|r| r.t_s < from)..];
    (column(after, position_error), "m")
}

fn position_error(r: &TelemetryRow) -> f64 {
    let e = [r.ref_x_m - r.x_m, r.ref_y_m - r.y_m, r.ref_z_m - r.z_m];
    e.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Angle between the body z axis and the vertical, rad.
fn tilt(r: &TelemetryRow) -> f64 {
    (r.roll_rad.cos() * r.pitch_rad.cos())
        .clamp(-1.0, 1.0)
        .acos()
}

/// Each timed disturbance judged on the rows up to the next one.
fn recoveries(plan: &FlightPlan, rows: &[TelemetryRow]) -> Vec<TimedRecovery> {
    let timed = plan.timed_disturbances();
    timed
        .iter()
        .enumerate()
        .filter_map(|(i, d)| {
            let end = timed.get(i + 1).map_or(f64::INFINITY, |next| next.at_s);
            let until = &rows[..rows.partition_point(|r| r.t_s < end)];
            Some(TimedRecovery {
                what: d.what.clone(),
                recovery: recovery(until, d.at_s, OFFSET_WINDOW_S)?,
            })
        })
        .collect()
}

/// When the vehicle, once airborne, came back down onto the ground.
fn touched_ground(rows: &[TelemetryRow]) -> Option<f64> {
    let airborne = rows.iter().position(|r| r.z_m > AIRBORNE_M)?;
    rows[airborne..]
        .iter()
        .find(|r| r.z_m <= 0.0)
        .map(|r| r.t_s)
}

#[cfg(test)]
mod tests;
