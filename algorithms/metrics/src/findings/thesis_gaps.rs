//! Where our attitude figures at the thesis's settings differ from the
//! thesis's by more than a factor of two (overshoot and settling, Tables
//! 5.1–5.3; the signed effort, Tables 5.4–5.5), and what in the run tests
//! a cause: the same quantity at the controller's samples instead of the
//! plant's trace, and the same test flown at other settings. A gap no test
//! brings within the factor is unexplained.

use super::experiment_of;
use shared_types::outputs::{AttitudeMetrics, Rpy, U234};
use shared_types::{ControllerKind, thesis};

/// A gap is a ratio beyond this, either way.
pub const GAP_FACTOR: f64 = 2.0;
/// Overshoots closer than this (percentage points) are not a gap whatever
/// their ratio: 0.4 % against the thesis's 0 % is no finding.
const OVERSHOOT_FLOOR_PCT: f64 = 1.0;
/// A signed effort below this (N·m·s) is the cancellation to about 0, not a
/// figure (docs/thesis.md, 'Metrics').
const EFFORT_FLOOR: f64 = 1e-3;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Overshoot (%) of roll, pitch or yaw (0, 1, 2).
    Overshoot(usize),
    /// 2 % settling time (s).
    Settling(usize),
    /// Signed |∫U dt| (N·m·s) of U2, U3 or U4 (0, 1, 2).
    Effort(usize),
}

#[derive(Debug, Clone, PartialEq)]
pub struct ThesisGap {
    /// Our flight at the thesis's attitude settings.
    pub flight: String,
    pub controller: ControllerKind,
    pub quantity: Quantity,
    /// `None`: never settles.
    pub ours: Option<f64>,
    pub thesis: f64,
    /// The larger over the smaller; infinite when one is 0 or never.
    pub factor: f64,
    /// What the run has that tests a cause.
    pub tests: Vec<GapTest>,
}

