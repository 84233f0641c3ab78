//! The rules a time plot draws by, as pure functions: its y range, the
//! envelope of a chattering signal, the percentile bands of compute time, and
//! where event labels go so that they do not overlap.

/// A plot's smallest y span, so that numerical noise (a yaw of 1e-7 rad)
/// stays a flat line instead of filling the panel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MinSpan {
    pub span: f64,
    /// Errors and times: the axis starts at 0 (or below, for negative data).
    pub from_zero: bool,
}

/// The y bounds for data in `lo..=hi`: the data's range, widened to
/// `min.span` about its centre (or up from 0) when it is narrower.
pub(crate) fn y_bounds((lo, hi): (f64, f64), min: MinSpan) -> (f64, f64) {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 0.0) };
    if min.from_zero {
        let lo = lo.min(0.0);
        (lo, hi.max(lo + min.span))
    } else if hi - lo < min.span {
        let c = 0.5 * (lo + hi);
        (c - 0.5 * min.span, c + 0.5 * min.span)
    } else {
        (lo, hi)
    }
}

/// The samples of one pixel column: their time, extremes and mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Envelope {
    pub t_s: f64,
    pub min: f64,
    pub max: f64,
    pub mean: f64,
}

/// `(t, value)` samples (in time order) in `bins` equal time bins; empty bins
/// are left out. Each bin's time is the mean of its samples' times.
pub(crate) fn envelope(samples: &[[f64; 2]], bins: usize) -> Vec<Envelope> {
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Vec::new();
    };
    let (t0, width) = (first[0], (last[0] - first[0]) / bins.max(1) as f64);
    let mut out: Vec<(usize, Envelope, usize)> = Vec::new();
    for &[t, v] in samples {
        let bin = if width > 0.0 {
            (((t - t0) / width) as usize).min(bins - 1)
        } else {
            0
        };
        match out.last_mut() {
            Some((b, e, n)) if *b == bin => {
                e.t_s += t;
                e.min = e.min.min(v);
                e.max = e.max.max(v);
                e.mean += v;
                *n += 1;
            }
            _ => out.push((
                bin,
                Envelope {
                    t_s: t,
                    min: v,
                    max: v,
                    mean: v,
                },
                1,
            )),
        }
    }
    out.into_iter()
        .map(|(_, e, n)| Envelope {
            t_s: e.t_s / n as f64,
            mean: e.mean / n as f64,
            ..e
        })
        .collect()
}

/// Compute time over one bin (its first to last sample): its median and
/// 99th percentile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Percentiles {
    pub from_s: f64,
    pub to_s: f64,
    pub p50: f64,
    pub p99: f64,
}

/// `(t, value)` samples (in time order) in bins of `bin_s` from the first
/// sample: each bin's p50 and p99 (nearest rank), and the samples above
/// their bin's p99.
pub(crate) fn percentile_bins(
    samples: &[[f64; 2]],
    bin_s: f64,
) -> (Vec<Percentiles>, Vec<[f64; 2]>) {
    let Some(t0) = samples.first().map(|s| s[0]) else {
        return (Vec::new(), Vec::new());
    };
    let mut bins = Vec::new();
    let mut above = Vec::new();
    for bin in
        samples.chunk_by(|a, b| ((a[0] - t0) / bin_s).floor() == ((b[0] - t0) / bin_s).floor())
    {
        let mut v: Vec<f64> = bin.iter().map(|s| s[1]).collect();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        let (p50, p99) = (rank(0.5), rank(0.99));
        bins.push(Percentiles {
            from_s: bin[0][0],
            to_s: bin[bin.len() - 1][0],
            p50,
            p99,
        });
        above.extend(bin.iter().filter(|s| s[1] > p99));
    }
    (bins, above)
}

