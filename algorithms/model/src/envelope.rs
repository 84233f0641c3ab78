//! The flight envelope: when a flight has diverged.

use shared_types::VehicleState;
use std::f64::consts::{FRAC_PI_2, PI};

/// Farthest the vehicle may stray from the origin before a flight counts as lost, m.
const MAX_DISTANCE_M: f64 = 1000.0;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{quantity} = {value:.4} is outside the flight envelope (limit {limit})")]
pub struct Divergence {
    pub quantity: &'static str,
    pub value: f64,
    pub limit: f64,
}

/// `Err` when the state is non-finite or outside the angle limits of SPEC §2
/// (|φ|, |θ| < π/2, |ψ| < π) or far away.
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
        ("yaw", s.attitude[2], PI),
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
}
