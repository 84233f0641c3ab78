//! The flight envelope: when a flight has diverged.

use shared_types::VehicleState;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Farthest the vehicle may stray from the origin before a flight counts as lost, m.
const MAX_DISTANCE_M: f64 = shared_types::scenario::ENVELOPE_RADIUS_M;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{quantity} = {value:.4} is outside the flight envelope (limit {limit})")]
pub struct Divergence {
    pub quantity: &'static str,
    pub value: f64,
    pub limit: f64,
}

/// `a` wrapped into (−π, π]: the same heading, the short way round from 0.
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w == -PI { PI } else { w }
}

/// `Err` when the state is non-finite, tilted beyond |φ|, |θ| < π/2 or far
/// away. Yaw is a heading: every value is inside (6.28 rad is 0.003 rad
/// short of north), so a turn through ±π is no divergence.
pub fn check_envelope(s: &VehicleState, attitude_only: bool) -> Result<(), Divergence> {
    let all = s
        .position
        .iter()
        .chain(&s.velocity)
        .chain(&s.attitude)
        .chain(&s.euler_rates)
        .chain(&s.body_rates);
    if let Some(v) = all.copied().find(|v| !v.is_finite()) {
        return Err(Divergence {
            quantity: "state (non-finite)",
            value: v,
            limit: f64::MAX,
        });
    }
    for (quantity, value, limit) in [
        ("roll", s.attitude[0], FRAC_PI_2),
        ("pitch", s.attitude[1], FRAC_PI_2),
    ] {
        if value.abs() >= limit {
            return Err(Divergence {
                quantity,
                value,
                limit,
            });
        }
    }
    if !attitude_only {
        let d = s.position.iter().map(|p| p * p).sum::<f64>().sqrt();
        if d > MAX_DISTANCE_M {
            return Err(Divergence {
                quantity: "distance from origin (m)",
                value: d,
                limit: MAX_DISTANCE_M,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_names_the_quantity() {
        assert!(check_envelope(&VehicleState::default(), false).is_ok());
        let s = VehicleState {
            attitude: [0.0, 1.6, 0.0],
            ..Default::default()
        };
        assert_eq!(check_envelope(&s, false).unwrap_err().quantity, "pitch");
        let s = VehicleState {
            velocity: [f64::NAN, 0.0, 0.0],
            ..Default::default()
        };
        assert!(
            check_envelope(&s, false)
                .unwrap_err()
                .quantity
                .contains("non-finite")
        );
    }

    #[test]
    #[allow(clippy::approx_constant, reason = "6.28 is a heading as typed, not 2π")]
    fn a_heading_of_any_size_is_inside_the_envelope() {
        for yaw in [PI, -PI, 3.2, 6.28, -40.0] {
            let s = VehicleState {
                attitude: [0.0, 0.0, yaw],
                ..Default::default()
            };
            assert!(check_envelope(&s, false).is_ok(), "{yaw}");
        }
    }

    #[test]
    #[allow(clippy::approx_constant, reason = "6.28 is a heading as typed, not 2π")]
    fn wrapped_angles_lie_in_the_half_open_circle() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(6.28) - (6.28 - TAU)).abs() < 1e-12);
        assert!((wrap_angle(-4.0) - (TAU - 4.0)).abs() < 1e-12);
        assert_eq!(wrap_angle(0.5), 0.5);
    }
}
