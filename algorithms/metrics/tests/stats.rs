//! The sweep statistics against textbook values and independent computations.

use quadmpc_metrics::stats::{
    CONFIDENCE, cvar, describe, holm, holm_level, mcnemar_exact, paired_t, t_interval, wilson,
};

fn close(actual: f64, expected: f64, tol: f64) {
    assert!(
        (actual - expected).abs() <= tol,
        "{actual} is not within {tol} of {expected}"
    );
}

/// Half-width of the t-interval with sd = √n, i.e. the t quantile itself.
fn t_quantile(freedom: usize, confidence: f64) -> f64 {
    let n = freedom + 1;
    let [lo, hi] = t_interval(0.0, (n as f64).sqrt(), n, confidence).unwrap();
    (hi - lo) / 2.0
}

#[test]
fn t_quantiles_match_the_tables() {
    close(t_quantile(9, 0.95), 2.262157, 1e-6);
    close(t_quantile(10, 0.95), 2.228139, 1e-6);
    close(t_quantile(7, 0.95), 2.364624, 1e-6);
    close(t_quantile(4, 0.99), 4.604095, 1e-6);
    close(t_quantile(1, 0.90), 6.313752, 1e-6);
}

#[test]
fn t_quantiles_at_many_degrees_of_freedom_follow_the_expansion() {
    // Fisher's expansion about the normal quantile z (Abramowitz & Stegun
    // 26.7.5), its next term below 1e-10 from 10⁴ degrees of freedom on;
    // statrs's survival function limits the quantile to ~1e-8 at 10⁷.
    let z = 1.959963984540054_f64;
    for freedom in [10_000, 100_000, 1_000_000, 10_000_000] {
        let v = freedom as f64;
        let expansion = z
            + (z.powi(3) + z) / (4.0 * v)
            + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v);
        close(t_quantile(freedom, 0.95), expansion, 1e-8);
    }
}

#[test]
fn t_interval_needs_two_samples() {
    assert_eq!(t_interval(1.0, 0.5, 0, 0.95), None);
    assert_eq!(t_interval(1.0, 0.5, 1, 0.95), None);
    assert_eq!(t_interval(1.0, 0.0, 5, 0.95), Some([1.0, 1.0]));
}

#[test]
fn t_interval_contains_the_mean_widens_with_confidence_and_narrows_with_n() {
    for n in [2, 3, 5, 10, 30, 1000] {
        let mut previous = 0.0;
        for c in [0.5, 0.8, 0.9, 0.95, 0.99, 0.999] {
            let [lo, hi] = t_interval(3.0, 1.5, n, c).unwrap();
            assert!(lo < 3.0 && 3.0 < hi, "n {n}, c {c}: [{lo}, {hi}]");
            assert!(hi - lo > previous, "n {n}: no wider at c {c}");
            previous = hi - lo;
        }
    }
    let width = |n| {
        let [lo, hi] = t_interval(0.0, 1.0, n, 0.95).unwrap();
        hi - lo
    };
    assert!((2..200).all(|n| width(n + 1) < width(n)));
}

#[test]
fn paired_t_on_students_sleep_data() {
    // Cushny & Peebles' extra sleep, drug 2 minus drug 1; the textbook paired
    // test gives t = 4.0621, 9 df, p = 0.002833, interval [0.7001, 2.4599].
    let diffs = [1.2, 2.4, 1.3, 1.3, 0.0, 1.0, 1.8, 0.8, 4.6, 1.4];
    let test = paired_t(&diffs).unwrap();
    assert_eq!(test.n, 10);
    close(test.mean, 1.58, 1e-12);
    close(test.mean / (test.sd / 10f64.sqrt()), 4.0621, 1e-4);
    close(test.p_value, 0.002833, 1e-6);
    close(test.ci95[0], 0.7001142, 1e-6);
    close(test.ci95[1], 2.4598858, 1e-6);
}

#[test]
fn paired_t_at_t_two_with_ten_freedoms() {
    // −3..=7: mean 2, sd √11, so t = 2 with 10 df; two-sided p = 0.07339.
    let diffs: Vec<f64> = (-3..=7).map(f64::from).collect();
    let test = paired_t(&diffs).unwrap();
    close(test.sd, 11f64.sqrt(), 1e-12);
    close(test.p_value, 0.07339, 1e-5);
    close(test.ci95[0], 2.0 - 2.228139, 1e-6);
    close(test.ci95[1], 2.0 + 2.228139, 1e-6);
    // The sign of the differences does not change the two-sided p.
    let negated: Vec<f64> = diffs.iter().map(|d| -d).collect();
    close(paired_t(&negated).unwrap().p_value, test.p_value, 1e-15);
}

