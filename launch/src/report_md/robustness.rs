//! Flights beyond the thesis (docs/robustness.md): the two vehicles (the
//! controllers' model and what the plant flew), one table per experiment
//! with what each controller did, and the verdicts of
//! `quadmpc_metrics::findings::robustness` in sentences.

use super::{label, table_head, table_row};
use quadmpc_metrics::RECOVERY_BAND_M;
use quadmpc_metrics::findings::robustness::{
    Measure, OffsetFree, PRACTICAL_THRESHOLD_PCT, Ranking, RobustnessFindings,
};
use quadmpc_metrics::format::{MISSING, NEVER, num, or_never, pct};
use quadmpc_metrics::robustness::OFFSET_WINDOW_S;
use shared_types::VehicleParams;
use shared_types::outputs::{RobustnessMetrics, TimedRecovery};
use shared_types::scenario::Scenario;
use std::fmt::Write as _;

pub(super) fn section(
    s: &mut String,
    rows: &[RobustnessMetrics],
    findings: &RobustnessFindings,
    scenario: Option<&Scenario>,
) {
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        s,
        "## Robustness: disturbances, mismatch and hard manoeuvres\n"
    );
    let _ = writeln!(
        s,
        "Recovery: peak 3-D error after a disturbance, the time until the error is back within \
         {} m and stays there, and the mean z offset over the {} s after it. A single draw of a \
         deterministic disturbance has no spread to test, so controllers within {} % of each other \
         are called tied (docs/robustness.md).\n",
        num(RECOVERY_BAND_M),
        num(OFFSET_WINDOW_S),
        num(PRACTICAL_THRESHOLD_PCT)
    );
    if let Some(sc) = scenario {
        vehicles(s, sc);
    }
    let mut groups: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        let g = (r.experiment.as_str(), r.reference.as_str());
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    for (e, reference) in groups {
        let members: Vec<&RobustnessMetrics> = rows
            .iter()
            .filter(|r| r.experiment == e && r.reference == reference)
            .collect();
        experiment(s, &format!("{e} / {reference}"), &members);
        let ours = |x: &str, y: &str| x == e && y == reference;
        for r in findings
            .rankings
            .iter()
            .filter(|r| ours(&r.experiment, &r.reference))
        {
            ranking(s, r);
        }
        for o in findings
            .offset_free
            .iter()
            .filter(|o| ours(&o.experiment, &o.reference))
        {
            offset_free(s, o);
        }
        let _ = writeln!(s);
    }
}

/// The controllers' vehicle beside the plant's, when they differ.
fn vehicles(s: &mut String, sc: &Scenario) {
    let plant = sc.mismatch.apply(&sc.vehicle);
    if plant == sc.vehicle && sc.mismatch.payloads.is_empty() {
        return;
    }
    let _ = writeln!(s, "### The vehicle: the controllers' model and the plant\n");
    table_head(
        s,
        &[
            "",
            "mass (kg)",
            "Ixx, Iyy, Izz (kg·m²)",
            "arm (m)",
            "Kf (N/rpm²)",
            "Km (N·m/rpm²)",
        ],
    );
    table_row(
        s,
        &vehicle_cells("controllers, estimator, position loop", &sc.vehicle),
    );
    table_row(s, &vehicle_cells("plant", &plant));
    for p in &sc.mismatch.payloads {
        let inertia = p.inertia_kg_m2.map(num).join(", ");
        table_row(
            s,
            &[
                format!("plant from {} s (payload)", num(p.at_s)),
                format!("+{}", num(p.mass_kg)),
                format!("+{inertia}"),
                String::new(),
                String::new(),
                String::new(),
            ],
        );
    }
    let _ = writeln!(s);
}

fn vehicle_cells(who: &str, v: &VehicleParams) -> [String; 6] {
    [
        who.to_string(),
        num(v.mass_kg),
        v.inertia_kg_m2.map(num).join(", "),
        num(v.arm_length_m),
        num(v.kf_n_per_rpm2),
        num(v.km_nm_per_rpm2),
    ]
}

