//! `report.md`: the thesis's tables re-made from a run's `metrics.json`, the
//! thesis's own figures beside ours, per-service timing, and a discussion
//! whose every number is computed from the data. The verdicts are
//! `quadmpc_metrics::findings` and the numbers `quadmpc_metrics::format`, so
//! the dashboard states and prints the same; this module only lays them out.

mod attitude;
mod discussion;
mod robustness;
mod thesis_gaps;
mod timing;
mod tracking;

use anyhow::{Context, Result};
use quadmpc_metrics::findings::{Coupling, Findings};
use quadmpc_metrics::format::num;
use quadmpc_model::AttitudeCoefficients;
use shared_types::ControllerKind;
use shared_types::outputs::RunMetrics;
use shared_types::scenario::Scenario;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Reads `DIR/metrics.json` and writes `DIR/report.md`.
pub fn write(dir: &Path) -> Result<PathBuf> {
    let path = dir.join("metrics.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let metrics: RunMetrics = serde_json::from_str(&text)
        .with_context(|| format!("{} is not a quadmpc metrics file", path.display()))?;
    // The run's own scenario gives the vehicles the report speaks of, and
    // what its check warned about.
    let scenario = std::fs::read_to_string(dir.join("scenario.toml"))
        .ok()
        .and_then(|src| {
            let s = Scenario::parse(&src).ok()?;
            Some((s.warnings(&src), s))
        });
    let warnings: Vec<String> = scenario
        .iter()
        .flat_map(|(w, _)| w.iter().map(ToString::to_string))
        .collect();
    let mut md = render(&metrics, scenario.as_ref().map(|(_, s)| s), &warnings);
    md.push_str(&sweeps(dir)?);
    md.push_str(&figures(dir));
    let out = dir.join("report.md");
    std::fs::write(&out, md).with_context(|| format!("cannot write {}", out.display()))?;
    Ok(out)
}

/// The dashboard's pages of the run, linked where `quadmpc report`
/// renders them (`report/<page>.png`, relative to report.md). Nothing when
/// the run's telemetry does not load: the images would not exist either.
fn figures(dir: &Path) -> String {
    let Ok(model) = quadmpc_dashboard::DashboardModel::load(dir) else {
        return String::new();
    };
    let mut md = String::from("## Figures\n\n");
    for page in model.pages() {
        let stem = page.file_stem();
        let _ = writeln!(md, "![{stem}](report/{stem}.png)\n");
    }
    md
}

/// The default job's robustness sweeps that `dir` holds, as a section.
fn sweeps(dir: &Path) -> Result<String> {
    let mut md = String::new();
    for (sub, title) in crate::sweep::default_job::SWEEPS {
        let sweep = dir.join(sub);
        if !sweep.join("summary.json").is_file() {
            continue;
        }
        if md.is_empty() {
            md.push_str("## Robustness sweeps\n\n");
        }
        let summary = crate::sweep::read_summary(&sweep)?;
        let _ = writeln!(md, "### {title} (`{sub}/`)\n");
        md.push_str(&crate::sweep::report_section(
            &summary,
            "####",
            &format!("{sub}/report/sweep.png"),
            &format!("{sub}/"),
        ));
    }
    Ok(md)
}

/// The report of `m`; the run's `scenario` gives the vehicle, whose
/// attitude coefficients let the discussion say why LMPC and NMPC agree or
/// differ, and the plant's vehicle beside it; `warnings` (of `quadmpc
/// check` on the scenario) qualify what the envelope says.
pub fn render(m: &RunMetrics, scenario: Option<&Scenario>, warnings: &[String]) -> String {
    let vehicle = scenario.map(|s| AttitudeCoefficients::new(&s.vehicle));
    let findings = Findings::new(m, vehicle.as_ref().map(coupling));
    let mut s = String::new();
    header(&mut s, m);
    attitude::section(&mut s, &m.attitude, &findings.attitude_settings);
    thesis_gaps::section(&mut s, &findings.thesis_gaps);
    tracking::section(&mut s, &m.tracking);
    timing::services_section(&mut s, &m.services);
    timing::events_section(&mut s, &m.events);
    robustness::section(&mut s, &m.robustness, &findings.robustness, scenario);
    discussion::section(&mut s, &findings, warnings);
    s
}

/// The terms LMPC's hover model leaves out, as the findings want them.
fn coupling(c: &AttitudeCoefficients) -> Coupling {
    Coupling {
        a1: c.a1,
        a3: c.a3,
        a5: c.a5,
        // a2 = Ir/Ixx and b1 = 1/Ixx.
        rotor_inertia_kg_m2: c.a2 / c.b1,
        control_gains: [c.b1, c.b2, c.b3],
    }
}

fn header(s: &mut String, m: &RunMetrics) {
    let flights = m.tracking.len() + m.attitude.len();
    let _ = writeln!(
        s,
        "# quadmpc report — scenario `{}`\n\nThe scenario flown, as it was resolved: [scenario.toml](scenario.toml).\n",
        m.scenario
    );
    let _ = writeln!(
        s,
        "Started {} · mode {} · {} · wall time {} s{}\n",
        m.started,
        m.mode,
        crate::count(flights, "flight"),
        num(m.wall_s),
        if m.complete {
            ""
        } else {
            " · **incomplete run** (interrupted or ended on an error)"
        }
    );
    let _ = writeln!(
        s,
        "Frames: world z up; angles in rad, positions in m (docs/conventions.md). \
         The thesis's figures are set beside ours where it gives them. Its tracking RMSE and IAE \
         are given in \"%\" with no stated base, so they cannot be converted to metres: compare \
         the ordering, not the values. Its effort is the signed |∫U dt|, which cancels by symmetry; \
         we report ∫|U|dt and ∫U²dt and show the signed figure beside it.\n"
    );
}

/// A controller's label, or its name as `metrics.json` has it when the
/// launcher does not know it.
fn label(name: &str) -> String {
    ControllerKind::from_name(name).map_or_else(|| name.to_string(), |k| k.label().to_string())
}

fn diverged_mark(diverged: bool) -> &'static str {
    if diverged { " **(diverged)**" } else { "" }
}

/// Ours, and the thesis's figure beside it where it gives one.
fn beside_thesis(ours: String, theirs: Option<f64>) -> String {
    match theirs {
        Some(t) => format!("{ours} \\| {}", num(t)),
        None => ours,
    }
}

/// A table's header row and the rule under it.
fn table_head(s: &mut String, columns: &[&str]) {
    let _ = writeln!(s, "| {} |", columns.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(columns.len()));
}

fn table_row(s: &mut String, cells: &[String]) {
    let _ = writeln!(s, "| {} |", cells.join(" | "));
}

#[cfg(test)]
mod tests;
