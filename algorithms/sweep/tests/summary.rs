//! The statistics of summary.json on rows whose answer is known.

use quadmpc_sweep::{SummaryContext, summarize};
use shared_types::sweep::{Comparison, SweepRow, SweepSummary};

fn row(sample: u32, controller: &str, rmse: f64, failed: bool) -> SweepRow {
    SweepRow {
        sample,
        case: "c/circle".into(),
        controller: controller.into(),
        mass_scale: Some(1.0),
        inertia_scale: None,
        payload_kg: None,
        payload_at_s: None,
        wind_speed_m_s: None,
        wind_direction_rad: None,
        turbulence_w20_m_s: None,
        gust_at_s: None,
        push_at_s: None,
        push_scale: None,
        start_roll_rad: None,
        start_pitch_rad: None,
        noise_seed: 1,
        failed,
        failure: if failed {
            "diverged".into()
        } else {
            String::new()
        },
        rmse,
        max_err: 2.0 * rmse,
        unit: "m".into(),
        max_tilt_rad: 0.1,
        torque_sat_frac: 0.0,
        rotor_sat_frac: 0.0,
        solve_p50_us: 1.0,
        solve_p99_us: 2.0,
        solve_max_us: 3.0,
        missed_ticks: 0,
        wall_s: 0.01,
    }
}

fn summary(rows: &[SweepRow], random: bool) -> SweepSummary {
    summarize(
        rows,
        SummaryContext {
            scenario: "s".into(),
            seed: 1,
            samples: 40,
            shard: None,
            complete: true,
            mode: "in-process".into(),
            random,
            draws: Vec::new(),
            wall_s: 0.0,
        },
    )
}

fn find<'a>(s: &'a SweepSummary, metric: &str) -> &'a Comparison {
    s.comparisons
        .iter()
        .find(|c| c.metric == metric)
        .expect("compared")
}

/// A spread of 0.1 m between samples; `offset` added to b's RMSE.
fn rows(offset: f64, failures_b: u32) -> Vec<SweepRow> {
    (0..40)
        .flat_map(|i| {
            let base = 0.5 + 0.1 * ((i * 7 % 40) as f64 / 40.0);
            let wobble = 0.002 * ((i * 13 % 5) as f64 - 2.0);
            [
                row(i, "a", base, false),
                row(i, "b", base + offset + wobble, i < failures_b),
            ]
        })
        .collect()
}

#[test]
fn a_small_paired_difference_is_found_under_a_large_spread() {
    let s = summary(&rows(0.01, 0), true);
    let c = find(&s, "rmse");
    assert_eq!(c.n, 40);
    assert!((c.mean_diff + 0.01).abs() < 1e-9, "a − b = {}", c.mean_diff);
    assert!(c.significant, "{c:?}");
    let ci = c.ci_holm.unwrap();
    assert!(ci[1] < 0.0, "the Holm interval excludes 0: {ci:?}");
    assert!(c.verdict.starts_with("a lower"), "{}", c.verdict);
    assert!(
        c.verdict.contains("below the 5 %"),
        "1.8 % is small: {}",
        c.verdict
    );
    // The unpaired view could not tell: the spread is ten times the difference.
    let a = s.cases[0].controllers[0].rmse.unwrap();
    let b = s.cases[0].controllers[1].rmse.unwrap();
    assert!(
        a.ci95.unwrap()[1] > b.ci95.unwrap()[0],
        "the intervals overlap"
    );
}

#[test]
fn no_difference_is_not_significant_and_holm_counts_every_test() {
    let s = summary(&rows(0.0, 0), true);
    let c = find(&s, "rmse");
    assert!(!c.significant, "{c:?}");
    assert!(
        c.verdict.starts_with("no significant difference"),
        "{}",
        c.verdict
    );
    let tested = s.comparisons.iter().filter(|c| c.p_holm.is_some()).count();
    assert_eq!(tested, 3, "rmse, max error and failures");
    for c in &s.comparisons {
        assert!(c.p_holm.unwrap() >= c.p_value.unwrap());
    }
}

#[test]
fn failures_are_compared_by_mcnemar_and_leave_the_error_statistics() {
    let s = summary(&rows(0.0, 8), true);
    let b = &s.cases[0].controllers[1];
    assert_eq!((b.n, b.failures), (40, 8));
    assert_eq!(b.rmse.unwrap().n, 32, "over the flights that finished");
    let f = find(&s, "failures");
    assert_eq!(f.discordant, Some([0, 8]));
    assert!(
        (f.p_value.unwrap() - 2.0 / 256.0).abs() < 1e-12,
        "exact: 2 · 0.5^8"
    );
    assert!(f.significant);
    assert_eq!(find(&s, "rmse").n, 32, "both finished");
    let [low, high] = b.failure_interval;
    assert!(low < 0.2 && 0.2 < high);
}

#[test]
fn a_deterministic_sweep_uses_the_practical_threshold() {
    let same = |offset: f64| -> Vec<SweepRow> {
        (0..5)
            .flat_map(|i| [row(i, "a", 1.0, false), row(i, "b", 1.0 + offset, false)])
            .collect()
    };
    let big = summary(&same(0.06), false);
    let c = find(&big, "rmse");
    assert_eq!(c.test, "practical threshold");
    assert!(c.significant && c.p_value.is_none(), "{c:?}");
    let small = summary(&same(0.03), false);
    assert!(!find(&small, "rmse").significant);
}
