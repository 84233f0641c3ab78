//! A sweep directory of `quadmpc sweep` (docs/robustness.md, 'Sweeps'):
//! `summary.json` and `rows.csv`, and what the sweep page draws from them:
//! per case and controller the RMSE distribution (sorted values, box-plot
//! quartiles), the failure map over two swept parameters, and the paired
//! comparisons.

use super::LoadError;
use serde::{Deserialize, Serialize};
use shared_types::sweep::{
    CaseSummary, Comparison, ControllerSummary, SUMMARY_SCHEMA, SweepRow, SweepSummary,
};
#[cfg(not(target_arch = "wasm32"))]
use std::path::Path;

pub const SUMMARY_FILE: &str = "summary.json";
pub const ROWS_FILE: &str = "rows.csv";

/// `GET /api/sweeps/{id}` of `quadmpc serve`: a sweep directory's two files as one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepData {
    pub summary: SweepSummary,
    pub rows: Vec<SweepRow>,
}

/// One entry of `GET /api/sweeps`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepListing {
    /// Directory name under the served directory; the `{id}` of `/api/sweeps/{id}`.
    pub id: String,
    pub scenario: String,
    pub samples: u32,
    pub samples_flown: u32,
    pub complete: bool,
}

/// A drawn parameter: its column in rows.csv and how to read it from a row.
#[derive(Clone, Copy)]
pub struct Param {
    pub name: &'static str,
    pub value: fn(&SweepRow) -> Option<f64>,
}

impl std::fmt::Debug for Param {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for Param {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

/// The drawn parameters in the column order of rows.csv.
pub const PARAMS: [Param; 12] = [
    Param {
        name: "mass_scale",
        value: |r| r.mass_scale,
    },
    Param {
        name: "inertia_scale",
        value: |r| r.inertia_scale,
    },
    Param {
        name: "payload_kg",
        value: |r| r.payload_kg,
    },
    Param {
        name: "payload_at_s",
        value: |r| r.payload_at_s,
    },
    Param {
        name: "wind_speed_m_s",
        value: |r| r.wind_speed_m_s,
    },
    Param {
        name: "wind_direction_rad",
        value: |r| r.wind_direction_rad,
    },
    Param {
        name: "turbulence_w20_m_s",
        value: |r| r.turbulence_w20_m_s,
    },
    Param {
        name: "gust_at_s",
        value: |r| r.gust_at_s,
    },
    Param {
        name: "push_at_s",
        value: |r| r.push_at_s,
    },
    Param {
        name: "push_scale",
        value: |r| r.push_scale,
    },
    Param {
        name: "start_roll_rad",
        value: |r| r.start_roll_rad,
    },
    Param {
        name: "start_pitch_rad",
        value: |r| r.start_pitch_rad,
    },
];

/// What the failure map of a case is drawn over.
#[derive(Debug, Clone, PartialEq)]
pub enum MapAxes {
    /// The first two drawn parameters that vary: x and y.
    Two(Param, Param),
    /// Only one varies: sample index along x, the parameter along y.
    One(Param),
    /// None varies (a deterministic sweep, or draws that are all constant).
    Constant,
}

/// One flight on the failure map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    pub x: f64,
    pub y: f64,
    pub failed: bool,
}

/// Box-plot figures of a sample: quartiles by linear interpolation between
/// order statistics, whiskers at the furthest values within 1.5 IQR of the
/// box, and the values beyond them.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxStats {
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub whisker_lo: f64,
    pub whisker_hi: f64,
    pub outliers: Vec<f64>,
}

/// One controller within a case.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerView {
    pub summary: ControllerSummary,
    /// RMSE of the flights that finished, ascending (an empirical CDF).
    pub rmse_sorted: Vec<f64>,
    /// `None` when no flight finished.
    pub rmse_box: Option<BoxStats>,
    /// Flights flown, failed or not.
    pub flights: usize,
    /// Every flight of this controller, placed by [`CaseView::axes`].
    pub map: Vec<MapPoint>,
}

/// One case: every controller on the same samples.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseView {
    pub case: String,
    /// "m" or "rad".
    pub unit: String,
    pub controllers: Vec<ControllerView>,
    pub axes: MapAxes,
    /// The case's paired differences of RMSE and max error, in summary order.
    pub differences: Vec<Comparison>,
    /// The case's failure-rate comparisons (McNemar), shown as text.
    pub failure_tests: Vec<Comparison>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SweepModel {
    pub summary: SweepSummary,
    /// In the order of `summary.cases`.
    pub cases: Vec<CaseView>,
}