#[test]
fn paired_t_degenerate_cases() {
    assert_eq!(paired_t(&[]), None);
    assert_eq!(paired_t(&[0.3]), None);
    let zero = paired_t(&[0.0, 0.0, 0.0]).unwrap();
    assert_eq!((zero.p_value, zero.ci95), (1.0, [0.0, 0.0]));
    let constant = paired_t(&[0.25, 0.25]).unwrap();
    assert_eq!((constant.p_value, constant.ci95), (0.0, [0.25, 0.25]));
}

#[test]
fn wilson_matches_published_intervals() {
    let [lo, hi] = wilson(0, 10);
    assert_eq!(lo, 0.0);
    close(hi, 0.2775, 1e-4);
    let [lo, hi] = wilson(5, 10);
    close(lo, 0.2366, 1e-4);
    close(hi, 0.7634, 1e-4);
    let [lo, hi] = wilson(10, 10);
    close(lo, 0.7225, 1e-4);
    assert_eq!(hi, 1.0);
    assert_eq!(wilson(0, 0), [0.0, 1.0]);
}

#[test]
fn wilson_stays_in_the_unit_interval_around_the_rate_and_is_symmetric() {
    for n in [1, 2, 7, 20, 100, 10_000] {
        for f in 0..=n {
            let [lo, hi] = wilson(f, n);
            let rate = f64::from(f) / f64::from(n);
            assert!(0.0 <= lo && lo <= rate && rate <= hi && hi <= 1.0);
            assert!(hi - lo > 0.0, "{f}/{n} collapsed");
            let [mirror_lo, mirror_hi] = wilson(n - f, n);
            close(lo, 1.0 - mirror_hi, 1e-12);
            close(hi, 1.0 - mirror_lo, 1e-12);
        }
    }
    // The same rate, ten times the samples: a narrower interval.
    let width = |[lo, hi]: [f64; 2]| hi - lo;
    assert!(width(wilson(30, 1000)) < width(wilson(3, 100)));
}

/// P(X ≤ m), X ~ Binomial(n, 1/2), in integer arithmetic (n ≤ 120).
fn binomial_half_cdf_exact(n: u32, m: u32) -> f64 {
    let mut choose = 1u128;
    let mut sum = 1u128;
    for k in 1..=m {
        choose = choose * u128::from(n - k + 1) / u128::from(k);
        sum += choose;
    }
    sum as f64 / 2f64.powi(n as i32)
}

#[test]
fn mcnemar_exact_small_counts() {
    close(mcnemar_exact(1, 9), 2.0 * 11.0 / 1024.0, 1e-15);
    close(mcnemar_exact(9, 1), 2.0 * 11.0 / 1024.0, 1e-15);
    close(mcnemar_exact(0, 5), 2.0 / 32.0, 1e-15);
    assert_eq!(mcnemar_exact(0, 0), 1.0);
    for b in [1, 4, 50, 3000] {
        assert_eq!(mcnemar_exact(b, b), 1.0);
    }
}

#[test]
fn mcnemar_exact_matches_integer_binomial_sums() {
    for (b, c) in [(20, 40), (3, 117), (55, 65), (0, 120), (10, 30)] {
        let expected = (2.0 * binomial_half_cdf_exact(b + c, b.min(c))).min(1.0);
        let p = mcnemar_exact(b, c);
        assert!(
            (p - expected).abs() <= 1e-12 * expected,
            "b {b}, c {c}: {p} against {expected}"
        );
    }
}

#[test]
fn mcnemar_exact_at_ten_million_pairs() {
    // n = 10⁷, b and c one either side of n/2: p = 1 − P(X = n/2), and
    // P(X = n/2) = √(2/(πn))·(1 − 1/(4n) + …) by Stirling; within the 1e-7
    // that mcnemar_exact promises.
    let n = 1.0e7;
    let centre = (2.0 / (std::f64::consts::PI * n)).sqrt() * (1.0 - 1.0 / (4.0 * n));
    close(mcnemar_exact(4_999_999, 5_000_001), 1.0 - centre, 1e-7);
    // Far in the tail the symmetric binomial is close to the normal with
    // continuity correction: z = (|b − c| − 1)/√n ≈ 6.32, p ≈ 2.5e-10.
    let z = (20_000.0 - 1.0) / n.sqrt();
    let normal = statrs::function::erf::erfc(z / std::f64::consts::SQRT_2);
    let p = mcnemar_exact(4_990_000, 5_010_000);
    assert!((p / normal - 1.0).abs() < 0.01, "{p} against {normal}");
}

