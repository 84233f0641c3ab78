//! Verdicts on the flights beyond the thesis (docs/robustness.md): per
//! experiment, which controller came through best by the measure that
//! experiment is about, by how much, which failed, and what offset-free
//! control changed. A single draw of a deterministic disturbance has no
//! spread to test against, so a difference counts only above a stated
//! practical threshold.

use shared_types::outputs::{RobustnessMetrics, TimedRecovery};

/// Below this spread, best against worst, controllers are called tied, %.
pub const PRACTICAL_THRESHOLD_PCT: f64 = 5.0;

/// What an experiment's controllers are ranked by.
#[derive(Debug, Clone, PartialEq)]
pub enum Measure {
    /// Peak 3-D error after the first timed disturbance (its description), m.
    PeakAfter(String),
    /// RMSE of the whole flight, in `unit`.
    Rmse { unit: String },
}

/// The controllers of one experiment at one offset-free setting.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranking {
    pub experiment: String,
    pub reference: String,
    pub offset_free: bool,
    pub rotor_limits: String,
    pub measure: Measure,
    /// Controllers that did not fail, best first, with their value.
    pub order: Vec<(String, f64)>,
    /// Worst over best, as a percentage above the best.
    pub spread_pct: f64,
    /// Above [`PRACTICAL_THRESHOLD_PCT`].
    pub decisive: bool,
    /// Controllers that failed, with why.
    pub failed: Vec<(String, String)>,
}

/// One controller flown with and without offset-free control.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetFree {
    pub experiment: String,
    pub reference: String,
    pub controller: String,
    /// The first timed disturbance, without and with.
    pub without: TimedRecovery,
    pub with: TimedRecovery,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobustnessFindings {
    pub rankings: Vec<Ranking>,
    pub offset_free: Vec<OffsetFree>,
}

/// Flights compared with each other: one experiment, one reference, one
/// setting of offset-free control and of the rotor limits.
type Group<'a> = (&'a str, &'a str, bool, &'a str);

fn group(r: &RobustnessMetrics) -> Group<'_> {
    (&r.experiment, &r.reference, r.offset_free, &r.rotor_limits)
}

impl RobustnessFindings {
    pub fn new(rows: &[RobustnessMetrics]) -> Self {
        let mut groups: Vec<Group> = Vec::new();
        for g in rows.iter().map(group) {
            if !groups.contains(&g) {
                groups.push(g);
            }
        }
        Self {
            rankings: groups
                .into_iter()
                .filter_map(|g| {
                    let members: Vec<&RobustnessMetrics> =
                        rows.iter().filter(|r| group(r) == g).collect();
                    Ranking::new(&members)
                })
                .collect(),
            offset_free: offset_free(rows),
        }
    }
}

impl Ranking {
    /// `None` for a group of one controller: nothing to compare.
    fn new(members: &[&RobustnessMetrics]) -> Option<Self> {
        let first = members.first()?;
        if members.len() < 2 {
            return None;
        }
        let measure = match first.recoveries.first() {
            Some(r) => Measure::PeakAfter(r.what.clone()),
            None => Measure::Rmse {
                unit: first.unit.clone(),
            },
        };
        let value = |r: &RobustnessMetrics| match &measure {
            Measure::PeakAfter(_) => r.recoveries.first().map(|x| x.recovery.peak_err_m),
            Measure::Rmse { .. } => Some(r.rmse),
        };
        let mut order: Vec<(String, f64)> = members
            .iter()
            .filter(|r| !r.failed)
            .filter_map(|r| Some((r.controller.clone(), value(r)?)))
            .collect();
        order.sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread_pct = match (order.first(), order.last()) {
            (Some(best), Some(worst)) if order.len() > 1 => {
                100.0 * (worst.1 - best.1) / best.1.max(f64::MIN_POSITIVE)
            }
            _ => 0.0,
        };
        Some(Self {
            experiment: first.experiment.clone(),
            reference: first.reference.clone(),
            offset_free: first.offset_free,
            rotor_limits: first.rotor_limits.clone(),
            measure,
            decisive: spread_pct > PRACTICAL_THRESHOLD_PCT,
            spread_pct,
            failed: members
                .iter()
                .filter(|r| r.failed)
                .map(|r| (r.controller.clone(), r.failure.clone().unwrap_or_default()))
                .collect(),
            order,
        })
    }
}

/// Pairs of flights that differ only in offset-free control.
fn offset_free(rows: &[RobustnessMetrics]) -> Vec<OffsetFree> {
    rows.iter()
        .filter(|r| !r.offset_free && !r.failed)
        .filter_map(|without| {
            let (e, reference, _, limits) = group(without);
            let with = rows.iter().find(|r| {
                group(r) == (e, reference, true, limits)
                    && r.controller == without.controller
                    && !r.failed
            })?;
            Some(OffsetFree {
                experiment: without.experiment.clone(),
                reference: without.reference.clone(),
                controller: without.controller.clone(),
                without: without.recoveries.first()?.clone(),
                with: with.recoveries.first()?.clone(),
            })
        })
        .collect()
}