impl SweepModel {
    /// Reads `DIR/summary.json` and `DIR/rows.csv`.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn load(dir: &Path) -> Result<Self, LoadError> {
        let read = |file: &'static str| {
            let path = dir.join(file);
            if !path.is_file() {
                return Err(LoadError::NoSweep {
                    dir: dir.to_path_buf(),
                    file,
                });
            }
            let text = std::fs::read_to_string(&path).map_err(|source| LoadError::Io {
                path: path.clone(),
                source,
            })?;
            Ok((path.display().to_string(), text))
        };
        let (summary_path, summary) = read(SUMMARY_FILE)?;
        let (rows_path, rows) = read(ROWS_FILE)?;
        Self::from_parts(
            parse_summary(&summary_path, &summary)?,
            parse_rows(&rows_path, &rows)?,
        )
    }

    /// The model of a sweep's summary and rows; a row of a case or
    /// controller that the summary does not list is an error.
    pub fn from_parts(summary: SweepSummary, rows: Vec<SweepRow>) -> Result<Self, LoadError> {
        if let Some(r) = rows.iter().find(|r| controller_of(&summary, r).is_none()) {
            return Err(LoadError::Sweep {
                file: ROWS_FILE.into(),
                message: format!(
                    "sample {}: case \"{}\" with controller \"{}\" is not in {SUMMARY_FILE}",
                    r.sample, r.case, r.controller
                ),
            });
        }
        let cases = summary
            .cases
            .iter()
            .map(|c| CaseView::new(c, &summary.comparisons, &rows))
            .collect();
        Ok(Self { summary, cases })
    }
}

fn controller_of<'s>(summary: &'s SweepSummary, r: &SweepRow) -> Option<&'s ControllerSummary> {
    summary
        .cases
        .iter()
        .find(|c| c.case == r.case)?
        .controllers
        .iter()
        .find(|c| c.controller == r.controller)
}

/// Parses `summary.json` (`origin` names it in errors) and checks its schema.
pub fn parse_summary(origin: &str, text: &str) -> Result<SweepSummary, LoadError> {
    let err = |message: String| LoadError::Sweep {
        file: origin.to_string(),
        message,
    };
    let summary: SweepSummary =
        serde_json::from_str(text).map_err(|e| err(format!("not a sweep summary: {e}")))?;
    if summary.schema != SUMMARY_SCHEMA {
        return Err(err(format!(
            "schema \"{}\", expected \"{SUMMARY_SCHEMA}\"",
            summary.schema
        )));
    }
    Ok(summary)
}

/// Parses `rows.csv` (`origin` names it in errors); every error names the line.
pub fn parse_rows(origin: &str, text: &str) -> Result<Vec<SweepRow>, LoadError> {
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    reader
        .deserialize::<SweepRow>()
        .map(|record| {
            record.map_err(|e| {
                // Record 0 is the header on line 1 (no field spans lines).
                let line = e
                    .position()
                    .map(|p| format!("line {}: ", p.record() + 1))
                    .unwrap_or_default();
                LoadError::Sweep {
                    file: origin.to_string(),
                    message: format!("{line}{e}"),
                }
            })
        })
        .collect()
}

impl CaseView {
    fn new(case: &CaseSummary, comparisons: &[Comparison], rows: &[SweepRow]) -> Self {
        let rows: Vec<&SweepRow> = rows.iter().filter(|r| r.case == case.case).collect();
        let axes = map_axes(&rows);
        let controllers = case
            .controllers
            .iter()
            .map(|c| {
                let own: Vec<&SweepRow> = rows
                    .iter()
                    .copied()
                    .filter(|r| r.controller == c.controller)
                    .collect();
                ControllerView::new(c, &own, &axes)
            })
            .collect();
        let of_case = |metrics: &[&str]| -> Vec<Comparison> {
            comparisons
                .iter()
                .filter(|c| c.case == case.case && metrics.contains(&c.metric.as_str()))
                .cloned()
                .collect()
        };
        Self {
            case: case.case.clone(),
            unit: case.unit.clone(),
            controllers,
            axes,
            differences: of_case(&["rmse", "max_err"]),
            failure_tests: of_case(&["failures"]),
        }
    }
}

