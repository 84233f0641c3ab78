//! summary.json from rows.csv alone (docs/robustness.md, 'Sweep
//! statistics'): per (case, controller) the distribution of the outcome,
//! and between every two controllers of a case the paired differences and
//! McNemar's test of failures, Holm-corrected together.

use quadmpc_metrics::stats::{self, PairedTest};
use shared_types::sweep::{
    CaseSummary, Comparison, ControllerSummary, Extreme, SUMMARY_SCHEMA, Shard, SweepRow,
    SweepSummary,
};
use std::collections::BTreeMap;

/// A difference of the means of at least this share of the larger, %, is
/// called a difference when the sweep has nothing random (every sample the
/// same flight), where no test applies; the one threshold of every report.
pub use quadmpc_metrics::findings::robustness::PRACTICAL_THRESHOLD_PCT;

/// Significance level of every test and interval.
pub const ALPHA: f64 = 0.05;

/// What the rows do not say.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryContext {
    pub scenario: String,
    pub seed: u64,
    pub samples: u32,
    pub shard: Option<Shard>,
    pub complete: bool,
    pub mode: String,
    pub random: bool,
    pub draws: Vec<String>,
    pub wall_s: f64,
}

/// The summary of `rows` (any order).
pub fn summarize(rows: &[SweepRow], ctx: SummaryContext) -> SweepSummary {
    let mut rows: Vec<&SweepRow> = rows.iter().collect();
    rows.sort_by_key(|r| r.sample);
    let cases = group(&rows);
    let mut made: Vec<Made> = cases
        .iter()
        .flat_map(|c| compare_case(c, ctx.random))
        .collect();
    if ctx.random {
        holm(&mut made, &cases);
    }
    let comparisons = made.into_iter().map(|m| m.comparison).collect();
    let samples_flown = {
        let mut s: Vec<u32> = rows.iter().map(|r| r.sample).collect();
        s.dedup();
        s.len() as u32
    };
    SweepSummary {
        schema: SUMMARY_SCHEMA.to_string(),
        scenario: ctx.scenario,
        seed: ctx.seed,
        samples: ctx.samples,
        samples_flown,
        shard: ctx.shard,
        complete: ctx.complete,
        mode: ctx.mode,
        random: ctx.random,
        practical_threshold_pct: PRACTICAL_THRESHOLD_PCT,
        draws: ctx.draws,
        extremes: cases.iter().flat_map(extremes).collect(),
        cases: cases.iter().map(summarize_case).collect(),
        comparisons,
        wall_s: ctx.wall_s,
    }
}

/// The rows of one case, per controller in order of first appearance.
struct Case<'a> {
    name: String,
    controllers: Vec<(String, Vec<&'a SweepRow>)>,
}

impl Case<'_> {
    fn unit(&self) -> String {
        let first = self.controllers.first().and_then(|(_, r)| r.first());
        first.map_or_else(String::new, |r| r.unit.clone())
    }
}

fn group<'a>(rows: &[&'a SweepRow]) -> Vec<Case<'a>> {
    let mut cases: Vec<Case<'a>> = Vec::new();
    for r in rows {
        let case = match cases.iter_mut().position(|c| c.name == r.case) {
            Some(i) => &mut cases[i],
            None => {
                cases.push(Case {
                    name: r.case.clone(),
                    controllers: Vec::new(),
                });
                cases.last_mut().expect("just pushed")
            }
        };
        match case
            .controllers
            .iter_mut()
            .find(|(c, _)| *c == r.controller)
        {
            Some((_, list)) => list.push(r),
            None => case.controllers.push((r.controller.clone(), vec![r])),
        }
    }
    cases
}

fn summarize_case(case: &Case) -> CaseSummary {
    CaseSummary {
        case: case.name.clone(),
        unit: case.unit(),
        controllers: case
            .controllers
            .iter()
            .map(|(name, rows)| summarize_controller(name, rows))
            .collect(),
    }
}

fn summarize_controller(name: &str, rows: &[&SweepRow]) -> ControllerSummary {
    let finished: Vec<&SweepRow> = rows.iter().copied().filter(|r| !r.failed).collect();
    let of = |f: fn(&SweepRow) -> f64| {
        stats::describe(&finished.iter().map(|r| f(r)).collect::<Vec<_>>())
    };
    let failures = (rows.len() - finished.len()) as u32;
    let n = rows.len() as u32;
    let median = |f: fn(&SweepRow) -> f64| {
        let v: Vec<f64> = rows.iter().map(|r| f(r)).collect();
        quadmpc_metrics::percentiles(&v).median
    };
    ControllerSummary {
        controller: name.to_string(),
        n,
        failures,
        failure_rate: f64::from(failures) / f64::from(n.max(1)),
        failure_interval: stats::wilson(failures, n),
        rmse: of(|r| r.rmse),
        max_err: of(|r| r.max_err),
        torque_sat_frac: of(|r| r.torque_sat_frac),
        solve_p50_us: median(|r| r.solve_p50_us),
        solve_p99_us: median(|r| r.solve_p99_us),
        solve_max_us: rows.iter().map(|r| r.solve_max_us).fold(0.0, f64::max),
        missed_ticks: rows.iter().map(|r| r.missed_ticks).sum(),
    }
}

