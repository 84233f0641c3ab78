//! What a run's numbers say about the thesis's claims, computed once from
//! `metrics.json` so that `report.md` and the dashboard state the same
//! verdicts: the ordering NMPC ≤ FBL+LMPC < LMPC per path, how much of the
//! error the position feed-forward removes, how each controller degrades
//! under the angle disturbance, how often a torque sits at its limit, which
//! flights diverged, and how far LMPC's hover model leaves it from NMPC.
//! No text here: the callers format these with [`crate::format`].
//! The claims and the settings they hold for: docs/thesis.md.

pub mod load;
pub mod robustness;
pub mod thesis_gaps;

use robustness::RobustnessFindings;
use shared_types::outputs::{AttitudeMetrics, HorizonSettings, RunMetrics, TrackingMetrics};
use shared_types::{ControllerKind, thesis};
use std::collections::BTreeMap;

/// Everything the discussion of a run states.
#[derive(Debug, Clone, PartialEq)]
pub struct Findings {
    /// One per trajectory flown, by name.
    pub paths: Vec<PathFindings>,
    /// One per controller flown under the disturbance, by name.
    pub saturation: Vec<Saturation>,
    /// Tracking flights first, then attitude flights, in flight order.
    pub diverged: Vec<Diverged>,
    /// LMPC against NMPC on the attitude steps; `None` without the vehicle.
    pub model_gap: Option<ModelGap>,
    /// The attitude experiments' settings, by experiment name.
    pub attitude_settings: Vec<FamilySettings>,
    /// The flights beyond the thesis's regime.
    pub robustness: RobustnessFindings,
    /// Each MPC's compute per tick against its sample time.
    pub load: Vec<load::ControllerLoad>,
    /// Our attitude figures more than twice (or half) the thesis's.
    pub thesis_gaps: Vec<thesis_gaps::ThesisGap>,
}

/// The verdicts on one trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct PathFindings {
    pub trajectory: String,
    /// Present when all three MPCs flew it undisturbed and did not diverge.
    pub ordering: Option<Ordering>,
    /// One per MPC flown both with and without the feed-forward.
    pub feedforward: Vec<FeedForward>,
    /// One per MPC flown both undisturbed and disturbed.
    pub disturbance: Vec<Sensitivity>,
    /// Present when all three MPCs have a [`Sensitivity`].
    pub degradation: Option<Degradation>,
}

/// The thesis's ordering by horizontal RMSE (m), undisturbed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ordering {
    pub lmpc_m: f64,
    pub fbl_lmpc_m: f64,
    pub nmpc_m: f64,
    /// NMPC ≤ FBL+LMPC < LMPC.
    pub holds: bool,
    /// Best to worst, as a percentage of the worst.
    pub spread_pct: f64,
}

/// Horizontal RMSE without and with the path's velocity and acceleration fed
/// forward into the position loop: the part removed is the outer loop's lag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedForward {
    pub controller: ControllerKind,
    pub plain_m: f64,
    pub feedforward_m: f64,
    /// Change relative to `plain_m` (negative: feed-forward helped).
    pub change_pct: f64,
}

/// One controller under the largest angle disturbance it flew.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensitivity {
    pub controller: ControllerKind,
    pub sigma_rad: f64,
    pub plain_m: f64,
    pub disturbed: Disturbed,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Disturbed {
    Diverged,
    Flew {
        rmse_m: f64,
        /// Disturbed over undisturbed horizontal RMSE.
        ratio: f64,
    },
}

impl Sensitivity {
    /// Disturbed over undisturbed RMSE; a divergence is infinitely worse.
    pub fn ratio(&self) -> f64 {
        match self.disturbed {
            Disturbed::Diverged => f64::INFINITY,
            Disturbed::Flew { ratio, .. } => ratio,
        }
    }
}