fn experiment(s: &mut String, name: &str, rows: &[&RobustnessMetrics]) {
    let first = rows[0];
    let _ = writeln!(s, "### {name}\n");
    if !first.conditions.is_empty() {
        let _ = writeln!(s, "Conditions: {}.\n", first.conditions.join("; "));
    }
    for r in &first.recoveries {
        let _ = writeln!(s, "- at {} s: {}", num(r.recovery.t0_s), r.what);
    }
    if !first.recoveries.is_empty() {
        let _ = writeln!(s);
    }
    let unit = &first.unit;
    table_head(
        s,
        &[
            "controller",
            "offset-free",
            "rotor limits",
            &format!("RMSE ({unit})"),
            &format!("max error ({unit})"),
            "after each disturbance: peak (m) / back within (s) / z offset (m)",
            "max tilt (°)",
            "rotor at a limit",
            "compute p50 / p99 (µs)",
            "outcome",
        ],
    );
    for r in rows {
        let recoveries: Vec<String> = r.recoveries.iter().map(recovery_cell).collect();
        table_row(
            s,
            &[
                label(&r.controller),
                if r.offset_free { "on" } else { "off" }.to_string(),
                r.rotor_limits.clone(),
                num(r.rmse),
                num(r.max_err),
                if recoveries.is_empty() {
                    MISSING.to_string()
                } else {
                    recoveries.join("; ")
                },
                num(r.max_tilt_rad.to_degrees()),
                pct(r.rotor_sat_frac),
                format!("{} / {}", num(r.solve_us.median), num(r.solve_us.p99)),
                r.failure
                    .as_ref()
                    .map_or_else(|| "flew".to_string(), |f| format!("**failed**: {f}")),
            ],
        );
    }
    let _ = writeln!(s);
}

fn recovery_cell(timed: &TimedRecovery) -> String {
    let r = &timed.recovery;
    format!(
        "{} / {} / {}",
        num(r.peak_err_m),
        r.back_within_s.map_or_else(|| NEVER.to_string(), num),
        r.mean_err_z_m.map_or_else(|| MISSING.to_string(), num)
    )
}

fn ranking(s: &mut String, r: &Ranking) {
    let by = match &r.measure {
        Measure::PeakAfter(what) => format!("peak error after the {what} (m)"),
        Measure::Rmse { unit } => format!("RMSE ({unit})"),
    };
    let order: Vec<String> = r
        .order
        .iter()
        .map(|(c, v)| format!("{} {}", label(c), num(*v)))
        .collect();
    let setting = format!(
        "offset-free {}, rotor limits {}",
        if r.offset_free { "on" } else { "off" },
        r.rotor_limits
    );
    let verdict = match (r.order.first(), r.order.len()) {
        (Some((best, _)), n) if n > 1 && r.decisive => format!(
            "**{}** is best; the worst is {} % above it",
            label(best),
            num(r.spread_pct)
        ),
        (Some(_), n) if n > 1 => format!(
            "a tie: the spread is {} %, below the {} % threshold",
            num(r.spread_pct),
            num(PRACTICAL_THRESHOLD_PCT)
        ),
        _ => "nothing to compare".to_string(),
    };
    let failed: Vec<String> = r
        .failed
        .iter()
        .map(|(c, why)| format!("{} failed ({why})", label(c)))
        .collect();
    let failed = if failed.is_empty() {
        String::new()
    } else {
        format!(" {}.", failed.join("; "))
    };
    let _ = writeln!(
        s,
        "- {setting}, by {by}: {} — {verdict}.{failed}",
        order.join(", ")
    );
}

fn offset_free(s: &mut String, o: &OffsetFree) {
    let (a, b) = (&o.without.recovery, &o.with.recovery);
    let _ = writeln!(
        s,
        "- {} with offset-free control, after the {}: peak {} → {} m, back within {} m in {} → {} s, \
         z offset {} → {} m.",
        label(&o.controller),
        o.without.what,
        num(a.peak_err_m),
        num(b.peak_err_m),
        num(RECOVERY_BAND_M),
        or_never(a.back_within_s),
        or_never(b.back_within_s),
        a.mean_err_z_m.map_or_else(|| MISSING.to_string(), num),
        b.mean_err_z_m.map_or_else(|| MISSING.to_string(), num),
    );
}
