//! The attitude-only tests: step transients, sine tracking and effort, per
//! experiment, with the thesis's Tables 5.1–5.5 beside ours.

use super::{beside_thesis, diverged_mark, label, table_head, table_row};
use quadmpc_metrics::findings::{FamilySettings, experiment_of};
use quadmpc_metrics::format::{join, num, or_never, rpy};
use shared_types::outputs::AttitudeMetrics;
use shared_types::{ControllerKind, thesis};
use std::fmt::Write as _;

pub(super) fn section(s: &mut String, rows: &[AttitudeMetrics], families: &[FamilySettings]) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(s, "## Attitude-only tests (thesis Tables 5.1–5.5)\n");
    for family in families {
        let rows: Vec<&AttitudeMetrics> = rows
            .iter()
            .filter(|r| experiment_of(&r.flight) == family.experiment)
            .collect();
        let _ = writeln!(
            s,
            "### `{}` — {}{}\n",
            family.experiment,
            settings(family),
            if family.thesis_settings {
                " (the thesis's attitude settings)"
            } else {
                " (not the thesis's settings: its figures are shown for orientation only)"
            }
        );
        for test in ["step", "sine"] {
            let rows: Vec<&AttitudeMetrics> =
                rows.iter().copied().filter(|r| r.test == test).collect();
            if rows.is_empty() {
                continue;
            }
            if test == "step" {
                step_table(s, &rows);
            } else {
                sine_table(s, &rows);
            }
            let _ = writeln!(s);
            effort_table(s, test, &rows);
            let _ = writeln!(s);
        }
    }
}

/// The horizons of one experiment; who flew which only when they differ
/// (NMPC flies Np 20 in the thesis's tracking settings, docs/thesis.md).
fn settings(family: &FamilySettings) -> String {
    let text = |h: &shared_types::outputs::HorizonSettings| {
        format!("Ts {} s, Np {}, Nc {}", num(h.ts_s), h.np, h.nc)
    };
    match family.groups.as_slice() {
        [(h, _)] => text(h),
        groups => groups
            .iter()
            .map(|(h, who)| {
                let who: Vec<String> = who.iter().map(|c| label(c)).collect();
                format!("{} ({})", text(h), who.join(", "))
            })
            .collect::<Vec<_>>()
            .join("; "),
    }
}

fn kind(r: &AttitudeMetrics) -> Option<ControllerKind> {
    ControllerKind::from_name(&r.controller)
}

/// Solve time median / p99 (µs).
fn solve(r: &AttitudeMetrics) -> String {
    join(&[r.solve_us.median, r.solve_us.p99], " / ")
}

/// Where the figures of `rows` come from, in words.
fn measured_from(rows: &[&AttitudeMetrics], what: &str) -> String {
    let steps: Vec<Option<f64>> = rows.iter().map(|r| r.trace_step_s).collect();
    match steps.first().copied().flatten() {
        Some(h) if steps.iter().all(|s| *s == Some(h)) => format!(
            "{what} from the plant's {} ms trace, between the controller's samples too",
            num(h * 1e3)
        ),
        _ if steps.iter().all(Option::is_none) => format!("{what} at the controller's samples"),
        _ => format!(
            "{what} from the plant's trace where the flight has one, else at the controller's samples"
        ),
    }
}

fn step_table(s: &mut String, rows: &[&AttitudeMetrics]) {
    let _ = writeln!(
        s,
        "**1 rad step on roll, pitch and yaw at once** — overshoot (%) and 2 % settling time (s), ours | thesis. \
         {}; settling is the end of the last sample interval that leaves the band (late by less than one). \
         \"At samples\": the overshoot the controller's samples alone show.\n",
        measured_from(rows, "Overshoot, settling and RMSE")
    );
    table_head(
        s,
        &[
            "controller",
            "overshoot φ",
            "θ",
            "ψ",
            "at samples φ, θ, ψ",
            "settling φ",
            "θ",
            "ψ",
            "rise φ (s)",
            "RMSE φ, θ, ψ (rad)",
            "solve median / p99 (µs)",
        ],
    );
    for r in rows {
        let th = kind(r).and_then(thesis::step_transient);
        let (os, st) = (r.overshoot_pct, r.settling_s);
        table_row(
            s,
            &[
                format!("{}{}", label(&r.controller), diverged_mark(r.diverged)),
                beside_thesis(num(os.roll), th.map(|t| t.overshoot_pct.roll)),
                beside_thesis(num(os.pitch), th.map(|t| t.overshoot_pct.pitch)),
                beside_thesis(num(os.yaw), th.map(|t| t.overshoot_pct.yaw)),
                rpy(&r.overshoot_sampled_pct, ", "),
                beside_thesis(or_never(st.roll), th.map(|t| t.settling_s.roll)),
                beside_thesis(or_never(st.pitch), th.map(|t| t.settling_s.pitch)),
                beside_thesis(or_never(st.yaw), th.map(|t| t.settling_s.yaw)),
                or_never(r.rise_s.roll),
                rpy(&r.rmse_rad, ", "),
                solve(r),
            ],
        );
    }
}

fn sine_table(s: &mut String, rows: &[&AttitudeMetrics]) {
    let _ = writeln!(
        s,
        "**Sine references on roll, pitch and yaw** — tracking RMSE (rad), {}.\n",
        measured_from(rows, "RMSE")
    );
    table_head(
        s,
        &["controller", "RMSE φ", "θ", "ψ", "solve median / p99 (µs)"],
    );
    for r in rows {
        table_row(
            s,
            &[
                format!("{}{}", label(&r.controller), diverged_mark(r.diverged)),
                num(r.rmse_rad.roll),
                num(r.rmse_rad.pitch),
                num(r.rmse_rad.yaw),
                solve(r),
            ],
        );
    }
}

fn effort_table(s: &mut String, test: &str, rows: &[&AttitudeMetrics]) {
    let table = if test == "step" { "5.4" } else { "5.5" };
    let _ = writeln!(
        s,
        "**Control effort, {test}** (N·m·s; N²·m²·s) — ours, and the thesis's signed |∫U dt| (Table {table})\n"
    );
    table_head(
        s,
        &[
            "controller",
            "∫\\|U2\\|dt",
            "∫\\|U3\\|dt",
            "∫\\|U4\\|dt",
            "∫U2²dt",
            "∫U3²dt",
            "∫U4²dt",
            "\\|∫U2 dt\\| ours \\| thesis",
            "\\|∫U3 dt\\| ours \\| thesis",
            "\\|∫U4 dt\\| ours \\| thesis",
        ],
    );
    for r in rows {
        let th = kind(r).and_then(|k| thesis::attitude_effort_signed(test, k));
        let (abs, sq, signed) = (r.effort_abs, r.effort_sq, r.effort_signed_abs);
        table_row(
            s,
            &[
                label(&r.controller),
                num(abs.u2),
                num(abs.u3),
                num(abs.u4),
                num(sq.u2),
                num(sq.u3),
                num(sq.u4),
                beside_thesis(num(signed.u2), th.map(|t| t.u2)),
                beside_thesis(num(signed.u3), th.map(|t| t.u3)),
                beside_thesis(num(signed.u4), th.map(|t| t.u4)),
            ],
        );
    }
}
