//! Step metrics from the plant's fine trace: per tick interval the extremes,
//! mean and mean square of an angle over the plant's steps
//! ([`shared_types::AttitudeTrace`]). At Ts = 0.1 s the controller's samples
//! miss a peak between two of them; the trace does not.

use crate::SETTLING_BAND;

/// One angle over one tick's interval `(t_end_s − Ts, t_end_s]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub t_end_s: f64,
    pub min: f64,
    pub max: f64,
    pub mean: f64,
    pub mean_sq: f64,
}

/// Overshoot (% of the step) and settling time of a step from `y0` to
/// `target` applied at `t_step`, over the intervals after it. Settling is
/// the end of the last interval that leaves the ±2 % band: an upper bound,
/// late by less than one interval; `None` if the last one still leaves it.
pub fn step(intervals: &[Interval], y0: f64, target: f64, t_step: f64) -> (f64, Option<f64>) {
    let span = target - y0;
    let after: Vec<&Interval> = intervals.iter().filter(|i| i.t_end_s > t_step).collect();
    if span == 0.0 || after.is_empty() {
        return (0.0, None);
    }
    // Progress towards the target (0 at y0, 1 at it): lowest and highest.
    let progress = |i: &Interval| {
        let (a, b) = ((i.min - y0) / span, (i.max - y0) / span);
        (a.min(b), a.max(b))
    };
    let peak = after
        .iter()
        .map(|i| progress(i).1)
        .fold(f64::NEG_INFINITY, f64::max);
    let overshoot_pct = ((peak - 1.0) * 100.0).max(0.0);
    let leaves = |i: &&Interval| {
        let (lo, hi) = progress(i);
        lo < 1.0 - SETTLING_BAND || hi > 1.0 + SETTLING_BAND
    };
    let settling_s = match after.iter().rposition(leaves) {
        None => Some(0.0),
        Some(last) if last + 1 == after.len() => None,
        Some(last) => Some(after[last].t_end_s - t_step),
    };
    (overshoot_pct, settling_s)
}

/// RMS of `reference − angle` over the intervals, `reference[k]` held over
/// interval k: the continuous error, not its samples.
pub fn rmse(intervals: &[Interval], reference: &[f64]) -> f64 {
    let squares: Vec<f64> = intervals
        .iter()
        .zip(reference)
        .map(|(i, r)| (r * r - 2.0 * r * i.mean + i.mean_sq).max(0.0))
        .collect();
    if squares.is_empty() {
        return 0.0;
    }
    (squares.iter().sum::<f64>() / squares.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Intervals of `y(t)` sampled every `h` over ticks `ts` apart.
    fn traced(y: impl Fn(f64) -> f64, ts: f64, ticks: usize, h: f64) -> Vec<Interval> {
        let per = (ts / h).round() as usize;
        (1..=ticks)
            .map(|k| {
                let v: Vec<f64> = (1..=per)
                    .map(|j| y((k - 1) as f64 * ts + j as f64 * h))
                    .collect();
                let n = v.len() as f64;
                Interval {
                    t_end_s: k as f64 * ts,
                    min: v.iter().copied().fold(f64::INFINITY, f64::min),
                    max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    mean: v.iter().sum::<f64>() / n,
                    mean_sq: v.iter().map(|x| x * x).sum::<f64>() / n,
                }
            })
            .collect()
    }

    /// A damped response 1 − e^{−ζωt}(cos ω_d t + …) peaking at 0.25 s, midway
    /// between samples 0.1 s apart; the trace sees the peak the samples miss.
    #[test]
    fn the_trace_finds_the_peak_between_samples() {
        let zeta = 0.3_f64;
        let wd = std::f64::consts::PI / 0.25;
        let wn = wd / (1.0 - zeta * zeta).sqrt();
        let y = |t: f64| {
            1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin())
        };
        let exact_pct = 100.0 * (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        let (overshoot, settling) = step(&traced(y, 0.1, 40, 0.001), 0.0, 1.0, 0.0);
        assert!(
            (overshoot - exact_pct).abs() < 0.05,
            "{overshoot} vs {exact_pct}"
        );
        let sampled_peak = (1..=40).map(|k| y(k as f64 * 0.1)).fold(0.0, f64::max);
        assert!(
            100.0 * (sampled_peak - 1.0) < exact_pct - 5.0,
            "{sampled_peak}"
        );
        // The last excursion beyond ±2 % ends within the interval reported.
        let s = settling.expect("settles");
        let last_out = (0..4000)
            .map(|j| j as f64 * 0.001)
            .filter(|&t| (y(t) - 1.0).abs() > SETTLING_BAND)
            .fold(0.0, f64::max);
        assert!(s >= last_out && s - last_out < 0.1, "{s} vs {last_out}");
    }

    #[test]
    fn a_response_still_outside_the_band_at_the_end_has_not_settled() {
        let (_, settling) = step(&traced(|t| t, 0.1, 5, 0.01), 0.0, 1.0, 0.0);
        assert_eq!(settling, None);
    }

    #[test]
    fn a_downward_step_measures_the_same_as_an_upward_one() {
        let up = traced(|t| 1.0 - (-5.0 * t).exp() * (9.0 * t).cos(), 0.1, 30, 0.001);
        let down: Vec<Interval> = up
            .iter()
            .map(|i| Interval {
                min: -i.max,
                max: -i.min,
                mean: -i.mean,
                ..*i
            })
            .collect();
        assert_eq!(step(&up, 0.0, 1.0, 0.0), step(&down, 0.0, -1.0, 0.0));
    }

    /// A sine about a held reference of 0: the RMS is amplitude / √2, which
    /// the samples at the sine's zeros would call 0.
    #[test]
    fn the_rmse_is_that_of_the_continuous_error() {
        let y = |t: f64| (2.0 * std::f64::consts::PI * 5.0 * t).sin();
        let e = rmse(&traced(y, 0.1, 20, 0.0005), &[0.0; 20]);
        assert!((e - 0.5_f64.sqrt()).abs() < 1e-3, "{e}");
        let held = rmse(&traced(|_| 0.25, 0.1, 3, 0.01), &[1.0, 1.0, 0.25]);
        let want = ((0.75f64.powi(2) * 2.0) / 3.0).sqrt();
        assert!((held - want).abs() < 1e-12, "{held} vs {want}");
    }
}
