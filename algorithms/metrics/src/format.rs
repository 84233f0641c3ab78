//! How a metric is printed, in one place, so that `report.md` and the
//! dashboard show the same value the same way. Markdown and egui specifics
//! (escaped pipes, rich text) stay with their callers.

use shared_types::outputs::{Percentiles, Rpy, Xyz};

/// What a missing value prints as (no thesis figure, no such service...).
pub const MISSING: &str = "—";

/// What a time that was never reached prints as (a step that never settled).
pub const NEVER: &str = "never";

/// Three significant digits, the one way report.md and the dashboard print
/// a number: `-97.145` → `-97.1`, `0.19932` → `0.199`, `669.59` → `670`,
/// `0.0100` → `0.01` (no trailing zeros), outside [1e-3, 1e5) `1.41e-9`.
/// A non-finite value (a ratio to a diverged flight) is [`MISSING`].
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return MISSING.into();
    }
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Values in `digits` ([`num`], or a caller's own) joined by `sep`.
pub fn join_in(values: &[f64], sep: &str, digits: fn(f64) -> String) -> String {
    values
        .iter()
        .map(|&v| digits(v))
        .collect::<Vec<_>>()
        .join(sep)
}

/// Times that may never have come, in `digits`, joined by `sep`.
pub fn join_or_never(values: &[Option<f64>], sep: &str, digits: fn(f64) -> String) -> String {
    values
        .iter()
        .map(|v| v.map_or_else(|| NEVER.into(), digits))
        .collect::<Vec<_>>()
        .join(sep)
}

/// A share in 0..=1 as a percentage with one decimal: `0.0123` → `1.2 %`.
pub fn pct(frac: f64) -> String {
    format!("{:.1} %", 100.0 * frac)
}

/// Shares in [`pct`] joined by `sep` (a torque's time at its limit, U2–U4).
pub fn shares(fracs: &[f64], sep: &str) -> String {
    fracs.iter().map(|&f| pct(f)).collect::<Vec<_>>().join(sep)
}

/// A time that may never have come (settling, rise): [`num`] or [`NEVER`].
pub fn or_never(v: Option<f64>) -> String {
    v.map_or_else(|| NEVER.into(), num)
}

/// A value that may be absent: [`num`] or [`MISSING`].
pub fn or_missing(v: Option<f64>) -> String {
    v.map_or_else(|| MISSING.into(), num)
}

/// Values in [`num`] joined by `sep` (`", "` in report.md, `" / "` in the
/// dashboard's cells).
pub fn join(values: &[f64], sep: &str) -> String {
    join_in(values, sep, num)
}

/// x, y, z in [`num`], joined by `sep`.
pub fn xyz(v: &Xyz, sep: &str) -> String {
    join(&[v.x, v.y, v.z], sep)
}

/// Roll, pitch, yaw in [`num`], joined by `sep`.
pub fn rpy(v: &Rpy<f64>, sep: &str) -> String {
    join(&[v.roll, v.pitch, v.yaw], sep)
}

/// Roll, pitch, yaw times that may never have come, joined by `sep`.
pub fn rpy_or_never(v: &Rpy<Option<f64>>, sep: &str) -> String {
    join_or_never(&[v.roll, v.pitch, v.yaw], sep, num)
}

/// Median / p99 / max, the order every timing cell uses.
pub fn percentiles(p: &Percentiles) -> String {
    join(&[p.median, p.p99, p.max], " / ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_three_significant_digits_and_no_trailing_zeros() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(0.12345), "0.123");
        assert_eq!(num(1.2345), "1.23");
        assert_eq!(num(12.345), "12.3");
        assert_eq!(num(-97.145), "-97.1");
        assert_eq!(num(-123.45), "-123");
        assert_eq!(num(669.59), "670");
        assert_eq!(num(54.9), "54.9");
        assert_eq!(num(0.0100), "0.01");
        assert_eq!(num(1.0), "1");
        // Rounding up into the next decade keeps its digits.
        assert_eq!(num(99.96), "100");
        assert_eq!(join_in(&[1.0, 0.5], " / ", num), "1 / 0.5");
        assert_eq!(join_or_never(&[None, Some(0.5)], " / ", num), "never / 0.5");
    }

    #[test]
    fn very_small_and_very_large_numbers_are_in_exponent_form() {
        assert_eq!(num(1.827e-13), "1.83e-13");
        assert_eq!(num(0.000999), "9.99e-4");
        assert_eq!(num(0.001), "0.001");
        assert_eq!(num(123_456.0), "1.23e5");
    }

    #[test]
    fn what_is_not_a_number_prints_as_missing() {
        assert_eq!(num(f64::INFINITY), MISSING);
        assert_eq!(num(f64::NAN), MISSING);
        assert_eq!(or_missing(None), MISSING);
        assert_eq!(or_never(None), NEVER);
        assert_eq!(or_never(Some(0.25)), "0.25");
    }

    #[test]
    fn shares_are_percent_with_one_decimal() {
        assert_eq!(pct(0.0123), "1.2 %");
        assert_eq!(pct(1.0), "100.0 %");
        assert_eq!(pct(0.0), "0.0 %");
        assert_eq!(shares(&[0.5, 0.001, 0.0456], ", "), "50.0 %, 0.1 %, 4.6 %");
    }

    #[test]
    fn triples_keep_their_order_and_separator() {
        let v = Xyz {
            x: 1.0,
            y: 0.5,
            z: 0.0,
        };
        assert_eq!(xyz(&v, ", "), "1, 0.5, 0");
        let times = Rpy {
            roll: Some(0.24),
            pitch: None,
            yaw: Some(2.0),
        };
        assert_eq!(rpy_or_never(&times, " / "), "0.24 / never / 2");
        let p = Percentiles {
            median: 2.0,
            p99: 150.0,
            max: 1e6,
        };
        assert_eq!(percentiles(&p), "2 / 150 / 1.00e6");
    }
}