impl ThesisGap {
    /// Whether a test brings the quantity within [`GAP_FACTOR`] of the thesis.
    pub fn explained(&self) -> bool {
        self.tests.iter().any(|t| t.closes)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct GapTest {
    /// What differs from our figure: "at the controller's samples", or the
    /// settings "Ts 0.01 s, Np 30, Nc 3".
    pub varies: String,
    pub flight: String,
    pub value: Option<f64>,
    /// Within [`GAP_FACTOR`] of the thesis.
    pub closes: bool,
}

/// Every gap of `rows`, in flight order.
pub fn thesis_gaps(rows: &[AttitudeMetrics]) -> Vec<ThesisGap> {
    let mut gaps = Vec::new();
    for r in rows.iter().filter(|r| at_thesis_settings(r)) {
        let Some(controller) = ControllerKind::from_name(&r.controller) else {
            continue;
        };
        let transient = (r.test == "step")
            .then(|| thesis::step_transient(controller))
            .flatten();
        let effort = thesis::attitude_effort_signed(&r.test, controller);
        let mut candidates: Vec<(Quantity, f64)> = Vec::new();
        if let Some(t) = transient {
            for axis in 0..3 {
                candidates.push((Quantity::Overshoot(axis), pick(&t.overshoot_pct, axis)));
                candidates.push((Quantity::Settling(axis), pick(&t.settling_s, axis)));
            }
        }
        if let Some(e) = effort {
            candidates.extend((0..3).map(|i| (Quantity::Effort(i), input(&e, i))));
        }
        for (quantity, theirs) in candidates {
            let ours = value(r, quantity);
            if !is_gap(quantity, ours, theirs, r.ts_s) {
                continue;
            }
            gaps.push(ThesisGap {
                flight: r.flight.clone(),
                controller,
                quantity,
                ours,
                thesis: theirs,
                factor: factor(ours, theirs),
                tests: tests(r, rows, quantity, theirs),
            });
        }
    }
    gaps
}

fn at_thesis_settings(r: &AttitudeMetrics) -> bool {
    !r.diverged
        && thesis::are_attitude_settings(shared_types::outputs::HorizonSettings {
            ts_s: r.ts_s,
            np: r.np,
            nc: r.nc,
        })
}

fn pick<T: Copy>(v: &Rpy<T>, axis: usize) -> T {
    [v.roll, v.pitch, v.yaw][axis]
}

fn input(u: &U234, i: usize) -> f64 {
    [u.u2, u.u3, u.u4][i]
}

fn value(r: &AttitudeMetrics, q: Quantity) -> Option<f64> {
    match q {
        Quantity::Overshoot(a) => Some(pick(&r.overshoot_pct, a)),
        Quantity::Settling(a) => pick(&r.settling_s, a),
        Quantity::Effort(i) => Some(input(&r.effort_signed_abs, i)),
    }
}

fn factor(ours: Option<f64>, theirs: f64) -> f64 {
    match ours {
        Some(o) if o > 0.0 && theirs > 0.0 => (o / theirs).max(theirs / o),
        Some(o) if o == theirs => 1.0,
        _ => f64::INFINITY,
    }
}

/// Beyond the factor, and by more than the quantity's resolution: a
/// percentage point of overshoot, one sample of settling, the effort's
/// cancellation floor.
fn is_gap(q: Quantity, ours: Option<f64>, theirs: f64, ts_s: f64) -> bool {
    if factor(ours, theirs) <= GAP_FACTOR {
        return false;
    }
    let Some(o) = ours else { return true };
    match q {
        Quantity::Overshoot(_) => (o - theirs).abs() >= OVERSHOOT_FLOOR_PCT,
        Quantity::Settling(_) => (o - theirs).abs() > ts_s,
        Quantity::Effort(_) => o.max(theirs) >= EFFORT_FLOOR,
    }
}

fn tests(r: &AttitudeMetrics, rows: &[AttitudeMetrics], q: Quantity, theirs: f64) -> Vec<GapTest> {
    let test = |varies: String, flight: &str, value: Option<f64>| GapTest {
        varies,
        flight: flight.to_string(),
        value,
        closes: factor(value, theirs) <= GAP_FACTOR,
    };
    let mut out = Vec::new();
    if let (Quantity::Overshoot(a), Some(_)) = (q, r.trace_step_s) {
        let sampled = Some(pick(&r.overshoot_sampled_pct, a));
        out.push(test(
            "at the controller's samples".into(),
            &r.flight,
            sampled,
        ));
    }
    let subject = |x: &AttitudeMetrics| (x.test.clone(), x.controller.clone());
    for other in rows.iter().filter(|x| {
        !x.diverged
            && subject(x) == subject(r)
            && experiment_of(&x.flight) != experiment_of(&r.flight)
            && (x.ts_s, x.np, x.nc) != (r.ts_s, r.np, r.nc)
    }) {
        let varies = format!(
            "Ts {} s, Np {}, Nc {}",
            crate::format::num(other.ts_s),
            other.np,
            other.nc
        );
        out.push(test(varies, &other.flight, value(other, q)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::thesis::ATTITUDE_SETTINGS;

    /// A step flight with the thesis's figures but for its roll overshoot.
    fn step(flight: &str, controller: &str, ts_s: f64, overshoot_roll: f64) -> AttitudeMetrics {
        let k = ControllerKind::from_name(controller).unwrap();
        let t = thesis::step_transient(k).unwrap();
        AttitudeMetrics {
            flight: flight.into(),
            test: "step".into(),
            controller: controller.into(),
            trace_step_s: Some(0.001),
            overshoot_pct: Rpy {
                roll: overshoot_roll,
                ..t.overshoot_pct
            },
            overshoot_sampled_pct: Rpy {
                roll: overshoot_roll * 0.9,
                ..t.overshoot_pct
            },
            settling_s: Rpy {
                roll: Some(t.settling_s.roll),
                pitch: Some(t.settling_s.pitch),
                yaw: Some(t.settling_s.yaw),
            },
            effort_signed_abs: thesis::attitude_effort_signed("step", k).unwrap(),
            ts_s,
            np: ATTITUDE_SETTINGS.np,
            nc: ATTITUDE_SETTINGS.nc,
            ..Default::default()
        }
    }

    #[test]
    fn a_gap_beyond_twice_is_listed_with_what_tests_it_and_a_small_one_is_not() {
        // LMPC's roll overshoot: the thesis says 54.9 %.
        let rows = vec![
            step("attitude-thesis/step/lmpc", "lmpc", 0.1, 5.0),
            step("attitude-tracking/step/lmpc", "lmpc", 0.01, 40.0),
            step("attitude-thesis/step/nmpc", "nmpc", 0.1, 6.0),
        ];
        let gaps = thesis_gaps(&rows);
        assert_eq!(gaps.len(), 1, "{gaps:#?}");
        let g = &gaps[0];
        assert_eq!(
            (g.flight.as_str(), g.quantity, g.ours),
            (
                "attitude-thesis/step/lmpc",
                Quantity::Overshoot(0),
                Some(5.0)
            )
        );
        assert!((g.factor - 54.9 / 5.0).abs() < 1e-12);
        // The samples do not explain it; the smaller sample time does.
        let varies: Vec<(&str, bool)> = g
            .tests
            .iter()
            .map(|t| (t.varies.as_str(), t.closes))
            .collect();
        assert_eq!(
            varies,
            [
                ("at the controller's samples", false),
                ("Ts 0.01 s, Np 20, Nc 3", true)
            ]
        );
        assert!(g.explained());
        // NMPC's 6 % against 4 %: 1.5×, no gap.
    }

    #[test]
    fn without_a_test_that_closes_it_a_gap_is_unexplained() {
        let gaps = thesis_gaps(&[step("a/step/lmpc", "lmpc", 0.1, 5.0)]);
        assert_eq!(gaps.len(), 1);
        assert!(!gaps[0].explained());
    }

    #[test]
    fn a_figure_at_other_settings_or_near_zero_is_no_gap() {
        // Not at the thesis's settings: its figures do not compare.
        assert!(thesis_gaps(&[step("a/step/lmpc", "lmpc", 0.01, 5.0)]).is_empty());
        // 0.4 % against the thesis's 0 %: infinitely far in ratio, nothing in fact.
        let mut r = step("a/step/lmpc", "lmpc", 0.1, 54.9);
        r.overshoot_pct.yaw = 0.4;
        assert!(thesis_gaps(&[r.clone()]).is_empty());
        // Never settling is a gap.
        r.settling_s.pitch = None;
        let gaps = thesis_gaps(&[r]);
        assert_eq!(gaps.len(), 1);
        assert_eq!(
            (gaps[0].quantity, gaps[0].ours),
            (Quantity::Settling(1), None)
        );
        assert!(gaps[0].factor.is_infinite());
    }
}
