//! Statistics of a Monte-Carlo sweep (docs/robustness.md, 'Sweeps').
//!
//! - **Means and paired differences: Student t.** A sweep's samples are
//!   independent draws of unknown variance, so the mean's interval is
//!   mean ± t_{(1+c)/2, n−1}·sd/√n, which stays honest for the small n of a
//!   quick sweep and tends to the normal interval as n grows. Two controllers
//!   fly the same draws, so they are compared on the per-sample differences
//!   (a paired t-test), which removes the spread the draws share.
//! - **Failure rates: Wilson score interval.** Unlike the normal ("Wald")
//!   interval it stays inside [0, 1] and does not collapse to a point at 0 or
//!   n failures, which are the usual outcomes of a sweep.
//! - **Failures between two controllers: exact McNemar test** on the pairs
//!   where exactly one of them failed.
//! - **Several comparisons: Holm–Bonferroni**, which holds the family-wise
//!   error at 1 − [`CONFIDENCE`] and is uniformly more powerful than
//!   Bonferroni.
//!
//! Sample values are expected finite; a failed flight is counted as a
//! failure, not passed in as a value.

use shared_types::sweep::Stat;
use statrs::distribution::{Continuous, ContinuousCDF, StudentsT};
use statrs::function::factorial::ln_binomial;

/// Confidence level of every interval the sweep reports.
pub const CONFIDENCE: f64 = 0.95;

/// Two-sided 95 % quantile of the standard normal, z_{0.975}.
const Z95: f64 = 1.959963984540054;

/// Mean, sd, 95 % t-interval, CVaR(0.5), min, max. None for an empty slice.
pub fn describe(values: &[f64]) -> Option<Stat> {
    let n = values.len();
    let mean = mean(values)?;
    let sd = sample_sd(values, mean);
    Some(Stat {
        n: u32::try_from(n).expect("a sweep has fewer than 2³² samples"),
        mean,
        sd,
        ci95: sd.and_then(|sd| t_interval(mean, sd, n, CONFIDENCE)),
        cvar50: cvar(values, 0.5)?,
        min: values.iter().copied().fold(f64::INFINITY, f64::min),
        max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    })
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Sample standard deviation (divisor n − 1); None for n < 2.
fn sample_sd(values: &[f64], mean: f64) -> Option<f64> {
    let n = values.len();
    (n >= 2).then(|| {
        let ss: f64 = values.iter().map(|v| (v - mean).powi(2)).sum();
        (ss / (n - 1) as f64).sqrt()
    })
}

/// Student-t interval of the mean at `confidence` (e.g. 0.95):
/// mean ± t_{(1+c)/2, n−1}·sd/√n. None for n < 2.
///
/// # Panics
/// If `confidence` is not in (0, 1).
pub fn t_interval(mean: f64, sd: f64, n: usize, confidence: f64) -> Option<[f64; 2]> {
    assert!(
        confidence > 0.0 && confidence < 1.0,
        "confidence {confidence} not in (0, 1)"
    );
    if n < 2 {
        return None;
    }
    let t = t_quantile(n - 1, (1.0 - confidence) / 2.0);
    let half = t * sd / (n as f64).sqrt();
    Some([mean - half, mean + half])
}

/// The t value with `upper_tail` of the probability above it.
///
/// statrs's inverse stops its iteration early above ~10⁵ degrees of freedom
/// (off by 1e-4 at 10⁶, by 0.13 at 10⁷); Newton steps on its survival
/// function finish the job (to ~1e-8 at 10⁷, the accuracy of that function).
fn t_quantile(freedom: usize, upper_tail: f64) -> f64 {
    let dist = student_t(freedom);
    let mut t = dist.inverse_cdf(1.0 - upper_tail);
    for _ in 0..8 {
        let step = (dist.sf(t) - upper_tail) / dist.pdf(t);
        t += step;
        if step.abs() <= 1e-15 * t.abs() {
            break;
        }
    }
    t
}

/// The standard Student t distribution with `freedom` ≥ 1 degrees of freedom.
fn student_t(freedom: usize) -> StudentsT {
    StudentsT::new(0.0, 1.0, freedom as f64).expect("freedom ≥ 1 and unit scale are valid")
}

/// CVaR at level alpha of "losses" (larger = worse): the mean of the worst
/// (1−alpha) share. Sort descending, k = n·(1−alpha); sum of the ⌊k⌋ largest
/// plus (k−⌊k⌋)·the next, divided by k. None for empty. alpha in [0,1).
///
/// # Panics
/// If `alpha` is not in [0, 1).
pub fn cvar(values: &[f64], alpha: f64) -> Option<f64> {
    assert!((0.0..1.0).contains(&alpha), "alpha {alpha} not in [0, 1)");
    if values.is_empty() {
        return None;
    }
    let mut worst_first = values.to_vec();
    worst_first.sort_by(|a, b| b.total_cmp(a));
    let k = values.len() as f64 * (1.0 - alpha);
    let whole = (k.floor() as usize).min(values.len());
    let part = worst_first
        .get(whole)
        .map_or(0.0, |next| (k - whole as f64) * next);
    Some((worst_first[..whole].iter().sum::<f64>() + part) / k)
}

/// Wilson score interval for `failures` of `n` at 95 % (z = 1.959963984540054).
/// n = 0 → [0, 1].
pub fn wilson(failures: u32, n: u32) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let (nf, z2) = (f64::from(n), Z95 * Z95);
    let p = f64::from(failures) / nf;
    let denom = 1.0 + z2 / nf;
    let centre = (p + z2 / (2.0 * nf)) / denom;
    let half = Z95 / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    // At 0 (or n) failures the bound is exactly 0 (or 1); the subtraction
    // would leave a rounding residue.
    let lo = if failures == 0 { 0.0 } else { centre - half };
    let hi = if failures >= n { 1.0 } else { centre + half };
    [lo.max(0.0), hi.min(1.0)]
}