/// A comparison and the sd of its paired differences (for the interval
/// at Holm's level).
struct Made {
    comparison: Comparison,
    sd: Option<f64>,
}

/// Every pair of controllers of the case, on RMSE, max error and failures.
fn compare_case(case: &Case, random: bool) -> Vec<Made> {
    let mut out = Vec::new();
    let c = &case.controllers;
    for i in 0..c.len() {
        for j in i + 1..c.len() {
            let (a, b) = (&c[i], &c[j]);
            let pairs = paired(&a.1, &b.1);
            for metric in ["rmse", "max_err"] {
                out.push(compare_metric(case, metric, a, b, &pairs, random));
            }
            out.push(Made {
                comparison: compare_failures(case, a, b, &pairs, random),
                sd: None,
            });
        }
    }
    out
}

/// The rows of a and b of the same samples.
fn paired<'a>(a: &[&'a SweepRow], b: &[&'a SweepRow]) -> Vec<(&'a SweepRow, &'a SweepRow)> {
    let by_sample: BTreeMap<u32, &SweepRow> = b.iter().map(|r| (r.sample, *r)).collect();
    a.iter()
        .filter_map(|r| by_sample.get(&r.sample).map(|s| (*r, *s)))
        .collect()
}

type Named<'a> = (String, Vec<&'a SweepRow>);

fn comparison(case: &Case, metric: &str, a: &Named, b: &Named) -> Comparison {
    Comparison {
        case: case.name.clone(),
        metric: metric.to_string(),
        a: a.0.clone(),
        b: b.0.clone(),
        n: 0,
        mean_diff: 0.0,
        relative_pct: None,
        ci95: None,
        ci_holm: None,
        test: String::new(),
        p_value: None,
        p_holm: None,
        discordant: None,
        significant: false,
        verdict: String::new(),
    }
}

fn compare_metric(
    case: &Case,
    metric: &str,
    a: &Named,
    b: &Named,
    pairs: &[(&SweepRow, &SweepRow)],
    random: bool,
) -> Made {
    let value = |r: &SweepRow| if metric == "rmse" { r.rmse } else { r.max_err };
    let both: Vec<(f64, f64)> = pairs
        .iter()
        .filter(|(x, y)| !x.failed && !y.failed)
        .map(|(x, y)| (value(x), value(y)))
        .collect();
    let n = both.len();
    let diffs: Vec<f64> = both.iter().map(|(x, y)| x - y).collect();
    let mean = |f: fn(&(f64, f64)) -> f64| both.iter().map(f).sum::<f64>() / n.max(1) as f64;
    let larger = mean(|p| p.0).max(mean(|p| p.1));
    let mean_diff = diffs.iter().sum::<f64>() / n.max(1) as f64;
    let mut c = Comparison {
        n: n as u32,
        mean_diff,
        relative_pct: (n > 0 && larger > 0.0).then(|| 100.0 * mean_diff / larger),
        ..comparison(case, metric, a, b)
    };
    let unit = case.unit();
    if !random {
        c.test = "practical threshold".into();
        c.significant = c
            .relative_pct
            .is_some_and(|p| p.abs() >= PRACTICAL_THRESHOLD_PCT);
        c.verdict = verdict(&c, &unit);
        return Made {
            comparison: c,
            sd: None,
        };
    }
    c.test = "paired t".into();
    let test = stats::paired_t(&diffs);
    match test {
        Some(PairedTest { ci95, p_value, .. }) => {
            c.ci95 = Some(ci95);
            c.p_value = Some(p_value);
        }
        None => c.verdict = format!("too few samples where both finished (n = {n})"),
    }
    Made {
        comparison: c,
        sd: test.map(|t| t.sd),
    }
}

