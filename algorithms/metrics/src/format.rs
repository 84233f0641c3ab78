//! How a metric is printed, in one place, so that `report.md` and the
//! dashboard show the same value the same way. Markdown and egui specifics
//! (escaped pipes, rich text) stay with their callers.

use shared_types::outputs::{Percentiles, Rpy, Xyz};

/// What a missing value prints as (no thesis figure, no such service...).
pub const MISSING: &str = "—";

/// What a time that was never reached prints as (a step that never settled).
pub const NEVER: &str = "never";

/// Three significant decimals, readable for both 1e-3 and 1e3; a non-finite
/// value (a ratio to a diverged flight) is [`MISSING`].
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return MISSING.into();
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else if a >= 100.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.4}")
    }
}

/// Three significant digits, for a cell with little room (the dashboard's
/// tables and plot labels); a non-finite value is [`MISSING`].
pub fn short(v: f64) -> String {
    if !v.is_finite() {
        return MISSING.into();
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else if a >= 0.001 {
        format!("{v:.3}")
    } else {
        format!("{v:.1e}")
    }
}

/// Values in `digits` ([`num`] or [`short`]) joined by `sep`.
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
    fn numbers_keep_three_decimals_of_their_magnitude() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(0.12345), "0.1235");
        assert_eq!(num(1.2345), "1.234");
        assert_eq!(num(12.345), "12.345");
        assert_eq!(num(-123.45), "-123.5");
        assert_eq!(num(54.9), "54.900");
    }

    #[test]
    fn short_numbers_keep_three_significant_digits() {
        assert_eq!(short(0.0), "0");
        assert_eq!(short(0.12345), "0.123");
        assert_eq!(short(1.2345), "1.23");
        assert_eq!(short(12.345), "12.3");
        assert_eq!(short(-123.45), "-123");
        assert_eq!(short(1.827e-13), "1.8e-13");
        assert_eq!(short(f64::NAN), MISSING);
        assert_eq!(join_in(&[1.0, 0.5], " / ", short), "1.00 / 0.500");
        assert_eq!(
            join_or_never(&[None, Some(0.5)], " / ", short),
            "never / 0.500"
        );
    }

    #[test]
    fn very_small_and_very_large_numbers_are_in_exponent_form() {
        assert_eq!(num(1.827e-13), "1.827e-13");
        assert_eq!(num(0.000999), "9.990e-4");
        assert_eq!(num(0.001), "0.0010");
        assert_eq!(num(123_456.0), "1.235e5");
    }

    #[test]
    fn what_is_not_a_number_prints_as_missing() {
        assert_eq!(num(f64::INFINITY), MISSING);
        assert_eq!(num(f64::NAN), MISSING);
        assert_eq!(or_missing(None), MISSING);
        assert_eq!(or_never(None), NEVER);
        assert_eq!(or_never(Some(0.25)), "0.2500");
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
        assert_eq!(xyz(&v, ", "), "1.000, 0.5000, 0");
        let times = Rpy {
            roll: Some(0.24),
            pitch: None,
            yaw: Some(2.0),
        };
        assert_eq!(rpy_or_never(&times, " / "), "0.2400 / never / 2.000");
        let p = Percentiles {
            median: 2.0,
            p99: 150.0,
            max: 1e6,
        };
        assert_eq!(percentiles(&p), "2.000 / 150.0 / 1.000e6");
    }
}
