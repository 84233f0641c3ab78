//! Trajectory tracking, one table per path, with the thesis's Tables
//! 5.15–5.17 beside the flights they compare with.

use super::{diverged_mark, label, table_head, table_row};
use quadmpc_metrics::findings::compares_with_thesis;
use quadmpc_metrics::format::{MISSING, join, num, pct, shares, xyz};
use shared_types::outputs::TrackingMetrics;
use shared_types::{ControllerKind, thesis};
use std::collections::BTreeMap;
use std::fmt::Write as _;

pub(super) fn section(s: &mut String, rows: &[TrackingMetrics]) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Trajectory tracking (thesis Tables 5.7–5.17)\n");
    let mut by_path: BTreeMap<&str, Vec<&TrackingMetrics>> = BTreeMap::new();
    for r in rows {
        by_path.entry(r.trajectory.as_str()).or_default().push(r);
    }
    for (path, rows) in by_path {
        let _ = writeln!(s, "### {path}\n");
        let from = format!("from {} s", num(rows[0].window_start_s));
        let _ = writeln!(
            s,
            "Whole flight: from the ground, the take-off and the jump onto the path included; \
             {from}: the tracking window (`reference.tracking_window_start_s`).\n"
        );
        table_head(
            s,
            &[
                "controller",
                "σ (rad)",
                "feed-fwd",
                "RMSE x, y, z (m), whole flight",
                "thesis RMSE x, y, z (\"%\")",
                &format!("RMSE x, y, z (m), {from}"),
                "IAE x, y, z (m·s), whole flight",
                "max error x, y, z (m), whole flight",
                &format!("max error x, y, z (m), {from}"),
                "torque at limit U2, U3, U4, delivered",
                "torque at limit U2, U3, U4, commanded",
                "∫\\|U1\\|dt (N·s)",
                "missed ticks",
                "chatter U2, U3, U4 (switches/s)",
                "flown by (% of ticks)",
            ],
        );
        for r in rows {
            table_row(s, &cells(path, r));
        }
        let _ = writeln!(s);
    }
}

fn cells(path: &str, r: &TrackingMetrics) -> [String; 15] {
    let thesis = ControllerKind::from_name(&r.controller)
        .filter(|_| compares_with_thesis(r))
        .and_then(|k| thesis::tracking_rmse_pct(path, k));
    let (sat, commanded) = (r.torque_sat_frac, r.torque_sat_frac_commanded);
    [
        format!("{}{}", label(&r.controller), diverged_mark(r.diverged)),
        num(r.disturbance_sigma_rad),
        (if r.position_feedforward { "yes" } else { "no" }).into(),
        xyz(&r.rmse_m, ", "),
        thesis.map_or_else(|| MISSING.into(), |t| join(&[t.x, t.y, t.z], ", ")),
        window(&r.rmse_window_m),
        xyz(&r.iae_m_s, ", "),
        xyz(&r.max_err_m, ", "),
        window(&r.max_err_window_m),
        shares(&[sat.u2, sat.u3, sat.u4], ", "),
        shares(&[commanded.u2, commanded.u3, commanded.u4], ", "),
        num(r.effort_abs.u1),
        r.missed_ticks.to_string(),
        join(
            &[r.chatter_per_s.u2, r.chatter_per_s.u3, r.chatter_per_s.u4],
            ", ",
        ),
        flown_by(r),
    ]
}

/// "LMPC 36.5 %, NMPC 60.3 %", in the order they flew; one controller: its name.
fn flown_by(r: &TrackingMetrics) -> String {
    match r.flown_by.as_slice() {
        [] => MISSING.into(),
        [only] => label(&only.controller),
        all => all
            .iter()
            .map(|f| format!("{} {}", label(&f.controller), pct(f.share)))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// A window's figures; none for a flight that ended before its start.
fn window(m: &Option<shared_types::outputs::Xyz>) -> String {
    m.as_ref().map_or_else(|| MISSING.into(), |m| xyz(m, ", "))
}