/// The thesis's "LMPC and FBL+LMPC degrade more than NMPC", in RMSE ratios.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Degradation {
    pub holds: bool,
    /// |max(LMPC, FBL+LMPC) − NMPC| of the ratios, as a percentage of the
    /// undisturbed RMSE.
    pub largest_gap_pct: f64,
}

/// How often a torque of one controller sat at its limit under the
/// disturbance, over every path: chattering that RMSE alone hides.
#[derive(Debug, Clone, PartialEq)]
pub struct Saturation {
    /// As in `metrics.json` (a name the launcher does not know stays as is).
    pub controller: String,
    /// The largest share of ticks of any one torque in any one flight.
    pub worst_frac: f64,
    pub flights: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Diverged {
    pub flight: String,
    pub diagnosis: Option<String>,
}

/// The coupling terms LMPC's hover linearisation leaves out, for the run's
/// vehicle (thesis eq. 3.42's a1, a3, a5, and the rotor inertia).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    pub a1: f64,
    pub a3: f64,
    pub a5: f64,
    pub rotor_inertia_kg_m2: f64,
    /// 1/Ixx, 1/Iyy, 1/Izz (1/(kg·m²)).
    pub control_gains: [f64; 3],
}

/// LMPC's attitude RMSE relative to NMPC's on the 1 rad steps, per
/// experiment, beside the coupling that explains the gap.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelGap {
    pub steps: Vec<StepGap>,
    pub coupling: Coupling,
}

#[derive(Debug, Clone, PartialEq)]
pub struct StepGap {
    pub experiment: String,
    /// (LMPC − NMPC) / NMPC of the RMSE over the three angles.
    pub lmpc_over_nmpc_pct: f64,
}

/// The horizons one attitude experiment flew, and who flew each.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilySettings {
    pub experiment: String,
    /// In the order first flown; controllers as in `metrics.json`.
    pub groups: Vec<(HorizonSettings, Vec<String>)>,
    /// Every flight at the thesis's attitude settings, so that its figures
    /// compare.
    pub thesis_settings: bool,
}

impl Findings {
    /// The findings of `m`; `coupling` (of the run's vehicle) adds the model
    /// gap.
    pub fn new(m: &RunMetrics, coupling: Option<Coupling>) -> Self {
        let mut trajectories: Vec<&str> =
            m.tracking.iter().map(|r| r.trajectory.as_str()).collect();
        trajectories.sort_unstable();
        trajectories.dedup();
        Self {
            paths: trajectories
                .into_iter()
                .map(|t| PathFindings::new(&m.tracking, t))
                .collect(),
            saturation: saturation(&m.tracking),
            diverged: diverged(m),
            model_gap: coupling
                .map(|coupling| ModelGap {
                    steps: step_gaps(&m.attitude),
                    coupling,
                })
                .filter(|g| !g.steps.is_empty()),
            attitude_settings: attitude_settings(&m.attitude),
            robustness: RobustnessFindings::new(&m.robustness),
            load: load::load(m),
            thesis_gaps: thesis_gaps::thesis_gaps(&m.attitude),
        }
    }
}

/// The experiment a flight belongs to: the first part of its name.
pub fn experiment_of(flight: &str) -> &str {
    flight.split('/').next().unwrap_or(flight)
}

/// A flight the thesis's tracking figures compare with: no disturbance, no
/// feed-forward (the thesis flew neither).
pub fn compares_with_thesis(r: &TrackingMetrics) -> bool {
    r.disturbance_sigma_rad == 0.0 && !r.position_feedforward
}

/// Horizontal RMSE, the quantity the thesis's ordering is about.
pub fn xy_rmse(r: &TrackingMetrics) -> f64 {
    r.rmse_m.x.hypot(r.rmse_m.y)
}

/// `part` of `whole` in percent, safe for a zero `whole`.
fn percent_of(part: f64, whole: f64) -> f64 {
    100.0 * part / whole.max(f64::MIN_POSITIVE)
}