#[test]
fn holm_adjusts_in_input_order() {
    let adjusted = holm(&[0.01, 0.04, 0.03, 0.005]);
    for (a, e) in adjusted.iter().zip([0.03, 0.06, 0.06, 0.02]) {
        close(*a, e, 1e-15);
    }
    assert_eq!(holm(&[0.5, 0.6]), vec![1.0, 1.0]);
    assert_eq!(holm(&[0.2]), vec![0.2]);
    assert!(holm(&[]).is_empty());
}

#[test]
fn holm_is_at_least_the_raw_p_capped_and_keeps_the_order() {
    let p = [0.001, 0.8, 0.02, 0.3, 0.02, 0.049, 0.0];
    let adjusted = holm(&p);
    for i in 0..p.len() {
        assert!(p[i] <= adjusted[i] && adjusted[i] <= 1.0);
        for j in 0..p.len() {
            if p[i] < p[j] {
                assert!(adjusted[i] <= adjusted[j]);
            }
        }
    }
}

#[test]
fn holm_levels_step_down_to_the_plain_level() {
    close(holm_level(0, 4), 0.9875, 1e-12);
    close(holm_level(2, 4), 0.975, 1e-12);
    close(holm_level(3, 4), CONFIDENCE, 1e-12);
    close(holm_level(0, 1), CONFIDENCE, 1e-12);
}

#[test]
fn cvar_of_the_worst_half() {
    close(cvar(&[1.0, 2.0, 3.0, 4.0], 0.5).unwrap(), 3.5, 1e-15);
    close(cvar(&[3.0, 1.0, 2.0], 0.5).unwrap(), 4.0 / 1.5, 1e-15);
    close(cvar(&[4.0, 1.0, 3.0, 2.0], 0.0).unwrap(), 2.5, 1e-15);
    close(cvar(&[1.0, 5.0], 0.9).unwrap(), 5.0, 1e-15);
    assert_eq!(cvar(&[], 0.5), None);
}

#[test]
fn cvar_grows_with_alpha_from_the_mean_to_the_maximum() {
    let values = [0.3, 2.0, -1.0, 0.7, 5.5, 0.0, 1.2];
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    close(cvar(&values, 0.0).unwrap(), mean, 1e-12);
    let mut previous = f64::NEG_INFINITY;
    for alpha in [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99] {
        let v = cvar(&values, alpha).unwrap();
        assert!(
            v >= previous - 1e-12 && v <= 5.5 + 1e-12,
            "alpha {alpha}: {v}"
        );
        previous = v;
    }
}

#[test]
fn describe_a_textbook_sample() {
    // Mean 5, population sd 2, sample sd √(32/7); t_{0.975,7} = 2.364624.
    let s = describe(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
    assert_eq!(s.n, 8);
    close(s.mean, 5.0, 1e-15);
    let sd = (32.0f64 / 7.0).sqrt();
    close(s.sd.unwrap(), sd, 1e-12);
    let half = 2.364624 * sd / 8f64.sqrt();
    let [lo, hi] = s.ci95.unwrap();
    close(lo, 5.0 - half, 1e-6);
    close(hi, 5.0 + half, 1e-6);
    close(s.cvar50, 6.5, 1e-15);
    assert_eq!((s.min, s.max), (2.0, 9.0));
}

#[test]
fn describe_small_and_constant_samples() {
    assert_eq!(describe(&[]), None);
    let one = describe(&[0.4]).unwrap();
    assert_eq!((one.n, one.mean, one.sd, one.ci95), (1, 0.4, None, None));
    assert_eq!((one.cvar50, one.min, one.max), (0.4, 0.4, 0.4));
    let constant = describe(&[3.0, 3.0, 3.0]).unwrap();
    assert_eq!(constant.sd, Some(0.0));
    assert_eq!(constant.ci95, Some([3.0, 3.0]));
}
