//! What a signal's samples say about the way it was flown: how often an
//! input switches (chatter), the size of its tick-to-tick steps, and which
//! controller flew which ticks. Shared by the report and the dashboard.

use shared_types::outputs::TelemetryRow;

/// A signal's switching: ticks where its increment changes sign with a jump
/// of more than [`CHATTER_JUMP`] of its physical span (e.g. an input's limit
/// range), so that a bang-bang between the limits counts and noise does not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chatter {
    pub switches: usize,
    /// Switches per tick that could switch (all but the first two).
    pub share: f64,
    /// Switches per second of the samples' time span.
    pub per_s: f64,
}

/// The share of a span an increment must jump to count as a switch.
pub const CHATTER_JUMP: f64 = 0.1;

/// The switching of `(t, value)` samples whose physical span is `span`.
pub fn chatter(samples: &[[f64; 2]], span: f64) -> Chatter {
    let d: Vec<f64> = samples.windows(2).map(|w| w[1][1] - w[0][1]).collect();
    let switches = d
        .windows(2)
        .filter(|w| w[0] * w[1] < 0.0 && w[1].abs() > CHATTER_JUMP * span)
        .count();
    let duration = match (samples.first(), samples.last()) {
        (Some(a), Some(b)) if b[0] > a[0] => b[0] - a[0],
        _ => f64::NAN,
    };
    Chatter {
        switches,
        share: switches as f64 / d.len().saturating_sub(1).max(1) as f64,
        per_s: switches as f64 / duration,
    }
}

/// The delivered torques U2, U3, U4 of a row, N·m.
pub const DELIVERED_TORQUES: [fn(&TelemetryRow) -> f64; 3] =
    [|r| r.u2_nm, |r| r.u3_nm, |r| r.u4_nm];

/// Switches per second of each delivered torque against its limit range
/// (`limits_nm`, ±): a flight too short to span any time has not switched.
pub fn torque_chatter_per_s(rows: &[TelemetryRow], limits_nm: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| {
        let samples: Vec<[f64; 2]> = rows
            .iter()
            .map(|r| [r.t_s, DELIVERED_TORQUES[i](r)])
            .collect();
        let per_s = chatter(&samples, 2.0 * limits_nm[i]).per_s;
        if per_s.is_finite() { per_s } else { 0.0 }
    })
}

/// RMS of the tick-to-tick increment; NaN with fewer than two samples.
pub fn increment_rms(values: &[f64]) -> f64 {
    let sq: Vec<f64> = values.windows(2).map(|w| (w[1] - w[0]).powi(2)).collect();
    if sq.is_empty() {
        return f64::NAN;
    }
    (sq.iter().sum::<f64>() / sq.len() as f64).sqrt()
}

/// The runs of consecutive rows flown by one controller, in order.
pub fn controller_segments(rows: &[TelemetryRow]) -> Vec<(&str, std::ops::Range<usize>)> {
    let mut out: Vec<(&str, std::ops::Range<usize>)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        match out.last_mut() {
            Some((c, range)) if *c == r.controller => range.end = i + 1,
            _ => out.push((&r.controller, i..i + 1)),
        }
    }
    out
}

/// Each controller that flew and its share of the rows (ticks), in the
/// order they first flew.
pub fn controller_shares<'a>(rows: impl Iterator<Item = &'a TelemetryRow>) -> Vec<(String, f64)> {
    let mut ticks: Vec<(String, usize)> = Vec::new();
    for r in rows {
        match ticks.iter_mut().find(|(c, _)| *c == r.controller) {
            Some((_, n)) => *n += 1,
            None => ticks.push((r.controller.clone(), 1)),
        }
    }
    let total: usize = ticks.iter().map(|(_, n)| n).sum();
    ticks
        .into_iter()
        .map(|(c, n)| (c, n as f64 / total as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t_s: f64, controller: &str) -> TelemetryRow {
        TelemetryRow {
            t_s,
            controller: controller.into(),
            ..Default::default()
        }
    }

    #[test]
    fn a_bang_bang_input_switches_every_tick_and_noise_does_not() {
        // ±1 alternating at 100 Hz for 1 s: every tick after the second switches.
        let bang: Vec<[f64; 2]> = (0..101)
            .map(|i| [i as f64 * 0.01, if i % 2 == 0 { 1.0 } else { -1.0 }])
            .collect();
        let c = chatter(&bang, 2.0);
        assert_eq!(c.switches, 99);
        assert!((c.share - 1.0).abs() < 1e-12);
        assert!((c.per_s - 99.0).abs() < 1e-9);
        // The same alternation at 5 % of the span is noise, not chatter.
        let noise: Vec<[f64; 2]> = bang.iter().map(|p| [p[0], 0.05 * p[1]]).collect();
        assert_eq!(chatter(&noise, 2.0).switches, 0);
        // A ramp never switches.
        let ramp: Vec<[f64; 2]> = (0..50).map(|i| [i as f64, i as f64]).collect();
        assert_eq!(chatter(&ramp, 2.0).switches, 0);
    }

    #[test]
    fn increment_rms_of_a_hand_made_signal() {
        // Increments +1, −3, +2: RMS √((1 + 9 + 4) / 3).
        let v = [0.0, 1.0, -2.0, 0.0];
        assert!((increment_rms(&v) - (14.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!(increment_rms(&[1.0]).is_nan());
    }

    #[test]
    fn segments_and_shares_follow_the_controller_that_flew() {
        let rows: Vec<TelemetryRow> = ["lmpc", "lmpc", "nmpc", "fallback-pd", "nmpc"]
            .iter()
            .enumerate()
            .map(|(i, c)| row(i as f64, c))
            .collect();
        let seg = controller_segments(&rows);
        assert_eq!(
            seg,
            vec![
                ("lmpc", 0..2),
                ("nmpc", 2..3),
                ("fallback-pd", 3..4),
                ("nmpc", 4..5)
            ]
        );
        assert_eq!(
            controller_shares(rows.iter()),
            vec![
                ("lmpc".to_string(), 0.4),
                ("nmpc".to_string(), 0.4),
                ("fallback-pd".to_string(), 0.2)
            ]
        );
    }
}
