//! The thesis's published figures, kept in one place so that the dashboard and
//! `report.md` set the same numbers beside ours (docs/thesis.md, 'Comparing with
//! the thesis').
//!
//! Caveats that every table showing these must carry:
//! - The attitude figures (Tables 5.1–5.5) are for Ts = 0.1 s, Np = 20, Nc = 3
//!   ([`ATTITUDE_SETTINGS`]); compare them only with flights at those settings.
//! - The effort figures (Tables 5.4–5.5) are the signed |∫U dt|, which cancels to
//!   ~0 by symmetry; compare with `effort_signed_abs`, not with ∫|U|dt.
//! - The tracking RMSE (Tables 5.15–5.17) is given in "%" with no base stated;
//!   it cannot be converted to metres. Only the ordering can be compared.
//!   The flights are without disturbance.

use crate::ControllerKind;
use crate::outputs::{HorizonSettings, Rpy, U234, Xyz};

/// Attitude-controller settings of the thesis's attitude tests (§5.1).
pub const ATTITUDE_SETTINGS: HorizonSettings = HorizonSettings {
    ts_s: 0.1,
    np: 20,
    nc: 3,
};

/// Whether a flight flew at [`ATTITUDE_SETTINGS`], so that the thesis's
/// attitude figures compare with it (Ts to within rounding of its text form).
pub fn are_attitude_settings(s: HorizonSettings) -> bool {
    let t = ATTITUDE_SETTINGS;
    (s.ts_s - t.ts_s).abs() < 1e-12 && s.np == t.np && s.nc == t.nc
}

/// Step response of one controller, thesis Tables 5.1 (LMPC), 5.2 (FBL+LMPC), 5.3 (NMPC).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transient {
    pub overshoot_pct: Rpy<f64>,
    pub settling_s: Rpy<f64>,
}

const fn rpy(roll: f64, pitch: f64, yaw: f64) -> Rpy<f64> {
    Rpy { roll, pitch, yaw }
}

const fn u234(u2: f64, u3: f64, u4: f64) -> U234 {
    U234 { u2, u3, u4 }
}

const fn xyz(x: f64, y: f64, z: f64) -> Xyz {
    Xyz { x, y, z }
}

/// Thesis Tables 5.1–5.3 (1 rad steps on all three angles).
pub fn step_transient(controller: ControllerKind) -> Option<Transient> {
    match controller {
        ControllerKind::Lmpc => Some(Transient {
            overshoot_pct: rpy(54.9, 11.7, 0.0),
            settling_s: rpy(1.87, 2.33, 0.2),
        }),
        ControllerKind::FblLmpc => Some(Transient {
            overshoot_pct: rpy(7.29, 7.29, 7.29),
            settling_s: rpy(0.24, 0.24, 0.24),
        }),
        ControllerKind::Nmpc => Some(Transient {
            overshoot_pct: rpy(4.0, 4.0, 5.0),
            settling_s: rpy(0.26, 0.27, 0.24),
        }),
        ControllerKind::FallbackPd | ControllerKind::AdaptiveFblLmpc => None,
    }
}

/// Signed |∫U dt| of the attitude tests, thesis Table 5.4 (`"step"`) and
/// Table 5.5 (`"sine"`), N·m·s.
pub fn attitude_effort_signed(test: &str, controller: ControllerKind) -> Option<U234> {
    use ControllerKind::*;
    match (test, controller) {
        ("step", Lmpc) => Some(u234(0.3071, 0.3339, 5.503e-16)),
        ("step", FblLmpc) => Some(u234(0.4572, 0.4572, 1.73e-14)),
        ("step", Nmpc) => Some(u234(1.827e-13, 1.827e-13, 1.5e-15)),
        ("sine", Lmpc) => Some(u234(1.391, 1.418, 0.001086)),
        ("sine", FblLmpc) => Some(u234(1.304, 1.329, 0.002483)),
        ("sine", Nmpc) => Some(u234(0.01314, 0.01314, 0.002676)),
        _ => None,
    }
}

/// Tracking RMSE in the thesis's unexplained "%", Tables 5.15 (circle),
/// 5.16 (helix), 5.17 (figure-eight, "infinity shape" there).
///
/// Taken from the comparison tables. The per-controller Tables 5.10 and 5.13
/// differ in the last digit for the helix (FBL+LMPC y 0.6605 vs 0.6608, NMPC y
/// 0.5556 vs 0.556); the comparison tables are used.
pub fn tracking_rmse_pct(trajectory: &str, controller: ControllerKind) -> Option<Xyz> {
    use ControllerKind::*;
    match (trajectory, controller) {
        ("circle", Lmpc) => Some(xyz(0.4164, 0.4855, 0.2317)),
        ("circle", FblLmpc) => Some(xyz(0.2145, 0.2755, 0.1723)),
        ("circle", Nmpc) => Some(xyz(0.1911, 0.2705, 0.1549)),
        ("helix", Lmpc) => Some(xyz(1.3963, 1.3978, 0.1278)),
        ("helix", FblLmpc) => Some(xyz(0.7664, 0.6608, 0.0613)),
        ("helix", Nmpc) => Some(xyz(0.5990, 0.556, 0.0138)),
        ("figure-eight", Lmpc) => Some(xyz(2.0951, 1.4084, 0.0854)),
        ("figure-eight", FblLmpc) => Some(xyz(0.3843, 0.3245, 0.0516)),
        ("figure-eight", Nmpc) => Some(xyz(0.2957, 0.2793, 0.0418)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ordering that must reproduce (docs/thesis.md, 'Comparing with the
    /// thesis') is the thesis's own: check the
    /// transcription keeps it (NMPC ≤ FBL+LMPC < LMPC on every axis and path).
    #[test]
    fn transcribed_tracking_figures_keep_the_thesis_ordering() {
        for path in ["circle", "helix", "figure-eight"] {
            let get = |c| tracking_rmse_pct(path, c).unwrap();
            let (l, f, n) = (
                get(ControllerKind::Lmpc),
                get(ControllerKind::FblLmpc),
                get(ControllerKind::Nmpc),
            );
            for (lv, fv, nv) in [(l.x, f.x, n.x), (l.y, f.y, n.y), (l.z, f.z, n.z)] {
                assert!(nv <= fv && fv < lv, "{path}: {nv} {fv} {lv}");
            }
        }
        assert!(tracking_rmse_pct("square", ControllerKind::Nmpc).is_none());
    }

    #[test]
    fn only_the_thesis_attitude_horizon_counts_as_its_settings() {
        let at = |ts_s, np, nc| are_attitude_settings(HorizonSettings { ts_s, np, nc });
        assert!(at(0.1, 20, 3));
        assert!(at(0.1 + 1e-15, 20, 3), "Ts read back from JSON");
        assert!(!at(0.01, 20, 3));
        assert!(!at(0.1, 30, 3));
        assert!(!at(0.1, 20, 6));
    }

    #[test]
    fn every_thesis_mpc_has_attitude_figures_and_the_fallback_none() {
        for c in ControllerKind::THESIS {
            assert!(step_transient(c).is_some());
            assert!(attitude_effort_signed("step", c).is_some());
            assert!(attitude_effort_signed("sine", c).is_some());
        }
        assert!(step_transient(ControllerKind::FallbackPd).is_none());
        assert!(attitude_effort_signed("ramp", ControllerKind::Lmpc).is_none());
    }
}
