//! The discussion: each finding of the run as one sentence with its numbers.

use super::label;
use quadmpc_metrics::findings::load::ControllerLoad;
use quadmpc_metrics::findings::robustness::PRACTICAL_THRESHOLD_PCT;
use quadmpc_metrics::findings::{
    Disturbed, Diverged, Findings, ModelGap, PathFindings, Saturation, Sensitivity,
};
use quadmpc_metrics::format::{num, pct};
use shared_types::ControllerKind;
use std::fmt::Write as _;

pub(super) fn section(s: &mut String, f: &Findings, warnings: &[String]) {
    let _ = writeln!(s, "## Discussion (computed from the numbers above)\n");
    for p in &f.paths {
        ordering(s, p);
        feedforward(s, p);
        disturbance(s, p);
    }
    saturation(s, &f.saturation);
    load(s, &f.load);
    envelope(s, &f.diverged, warnings);
    if let Some(gap) = &f.model_gap {
        model_gap(s, gap);
    }
    // With a flight lost, the warnings may be why: they close the discussion.
    if !f.diverged.is_empty() && !warnings.is_empty() {
        let _ = writeln!(s, "{}", warned(warnings));
    }
}

fn ordering(s: &mut String, p: &PathFindings) {
    let Some(o) = p.ordering else { return };
    let _ = writeln!(
        s,
        "- **{}**, no disturbance: horizontal RMSE LMPC {} m, FBL+LMPC {} m, NMPC {} m. \
         The thesis's ordering NMPC ≤ FBL+LMPC < LMPC {}. The spread between the best and the worst is {} % of the worst{}.",
        p.trajectory,
        num(o.lmpc_m),
        num(o.fbl_lmpc_m),
        num(o.nmpc_m),
        if o.holds {
            "**holds**"
        } else {
            "**does not hold** here"
        },
        num(o.spread_pct),
        if o.spread_pct < PRACTICAL_THRESHOLD_PCT {
            format!(
                ": below the {PRACTICAL_THRESHOLD_PCT} % that matters in practice, so no controller tracks better here"
            )
        } else {
            String::new()
        },
    );
}