impl PathFindings {
    fn new(rows: &[TrackingMetrics], trajectory: &str) -> Self {
        let flights = Flights { rows, trajectory };
        let nominal = |k| flights.rmse(k, |r| compares_with_thesis(r) && !r.diverged);
        let ordering = match ControllerKind::THESIS.map(nominal) {
            [Some(l), Some(f), Some(n)] => Some(Ordering::new(l, f, n)),
            _ => None,
        };
        let feedforward = ControllerKind::THESIS
            .into_iter()
            .filter_map(|k| {
                let ff = flights.rmse(k, |r| {
                    r.disturbance_sigma_rad == 0.0 && r.position_feedforward && !r.diverged
                });
                Some(FeedForward::new(k, nominal(k)?, ff?))
            })
            .collect();
        let disturbance: Vec<Sensitivity> = ControllerKind::THESIS
            .into_iter()
            .filter_map(|k| Some(Sensitivity::new(k, nominal(k)?, flights.most_disturbed(k)?)))
            .collect();
        let degradation = match disturbance.as_slice() {
            [l, f, n] => Some(Degradation::new(l.ratio(), f.ratio(), n.ratio())),
            _ => None,
        };
        Self {
            trajectory: trajectory.to_string(),
            ordering,
            feedforward,
            disturbance,
            degradation,
        }
    }
}

/// The tracking flights of one trajectory.
struct Flights<'a> {
    rows: &'a [TrackingMetrics],
    trajectory: &'a str,
}

impl<'a> Flights<'a> {
    fn of(&self, k: ControllerKind) -> impl Iterator<Item = &'a TrackingMetrics> {
        let trajectory = self.trajectory;
        self.rows
            .iter()
            .filter(move |r| r.trajectory == trajectory && r.controller == k.name())
    }

    /// Horizontal RMSE of `k`'s first flight that `pred` accepts.
    fn rmse(&self, k: ControllerKind, pred: impl Fn(&TrackingMetrics) -> bool) -> Option<f64> {
        self.of(k).find(|r| pred(r)).map(xy_rmse)
    }

    /// `k`'s flight with the largest disturbance, without feed-forward.
    fn most_disturbed(&self, k: ControllerKind) -> Option<&'a TrackingMetrics> {
        self.of(k)
            .filter(|r| r.disturbance_sigma_rad > 0.0 && !r.position_feedforward)
            .max_by(|a, b| a.disturbance_sigma_rad.total_cmp(&b.disturbance_sigma_rad))
    }
}

impl Ordering {
    fn new(lmpc_m: f64, fbl_lmpc_m: f64, nmpc_m: f64) -> Self {
        let worst = lmpc_m.max(fbl_lmpc_m).max(nmpc_m);
        let best = lmpc_m.min(fbl_lmpc_m).min(nmpc_m);
        Self {
            lmpc_m,
            fbl_lmpc_m,
            nmpc_m,
            holds: nmpc_m <= fbl_lmpc_m && fbl_lmpc_m < lmpc_m,
            spread_pct: percent_of(worst - best, worst),
        }
    }

    /// The three controllers, best (lowest RMSE) first.
    pub fn ranking(&self) -> [(ControllerKind, f64); 3] {
        let mut r = [
            (ControllerKind::Lmpc, self.lmpc_m),
            (ControllerKind::FblLmpc, self.fbl_lmpc_m),
            (ControllerKind::Nmpc, self.nmpc_m),
        ];
        r.sort_by(|a, b| a.1.total_cmp(&b.1));
        r
    }
}

impl FeedForward {
    fn new(controller: ControllerKind, plain_m: f64, feedforward_m: f64) -> Self {
        Self {
            controller,
            plain_m,
            feedforward_m,
            change_pct: percent_of(feedforward_m - plain_m, plain_m),
        }
    }
}

impl Sensitivity {
    fn new(controller: ControllerKind, plain_m: f64, d: &TrackingMetrics) -> Self {
        let disturbed = if d.diverged {
            Disturbed::Diverged
        } else {
            Disturbed::Flew {
                rmse_m: xy_rmse(d),
                ratio: xy_rmse(d) / plain_m.max(f64::MIN_POSITIVE),
            }
        };
        Self {
            controller,
            sigma_rad: d.disturbance_sigma_rad,
            plain_m,
            disturbed,
        }
    }
}