impl ControllerView {
    fn new(summary: &ControllerSummary, rows: &[&SweepRow], axes: &MapAxes) -> Self {
        let mut rmse_sorted: Vec<f64> = rows
            .iter()
            .filter(|r| !r.failed && r.rmse.is_finite())
            .map(|r| r.rmse)
            .collect();
        rmse_sorted.sort_by(f64::total_cmp);
        Self {
            summary: summary.clone(),
            rmse_box: box_stats(&rmse_sorted),
            rmse_sorted,
            flights: rows.len(),
            map: rows.iter().filter_map(|r| map_point(r, axes)).collect(),
        }
    }
}

/// The first two drawn parameters with more than one value over `rows`.
fn map_axes(rows: &[&SweepRow]) -> MapAxes {
    let varies = |p: &Param| {
        let mut values = rows.iter().filter_map(|r| (p.value)(r));
        values
            .next()
            .is_some_and(|first| values.any(|v| v != first))
    };
    let mut varying = PARAMS.iter().filter(|p| varies(p)).copied();
    match (varying.next(), varying.next()) {
        (Some(x), Some(y)) => MapAxes::Two(x, y),
        (Some(y), None) => MapAxes::One(y),
        _ => MapAxes::Constant,
    }
}

fn map_point(r: &SweepRow, axes: &MapAxes) -> Option<MapPoint> {
    let (x, y) = match axes {
        MapAxes::Two(x, y) => ((x.value)(r)?, (y.value)(r)?),
        MapAxes::One(y) => (f64::from(r.sample), (y.value)(r)?),
        MapAxes::Constant => return None,
    };
    Some(MapPoint {
        x,
        y,
        failed: r.failed,
    })
}

/// The `p`-quantile of ascending `sorted` (not empty), interpolating
/// linearly between order statistics.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = p * (sorted.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Box-plot figures of ascending `sorted`; `None` when it is empty.
pub fn box_stats(sorted: &[f64]) -> Option<BoxStats> {
    if sorted.is_empty() {
        return None;
    }
    let (q1, median, q3) = (
        quantile(sorted, 0.25),
        quantile(sorted, 0.5),
        quantile(sorted, 0.75),
    );
    let reach = 1.5 * (q3 - q1);
    let inside = |v: &&f64| (q1 - reach..=q3 + reach).contains(*v);
    let within: Vec<f64> = sorted.iter().filter(inside).copied().collect();
    Some(BoxStats {
        q1,
        median,
        q3,
        // The box's own ends are always inside, so `within` is not empty.
        whisker_lo: within[0],
        whisker_hi: within[within.len() - 1],
        outliers: sorted.iter().filter(|v| !inside(v)).copied().collect(),
    })
}

/// The steps of the empirical CDF of ascending `sorted` among `n` flights
/// (the others failed: worse than any value): (value, share of the `n` at
/// or below it), starting from 0 at the smallest value.
pub fn cdf_steps(sorted: &[f64], n: usize) -> Vec<[f64; 2]> {
    let n = n as f64;
    let mut points = Vec::with_capacity(2 * sorted.len());
    for (i, &v) in sorted.iter().enumerate() {
        points.push([v, i as f64 / n]);
        points.push([v, (i + 1) as f64 / n]);
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_interpolate_and_outliers_lie_beyond_the_whiskers() {
        // q1 = 2, median = 3, q3 = 4 (IQR 2): whiskers may reach −1 and 7.
        let b = box_stats(&[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        assert_eq!((b.q1, b.median, b.q3), (2.0, 3.0, 4.0));
        assert_eq!((b.whisker_lo, b.whisker_hi), (1.0, 5.0));
        assert!(b.outliers.is_empty());

        let b = box_stats(&[1.0, 2.0, 3.0, 4.0, 20.0]).unwrap();
        assert_eq!((b.whisker_lo, b.whisker_hi), (1.0, 4.0));
        assert_eq!(b.outliers, [20.0]);

        // Between order statistics: h = 0.25 · 3 = 0.75.
        assert_eq!(quantile(&[0.0, 4.0, 8.0, 12.0], 0.25), 3.0);
        assert!(box_stats(&[]).is_none());
    }

    #[test]
    fn the_cdf_rises_by_one_over_n_at_each_value() {
        assert_eq!(
            cdf_steps(&[1.0, 3.0], 2),
            [[1.0, 0.0], [1.0, 0.5], [3.0, 0.5], [3.0, 1.0]]
        );
        // Two of four failed: the curve stops at one half.
        assert_eq!(cdf_steps(&[1.0, 3.0], 4).last(), Some(&[3.0, 0.5]));
    }
}