/// A paired t-test of per-sample differences.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairedTest {
    pub n: usize,
    /// Mean difference.
    pub mean: f64,
    /// Sample standard deviation of the differences (n − 1).
    pub sd: f64,
    /// 95 % Student-t interval of the mean difference.
    pub ci95: [f64; 2],
    /// Two-sided p-value of H0: mean difference 0.
    pub p_value: f64,
}

/// Paired t-test of the differences (two-sided, H0: mean 0). None for n < 2.
/// If sd == 0: p = 1 when mean == 0, else p = 0, and ci95 = [mean, mean].
pub fn paired_t(diffs: &[f64]) -> Option<PairedTest> {
    let n = diffs.len();
    let mean = mean(diffs)?;
    let sd = sample_sd(diffs, mean)?;
    let p_value = if sd == 0.0 {
        if mean == 0.0 { 1.0 } else { 0.0 }
    } else {
        let t = mean / (sd / (n as f64).sqrt());
        2.0 * student_t(n - 1).sf(t.abs())
    };
    Some(PairedTest {
        n,
        mean,
        sd,
        ci95: t_interval(mean, sd, n, CONFIDENCE)?,
        p_value,
    })
}

/// Two-sided exact McNemar test: b = pairs where only the first failed, c =
/// only the second. p = min(1, 2·P(X ≤ min(b,c))) with X ~ Binomial(b+c, 1/2);
/// b + c = 0 → 1.
///
/// Exact at every size, no normal approximation: the tail is summed outwards
/// from min(b, c) relative to its own probability (so nothing underflows) and
/// stops once the terms no longer change the sum, which takes O(√(b+c))
/// terms; the log-probability of the first term comes from ln Γ, accurate to
/// about 1e-7 relative in p at b + c = 10 000 000 and to rounding for
/// b + c ≤ 170.
pub fn mcnemar_exact(b: u32, c: u32) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    (2.0 * binomial_half_cdf(n, b.min(c))).min(1.0)
}

/// P(X ≤ m) for X ~ Binomial(n, 1/2), m ≤ n/2.
fn binomial_half_cdf(n: u32, m: u32) -> f64 {
    let ln_pmf_m = ln_binomial(u64::from(n), u64::from(m)) - f64::from(n) * std::f64::consts::LN_2;
    // Σ_{k ≤ m} pmf(k) / pmf(m); pmf(k−1)/pmf(k) = k/(n−k+1) < 1 below the mode.
    let (mut sum, mut term) = (1.0_f64, 1.0_f64);
    for k in (1..=m).rev() {
        term *= f64::from(k) / f64::from(n - k + 1);
        sum += term;
        if term < sum * f64::EPSILON * 0.1 {
            break;
        }
    }
    (ln_pmf_m + sum.ln()).exp()
}

/// Holm–Bonferroni adjusted p-values, in the input order: sort ascending,
/// adj_(j) = max over i ≤ j of min(1, (m − i + 1)·p_(i)) (1-based), i.e.
/// monotone non-decreasing in sorted order, capped at 1.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running = 0.0_f64;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// The confidence level Holm's step-down procedure gives the comparison with
/// the given 0-based rank (ascending p) among m: 1 − 0.05/(m − rank).
///
/// # Panics
/// If `rank >= m`.
pub fn holm_level(rank: usize, m: usize) -> f64 {
    assert!(rank < m, "rank {rank} out of {m} comparisons");
    1.0 - (1.0 - CONFIDENCE) / (m - rank) as f64
}