impl Degradation {
    fn new(lmpc: f64, fbl_lmpc: f64, nmpc: f64) -> Self {
        Self {
            holds: lmpc > nmpc && fbl_lmpc > nmpc,
            largest_gap_pct: 100.0 * (lmpc.max(fbl_lmpc) - nmpc).abs(),
        }
    }
}

fn saturation(rows: &[TrackingMetrics]) -> Vec<Saturation> {
    let mut by: BTreeMap<&str, (f64, usize)> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.disturbance_sigma_rad > 0.0) {
        let s = r.torque_sat_frac;
        let e = by.entry(r.controller.as_str()).or_default();
        e.0 = e.0.max(s.u2.max(s.u3).max(s.u4));
        e.1 += 1;
    }
    by.into_iter()
        .map(|(c, (worst_frac, flights))| Saturation {
            controller: c.to_string(),
            worst_frac,
            flights,
        })
        .collect()
}

fn diverged(m: &RunMetrics) -> Vec<Diverged> {
    let tracking = m
        .tracking
        .iter()
        .map(|r| (r.diverged, &r.flight, &r.diagnosis));
    let attitude = m
        .attitude
        .iter()
        .map(|r| (r.diverged, &r.flight, &r.diagnosis));
    tracking
        .chain(attitude)
        .filter(|(d, ..)| *d)
        .map(|(_, flight, diagnosis)| Diverged {
            flight: flight.clone(),
            diagnosis: diagnosis.clone(),
        })
        .collect()
}

fn step_gaps(rows: &[AttitudeMetrics]) -> Vec<StepGap> {
    let rmse = |r: &AttitudeMetrics| {
        let e = r.rmse_rad;
        (e.roll.powi(2) + e.pitch.powi(2) + e.yaw.powi(2)).sqrt()
    };
    let steps_of = |k: ControllerKind| {
        rows.iter()
            .filter(move |r| r.test == "step" && r.controller == k.name())
    };
    steps_of(ControllerKind::Lmpc)
        .filter_map(|l| {
            let experiment = experiment_of(&l.flight);
            let n =
                steps_of(ControllerKind::Nmpc).find(|r| experiment_of(&r.flight) == experiment)?;
            Some(StepGap {
                experiment: experiment.to_string(),
                lmpc_over_nmpc_pct: percent_of(rmse(l) - rmse(n), rmse(n)),
            })
        })
        .collect()
}

fn attitude_settings(rows: &[AttitudeMetrics]) -> Vec<FamilySettings> {
    let mut families: BTreeMap<&str, Vec<&AttitudeMetrics>> = BTreeMap::new();
    for r in rows {
        families
            .entry(experiment_of(&r.flight))
            .or_default()
            .push(r);
    }
    families
        .into_iter()
        .map(|(experiment, rows)| {
            let mut groups: Vec<(HorizonSettings, Vec<String>)> = Vec::new();
            for r in &rows {
                let s = settings_of(r);
                match groups.iter_mut().find(|(g, _)| *g == s) {
                    Some((_, who)) if !who.contains(&r.controller) => {
                        who.push(r.controller.clone())
                    }
                    Some(_) => {}
                    None => groups.push((s, vec![r.controller.clone()])),
                }
            }
            FamilySettings {
                experiment: experiment.to_string(),
                groups,
                thesis_settings: rows
                    .iter()
                    .all(|r| thesis::are_attitude_settings(settings_of(r))),
            }
        })
        .collect()
}

fn settings_of(r: &AttitudeMetrics) -> HorizonSettings {
    HorizonSettings {
        ts_s: r.ts_s,
        np: r.np,
        nc: r.nc,
    }
}

#[cfg(test)]
mod tests;
