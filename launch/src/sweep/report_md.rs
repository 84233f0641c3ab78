//! The sweep's report.md: what was drawn, each controller's distribution,
//! the paired comparisons with their verdicts, and the samples to look at
//! again. [`section`] is also the default job's robustness section.

use anyhow::{Context, Result};
use quadmpc_metrics::format::{num, pct};
use shared_types::sweep::{CaseSummary, Comparison, Stat, SweepSummary};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub fn write(dir: &Path, summary: &SweepSummary) -> Result<PathBuf> {
    let mut md = format!("# Sweep of {}\n\n", summary.scenario);
    md.push_str(&section(summary, "##", "report/sweep.png", ""));
    let path = dir.join("report.md");
    std::fs::write(&path, md).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// The sweep in Markdown under headings of level `h` ("##"), with its page
/// at `png` and sample directories under `prefix` (both relative to the
/// report).
pub fn section(s: &SweepSummary, h: &str, png: &str, prefix: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "{}\n", header(s));
    let _ = writeln!(
        md,
        "![distributions, failure map and paired differences]({png})\n"
    );
    for case in &s.cases {
        let _ = writeln!(md, "{h} {}\n", case.case);
        md.push_str(&case_table(case));
        md.push_str(&comparison_table(s, case));
    }
    let _ = writeln!(md, "{h} Samples to look at again\n");
    md.push_str("| case | controller | sample | RMSE | fly it again |\n|---|---|---|---|---|\n");
    for e in s.extremes.iter().filter(|e| e.which == "worst") {
        let _ = writeln!(
            md,
            "| {} | {} | {} (worst) | {}{} | `quadmpc run {prefix}{}` |",
            e.case,
            e.controller,
            e.sample,
            num(e.rmse),
            if e.failed { ", failed" } else { "" },
            e.scenario_file
        );
    }
    md.push('\n');
    md.push_str(&method(s));
    md
}

fn header(s: &SweepSummary) -> String {
    let draws = if s.draws.is_empty() {
        "nothing".to_string()
    } else {
        s.draws.join("; ")
    };
    let complete = if s.complete {
        String::new()
    } else {
        " **Incomplete: the sweep was interrupted.**".to_string()
    };
    format!(
        "{} of {} (seed {}, {}), every controller on the same draws. Drawn: {draws}.{complete}",
        s.samples_flown,
        crate::count(s.samples as usize, "sample"),
        s.seed,
        s.mode
    )
}

fn stat(v: Option<Stat>) -> [String; 3] {
    match v {
        None => ["—".into(), "—".into(), "—".into()],
        Some(s) => [
            match s.sd {
                Some(sd) => format!("{} ± {}", num(s.mean), num(sd)),
                None => num(s.mean),
            },
            s.ci95
                .map_or("—".into(), |c| format!("{} – {}", num(c[0]), num(c[1]))),
            num(s.cvar50),
        ],
    }
}

fn case_table(case: &CaseSummary) -> String {
    let u = &case.unit;
    let mut md = format!(
        "| controller | flown | failures (95 % Wilson) | RMSE mean ± sd, {u} | 95 % CI | CVaR(0.5) | max error mean, {u} | torque at limit | solve p50 / p99 / max, µs | missed ticks |\n|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for c in &case.controllers {
        let [rmse, ci, cvar] = stat(c.rmse);
        let [max_err, _, _] = stat(c.max_err);
        let _ = writeln!(
            md,
            "| {} | {} | {} ({} – {}) | {rmse} | {ci} | {cvar} | {max_err} | {} | {} / {} / {} | {} |",
            c.controller,
            c.n,
            c.failures,
            pct(c.failure_interval[0]),
            pct(c.failure_interval[1]),
            c.torque_sat_frac.map_or("—".into(), |t| pct(t.mean)),
            num(c.solve_p50_us),
            num(c.solve_p99_us),
            num(c.solve_max_us),
            c.missed_ticks
        );
    }
    md.push('\n');
    md
}

fn comparison_table(s: &SweepSummary, case: &CaseSummary) -> String {
    let mine: Vec<&Comparison> = s
        .comparisons
        .iter()
        .filter(|c| c.case == case.case)
        .collect();
    if mine.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "| a − b | metric | n | mean difference | 95 % CI | test | p (Holm) | verdict |\n|---|---|---|---|---|---|---|---|\n",
    );
    for c in mine {
        let _ = writeln!(
            md,
            "| {} − {} | {} | {} | {} | {} | {} | {} | {}{} |",
            c.a,
            c.b,
            c.metric,
            c.n,
            num(c.mean_diff),
            c.ci95
                .map_or("—".into(), |i| format!("{} – {}", num(i[0]), num(i[1]))),
            c.test,
            match (c.p_value, c.p_holm) {
                (Some(p), Some(h)) => format!("{} ({})", num(p), num(h)),
                _ => "—".into(),
            },
            if c.significant {
                "**significant**: "
            } else {
                ""
            },
            c.verdict
        );
    }
    md.push('\n');
    md
}

fn method(s: &SweepSummary) -> String {
    let tested = s.comparisons.iter().filter(|c| c.p_holm.is_some()).count();
    if !s.random {
        return format!(
            "Every sample of this sweep is the same flight (nothing random is drawn), so no test applies: a difference of the means of at least {} % of the larger is called a difference, a smaller one is not.\n",
            s.practical_threshold_pct
        );
    }
    format!(
        "Method (docs/robustness.md, 'Sweep statistics'): means with Student-t 95 % intervals over the flights that did not fail; CVaR(0.5) is the mean of the worst half; failure rates with Wilson intervals. Controllers are compared on the samples where both finished (n), by the paired t-test of the differences, and on failures by McNemar's exact test; the {tested} p-values are Holm-corrected together, and a difference is significant when its corrected p is below 0.05.\n"
    )
}
