//! Quantities the pages derive from telemetry rows and metric triples.

pub use quadmpc_metrics::signals::{
    CHATTER_JUMP, Chatter, chatter, controller_segments, controller_shares, increment_rms,
    torque_chatter_per_s,
};
use shared_types::outputs::{TelemetryRow, Xyz};

/// A quantity read from one telemetry row (one tick).
pub type Series = fn(&TelemetryRow) -> f64;

/// |p_ref − p|, m.
pub fn tracking_error(r: &TelemetryRow) -> f64 {
    ((r.ref_x_m - r.x_m).powi(2) + (r.ref_y_m - r.y_m).powi(2) + (r.ref_z_m - r.z_m).powi(2)).sqrt()
}

/// |η_ref − η|, rad, with the yaw error taken the short way round.
pub fn attitude_error(r: &TelemetryRow) -> f64 {
    let e = [
        r.cmd_roll_rad - r.roll_rad,
        r.cmd_pitch_rad - r.pitch_rad,
        wrap(r.cmd_yaw_rad - r.yaw_rad),
    ];
    (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
}

/// An angle in −π..π.
pub fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

pub fn norm(v: Xyz) -> f64 {
    (v.x * v.x + v.y * v.y + v.z * v.z).sqrt()
}

pub fn max3(v: Xyz) -> f64 {
    v.x.max(v.y).max(v.z)
}

/// NaN for no values, so that a page shows that nothing was measured.
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The distinct items in the order they first appear.
pub fn unique(items: impl Iterator<Item = String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for i in items {
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_error_wraps_to_the_short_way_round() {
        assert!((wrap(2.0 * std::f64::consts::PI - 0.1) + 0.1).abs() < 1e-12);
        assert!((wrap(0.3) - 0.3).abs() < 1e-12);
    }
}