fn feedforward(s: &mut String, p: &PathFindings) {
    if p.feedforward.is_empty() {
        return;
    }
    let parts: Vec<String> = p
        .feedforward
        .iter()
        .map(|f| {
            format!(
                "{} {} → {} m ({} %)",
                f.controller.label(),
                num(f.plain_m),
                num(f.feedforward_m),
                num(f.change_pct)
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "- **{}**, feed-forward of the path's velocity and acceleration into the position loop: \
         horizontal RMSE {} — that share of the error is the outer loop's lag, not the attitude controller's.",
        p.trajectory,
        parts.join("; ")
    );
}

fn disturbance(s: &mut String, p: &PathFindings) {
    if p.disturbance.is_empty() {
        return;
    }
    let parts: Vec<String> = p.disturbance.iter().map(sensitivity).collect();
    let verdict = p.degradation.map_or_else(String::new, |d| {
        format!(
            " On this one noise seed the thesis's \"LMPC and FBL+LMPC degrade more than NMPC\" \
             would {}hold in RMSE (largest gap to NMPC: {} % of the undisturbed RMSE); one seed \
             cannot say whether that is significant (the default job's angle-noise sweep \
             flies the circle over many seeds).",
            if d.holds { "" } else { "not " },
            num(d.largest_gap_pct)
        )
    });
    let _ = writeln!(
        s,
        "- **{}** under the angle disturbance: {}.{verdict}",
        p.trajectory,
        parts.join("; ")
    );
}

fn sensitivity(x: &Sensitivity) -> String {
    let who = x.controller.label();
    match x.disturbed {
        Disturbed::Diverged => format!("{who} diverged at σ = {} rad", num(x.sigma_rad)),
        Disturbed::Flew { rmse_m, ratio } => format!(
            "{who} {} m → {} m (×{}) at σ = {} rad",
            num(x.plain_m),
            num(rmse_m),
            num(ratio),
            num(x.sigma_rad)
        ),
    }
}

/// The thesis's conclusions on load, against the compute measured here.
fn load(s: &mut String, load: &[ControllerLoad]) {
    if load.is_empty() {
        return;
    }
    let parts: Vec<String> = load
        .iter()
        .map(|l| {
            format!(
                "{} median {} µs, worst p99 {} µs ({} of its {} ms sample time)",
                l.controller.label(),
                num(l.median_us),
                num(l.p99_us),
                pct(l.p99_share),
                num(l.ts_s * 1e3)
            )
        })
        .collect();
    let find = |k| load.iter().find(|l| l.controller == k);
    let nmpc = find(ControllerKind::Nmpc).map_or(String::new(), |n| {
        format!(
            " The thesis finds NMPC very hard to run in real time on conventional hardware: here its worst tick {} its deadline.",
            if n.p99_share < 1.0 { "keeps" } else { "**misses**" }
        )
    });
    let fbl = match (find(ControllerKind::FblLmpc), find(ControllerKind::Nmpc)) {
        (Some(f), Some(n)) if f.median_us > 0.0 => format!(
            " It finds FBL+LMPC preferable for its considerably lower load: here NMPC's median is {}× FBL+LMPC's.",
            num(n.median_us / f.median_us)
        ),
        _ => String::new(),
    };
    let _ = writeln!(
        s,
        "- **Compute per tick** (the attitude-mpc service on this machine; timings, not reproducible): {}.{nmpc}{fbl}",
        parts.join("; ")
    );
}

fn saturation(s: &mut String, sat: &[Saturation]) {
    if sat.is_empty() {
        return;
    }
    let parts: Vec<String> = sat
        .iter()
        .map(|x| {
            format!(
                "{} up to {} of the ticks ({})",
                label(&x.controller),
                pct(x.worst_frac),
                crate::count(x.flights, "flight")
            )
        })
        .collect();
    let _ = writeln!(
        s,
        "- Under the angle disturbance a torque sits at its limit for: {}. \
         Share above 5 % is chattering against the limits that RMSE alone does not show \
         (per-flight shares in the tracking tables).",
        parts.join("; ")
    );
}

/// Whether every flight stayed inside the envelope; a held envelope is not
/// the whole story when the scenario asked for more than the vehicle can do.
fn envelope(s: &mut String, diverged: &[Diverged], warnings: &[String]) {
    if !diverged.is_empty() {
        let lost: Vec<String> = diverged
            .iter()
            .map(|d| {
                let why = d.diagnosis.as_deref().unwrap_or("no diagnosis");
                format!("`{}` ({why})", d.flight)
            })
            .collect();
        let _ = writeln!(s, "- Diverged: {}.", lost.join(", "));
    } else if warnings.is_empty() {
        let _ = writeln!(s, "- Every flight finished inside the flight envelope.");
    } else {
        let _ = writeln!(
            s,
            "{} Every flight still finished inside the flight envelope.",
            warned(warnings)
        );
    }
}

fn warned(warnings: &[String]) -> String {
    let list: Vec<String> = warnings.iter().map(|w| format!("`{w}`")).collect();
    format!(
        "- The scenario asks for what the vehicle may not do (warnings of `quadmpc check`): {}.",
        list.join("; ")
    )
}

/// How far LMPC (hover linearisation) and NMPC are apart on the attitude
/// steps, and the coupling coefficients of the run's vehicle that explain it.
fn model_gap(s: &mut String, gap: &ModelGap) {
    let steps: Vec<String> = gap
        .steps
        .iter()
        .map(|g| format!("`{}` {} %", g.experiment, num(g.lmpc_over_nmpc_pct)))
        .collect();
    let c = gap.coupling;
    let [b1, b2, b3] = c.control_gains;
    let _ = writeln!(
        s,
        "- LMPC against NMPC on the 1 rad steps (attitude RMSE, LMPC relative to NMPC): {}. \
         LMPC predicts with the hover linearisation; what it leaves out are the coupling terms \
         a1·θ̇ψ̇, a3·φ̇ψ̇, a5·φ̇θ̇ with a1 = {}, a3 = {}, a5 = {} for this vehicle (and the rotor term, Ir = {} kg·m²), \
         beside control gains 1/I of {}, {}, {} 1/(kg·m²).",
        steps.join(", "),
        num(c.a1),
        num(c.a3),
        num(c.a5),
        num(c.rotor_inertia_kg_m2),
        num(b1),
        num(b2),
        num(b3),
    );
}