fn compare_failures(
    case: &Case,
    a: &Named,
    b: &Named,
    pairs: &[(&SweepRow, &SweepRow)],
    random: bool,
) -> Comparison {
    let only_a = pairs.iter().filter(|(x, y)| x.failed && !y.failed).count() as u32;
    let only_b = pairs.iter().filter(|(x, y)| !x.failed && y.failed).count() as u32;
    let n = pairs.len() as u32;
    let mut c = Comparison {
        n,
        mean_diff: (f64::from(only_a) - f64::from(only_b)) / f64::from(n.max(1)),
        discordant: Some([only_a, only_b]),
        ..comparison(case, "failures", a, b)
    };
    if random {
        c.test = "McNemar exact".into();
        c.p_value = Some(stats::mcnemar_exact(only_a, only_b));
    } else {
        c.test = "practical threshold".into();
        c.significant = only_a != only_b;
        c.verdict = verdict(&c, "");
    }
    c
}

/// Holm's correction over every comparison with a p-value, then each one's
/// interval at the level the procedure gives it, and its verdict.
fn holm(made: &mut [Made], cases: &[Case]) {
    let tested: Vec<usize> = (0..made.len())
        .filter(|&i| made[i].comparison.p_value.is_some())
        .collect();
    let p: Vec<f64> = tested
        .iter()
        .map(|&i| made[i].comparison.p_value.expect("tested"))
        .collect();
    let adjusted = stats::holm(&p);
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&x, &y| p[x].total_cmp(&p[y]));
    for (rank, &k) in order.iter().enumerate() {
        let Made { comparison: c, sd } = &mut made[tested[k]];
        c.p_holm = Some(adjusted[k]);
        c.significant = adjusted[k] < ALPHA;
        if let Some(sd) = sd {
            let level = stats::holm_level(rank, p.len());
            c.ci_holm = stats::t_interval(c.mean_diff, *sd, c.n as usize, level);
        }
    }
    for c in made
        .iter_mut()
        .map(|m| &mut m.comparison)
        .filter(|c| c.verdict.is_empty())
    {
        let unit = cases
            .iter()
            .find(|k| k.name == c.case)
            .map(Case::unit)
            .unwrap_or_default();
        c.verdict = verdict(c, if c.metric == "failures" { "" } else { &unit });
    }
}

fn verdict(c: &Comparison, unit: &str) -> String {
    use quadmpc_metrics::format::num;
    if c.metric == "failures" {
        let [a, b] = c.discordant.unwrap_or_default();
        return if !c.significant {
            format!(
                "no significant difference in failures ({a} only {}, {b} only {})",
                c.a, c.b
            )
        } else if a > b {
            format!("{} fails more ({a} samples only it, {b} only {})", c.a, c.b)
        } else {
            format!("{} fails more ({b} samples only it, {a} only {})", c.b, c.a)
        };
    }
    let size = format!(
        "{} {unit}{}",
        num(c.mean_diff.abs()),
        c.relative_pct
            .map_or(String::new(), |p| format!(" ({} %)", num(p.abs())))
    );
    if !c.significant {
        return format!(
            "no significant difference ({} − {} = {} {unit})",
            c.a,
            c.b,
            num(c.mean_diff)
        );
    }
    let lower = if c.mean_diff < 0.0 { &c.a } else { &c.b };
    let small = c
        .relative_pct
        .is_some_and(|p| p.abs() < PRACTICAL_THRESHOLD_PCT);
    if small && c.test != "practical threshold" {
        return format!(
            "{lower} lower by {size}: significant, but below the {PRACTICAL_THRESHOLD_PCT} % that matters in practice"
        );
    }
    format!("{lower} lower by {size}")
}

/// The worst (a failure first, else the largest RMSE) and the best sample
/// of each controller of the case.
fn extremes(case: &Case) -> Vec<Extreme> {
    let mut out = Vec::new();
    for (controller, rows) in &case.controllers {
        let worst = rows.iter().max_by(|x, y| {
            (x.failed, x.rmse)
                .partial_cmp(&(y.failed, y.rmse))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let best = rows
            .iter()
            .filter(|r| !r.failed)
            .min_by(|x, y| x.rmse.total_cmp(&y.rmse));
        for (which, r) in [("worst", worst), ("best", best)] {
            if let Some(r) = r {
                out.push(extreme(case, controller, which, r));
            }
        }
    }
    out
}

fn extreme(case: &Case, controller: &str, which: &str, r: &SweepRow) -> Extreme {
    let scenario_file = format!("{}/scenario.toml", sample_dir("extremes", r.sample));
    Extreme {
        case: case.name.clone(),
        controller: controller.to_string(),
        which: which.to_string(),
        sample: r.sample,
        rmse: r.rmse,
        failed: r.failed,
        command: format!("quadmpc run {scenario_file}"),
        scenario_file,
    }
}

/// Where a sample kept as a run directory is written, relative to the
/// sweep directory: `kind` is "extremes" or "samples".
pub fn sample_dir(kind: &str, sample: u32) -> String {
    format!("{kind}/sample-{sample:06}")
}
