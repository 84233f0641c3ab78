//! Recovery from a disturbance that strikes at t0 (a wind step, a push, a
//! payload change; docs/robustness.md, 'Offset-free control'): how far the
//! vehicle is thrown off, how long until it is back, and the altitude
//! offset it keeps. Errors are reference − true position, as in
//! [`tracking`](crate::tracking).

use crate::{column, crossing, max_abs};
use shared_types::outputs::{Recovery, TelemetryRow};

/// "Back on the reference": the 3-D position error within this, m.
pub const RECOVERY_BAND_M: f64 = 0.05;

/// Recovery of the flight in `rows` (in time order) from a disturbance at
/// `t0_s`, with the z offset averaged over `window_s` after it. "Stays
/// there" means to the last row: to judge one of several disturbances, pass
/// the rows up to the next. `None` if no row is at or after t0.
pub fn recovery(rows: &[TelemetryRow], t0_s: f64, window_s: f64) -> Option<Recovery> {
    let after = &rows[rows.partition_point(|r| r.t_s < t0_s)..];
    if after.is_empty() {
        return None;
    }
    let t = column(after, |r| r.t_s);
    let err = column(after, |r| {
        let e = [r.ref_x_m - r.x_m, r.ref_y_m - r.y_m, r.ref_z_m - r.z_m];
        e.iter().map(|v| v * v).sum::<f64>().sqrt()
    });
    let err_z = column(after, |r| r.ref_z_m - r.z_m);
    let back_within_s = match err.iter().rposition(|&e| e > RECOVERY_BAND_M) {
        None => Some(0.0),
        Some(last) if last + 1 == err.len() => None,
        Some(last) => Some(crossing(&t, &err, last, RECOVERY_BAND_M) - t0_s),
    };
    let window: Vec<f64> = t
        .iter()
        .zip(&err_z)
        .filter(|(ti, _)| **ti < t0_s + window_s)
        .map(|(_, e)| *e)
        .collect();
    let mean_err_z_m =
        (!window.is_empty()).then(|| window.iter().sum::<f64>() / window.len() as f64);
    Some(Recovery {
        t0_s,
        peak_err_m: max_abs(&err),
        peak_err_z_m: max_abs(&err_z),
        back_within_s,
        window_s,
        mean_err_z_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows every 0.01 s from 0 to 10 s at the reference (0, 0, 3), the
    /// vehicle displaced by `offset(t)`.
    fn flight(offset: impl Fn(f64) -> [f64; 3]) -> Vec<TelemetryRow> {
        (0..1000)
            .map(|k| {
                let t = k as f64 * 0.01;
                let o = offset(t);
                TelemetryRow {
                    tick: k,
                    t_s: t,
                    ref_z_m: 3.0,
                    x_m: o[0],
                    y_m: o[1],
                    z_m: 3.0 + o[2],
                    ..Default::default()
                }
            })
            .collect()
    }

    #[test]
    fn a_push_that_decays_is_back_when_its_error_enters_the_band() {
        // At 2 s a push throws the vehicle 0.3 m along x and 0.4 m down,
        // decaying with τ = 0.5 s: 0.5·e^{−(t−2)/0.5} in 3-D, back within
        // 5 cm after 0.5·ln 10 = 1.151 s.
        let rows = flight(|t| {
            if t < 2.0 {
                [0.0; 3]
            } else {
                let a = (-(t - 2.0) / 0.5).exp();
                [0.3 * a, 0.0, -0.4 * a]
            }
        });
        let r = recovery(&rows, 2.0, 1.0).unwrap();
        assert!((r.peak_err_m - 0.5).abs() < 1e-12, "{r:?}");
        assert!((r.peak_err_z_m - 0.4).abs() < 1e-12, "{r:?}");
        let back = r.back_within_s.unwrap();
        let expected = 0.5 * 10f64.ln();
        // The crossing is interpolated on a convex curve: within a tick.
        assert!((back - expected).abs() < 0.01, "{back} vs {expected}");
        // z error is positive below the reference: mean of 0.4·e^{−t/0.5}
        // over 1 s is 0.2·(1 − e^{−2}) ≈ 0.173 m.
        let mean = r.mean_err_z_m.unwrap();
        assert!(
            (mean - 0.2 * (1.0 - (-2.0f64).exp())).abs() < 0.005,
            "{mean}"
        );
    }

    #[test]
    fn an_offset_that_stays_is_never_back_and_shows_in_the_mean() {
        // A payload at 4 s: the vehicle sags 8 cm and stays there.
        let rows = flight(|t| if t < 4.0 { [0.0; 3] } else { [0.0, 0.0, -0.08] });
        let r = recovery(&rows, 4.0, 2.0).unwrap();
        assert_eq!(r.back_within_s, None);
        assert!((r.mean_err_z_m.unwrap() - 0.08).abs() < 1e-12, "{r:?}");
        // Before the disturbance nothing counts, and an undisturbed flight
        // is back at once.
        let calm = recovery(&flight(|_| [0.0; 3]), 4.0, 2.0).unwrap();
        assert_eq!(calm.back_within_s, Some(0.0));
        assert_eq!((calm.peak_err_m, calm.mean_err_z_m), (0.0, Some(0.0)));
    }

    #[test]
    fn an_error_that_leaves_the_band_again_counts_from_its_last_exit() {
        // Back inside at 1 s, out again from 3 s to 3.5 s, then inside.
        let rows = flight(|t| {
            let out = t < 1.0 || (3.0..3.5).contains(&t);
            [if out { 0.1 } else { 0.0 }, 0.0, 0.0]
        });
        let r = recovery(&rows, 0.0, 1.0).unwrap();
        let back = r.back_within_s.unwrap();
        assert!((back - 3.495).abs() < 1e-9, "{back}");
    }

    #[test]
    fn a_disturbance_after_the_flight_has_no_recovery() {
        let rows = flight(|_| [0.0; 3]);
        assert_eq!(recovery(&rows, 20.0, 1.0), None);
        assert_eq!(recovery(&[], 0.0, 1.0), None);
        // A window shorter than the first row's distance from t0 is empty.
        assert_eq!(recovery(&rows, 2.005, 0.001).unwrap().mean_err_z_m, None);
    }
}