/// The row (0 = top) for each label at `x_px` (ascending) of width
/// `width_px`: the first row where it clears the label before it.
pub(crate) fn label_rows(labels: &[(f32, f32)]) -> Vec<usize> {
    let mut row_end: Vec<f32> = Vec::new();
    labels
        .iter()
        .map(|&(x, w)| {
            let row = row_end
                .iter()
                .position(|&end| x >= end)
                .unwrap_or(row_end.len());
            if row == row_end.len() {
                row_end.push(0.0);
            }
            row_end[row] = x + w;
            row
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const CENTRED: MinSpan = MinSpan {
        span: 0.05,
        from_zero: false,
    };

    #[test]
    fn noise_is_shown_on_the_minimum_span_about_its_centre() {
        let (lo, hi) = y_bounds((-2e-7, 8e-7), CENTRED);
        assert!((lo - (3e-7 - 0.025)).abs() < 1e-15 && (hi - (3e-7 + 0.025)).abs() < 1e-15);
        // Wider data keeps its own range.
        assert_eq!(y_bounds((-1.0, 2.0), CENTRED), (-1.0, 2.0));
        // No data at all: the span about 0.
        assert_eq!(
            y_bounds((f64::INFINITY, f64::NEG_INFINITY), CENTRED),
            (-0.025, 0.025)
        );
    }

    #[test]
    fn errors_start_at_zero() {
        let from_zero = MinSpan {
            span: 0.5,
            from_zero: true,
        };
        assert_eq!(y_bounds((1e-6, 2e-6), from_zero), (0.0, 0.5));
        assert_eq!(y_bounds((0.2, 3.0), from_zero), (0.0, 3.0));
    }

    #[test]
    fn envelope_bins_hold_each_columns_extremes_and_mean() {
        // ±1 alternating over 10 samples at t = 0..9 in 2 bins of 4.5 s.
        let s: Vec<[f64; 2]> = (0..10)
            .map(|i| [i as f64, if i % 2 == 0 { 1.0 } else { -1.0 }])
            .collect();
        let e = envelope(&s, 2);
        assert_eq!(e.len(), 2);
        // Bin 0 holds t = 0..4 (five samples: three +1, two −1).
        assert_eq!((e[0].t_s, e[0].min, e[0].max), (2.0, -1.0, 1.0));
        assert!((e[0].mean - 0.2).abs() < 1e-12);
        // Bin 1 holds t = 5..9, the last sample included.
        assert_eq!((e[1].t_s, e[1].min, e[1].max), (7.0, -1.0, 1.0));
        assert!((e[1].mean + 0.2).abs() < 1e-12);
    }

    #[test]
    fn a_compute_spike_is_a_point_above_its_seconds_p99() {
        // Two seconds at 100 Hz of 100 µs, one 11 ms spike at 1.5 s.
        let s: Vec<[f64; 2]> = (0..200)
            .map(|i| {
                let t = i as f64 * 0.01;
                [
                    t,
                    if i == 150 {
                        11_000.0
                    } else {
                        100.0 + (i % 10) as f64
                    },
                ]
            })
            .collect();
        let (bins, above) = percentile_bins(&s, 1.0);
        assert_eq!(bins.len(), 2);
        assert_eq!((bins[0].p50, bins[0].p99), (104.0, 109.0));
        // The spike took a 100 µs place: the median moves up one, and the
        // spike is the second's top 1 %, above its p99.
        assert_eq!((bins[1].p50, bins[1].p99), (105.0, 109.0));
        assert_eq!(above, vec![[1.5, 11_000.0]]);
        assert_eq!((bins[1].from_s, bins[1].to_s), (s[100][0], s[199][0]));
    }

    #[test]
    fn labels_that_would_overlap_go_one_row_down() {
        // 0..40 and 45..85 fit one row; 10 overlaps the first; 90 fits row 0 again.
        let rows = label_rows(&[(0.0, 40.0), (10.0, 30.0), (45.0, 40.0), (90.0, 10.0)]);
        assert_eq!(rows, vec![0, 1, 0, 0]);
    }
}
