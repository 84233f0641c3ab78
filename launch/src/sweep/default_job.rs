//! The default job's robustness sweeps (report.md, 'Robustness sweeps'),
//! each in this process on every CPU, after the thesis's flights:
//! - `sweep-noise`: the thesis's circle under its angle disturbance
//!   (σ = 0.02 rad) over many noise seeds, where the thesis matrix flies
//!   one — whether "LMPC and FBL+LMPC degrade more than NMPC" is significant;
//! - `sweep-wind`: `scenarios/circle-sweep.toml`, the circle in random wind
//!   with random mass and inertia errors.

use super::{Options, Plan, Telemetry, execute};
use crate::scenario_file::{CIRCLE_SWEEP_TOML, THESIS_TOML};
use anyhow::{Context, Result};
use shared_types::scenario::Scenario;
use std::path::Path;

/// The sweeps, by directory in the run directory, in report order.
pub const SWEEPS: [(&str, &str); 2] = [
    ("sweep-noise", "Angle noise on the thesis's circle"),
    ("sweep-wind", "Wind and model mismatch on the circle"),
];

/// Noise seeds of the angle-noise sweep.
const NOISE_SAMPLES: i64 = 50;

pub fn run(dir: &Path) -> Result<()> {
    for ((sub, title), src) in SWEEPS
        .iter()
        .zip([noise_scenario()?, CIRCLE_SWEEP_TOML.to_string()])
    {
        crate::say!("robustness sweep: {title}");
        let scenario = Scenario::parse(&src).map_err(|e| anyhow::anyhow!("{sub}: {e}"))?;
        let plan = Plan::new(scenario, src);
        let options = Options {
            out: &dir.join(sub),
            jobs: None,
            graph: false,
            telemetry: Telemetry::Extremes,
        };
        execute(&plan, &options)?;
    }
    Ok(())
}

/// thesis.toml cut to its tracking experiment's circle at σ = 0.02 rad,
/// with a `[sweep]` of fresh noise seeds and nothing else drawn.
fn noise_scenario() -> Result<String> {
    let mut doc: toml_edit::DocumentMut = THESIS_TOML.parse().context("thesis.toml is TOML")?;
    doc["name"] = toml_edit::value("thesis-angle-noise");
    doc["description"] = toml_edit::value(
        "The thesis's circle under its angle disturbance (0.02 rad), over many noise seeds",
    );
    let experiments = doc["experiments"]
        .as_array_of_tables_mut()
        .context("thesis.toml has [[experiments]]")?;
    experiments.retain(|e| e.get("name").and_then(|n| n.as_str()) == Some("tracking"));
    let tracking = experiments
        .get_mut(0)
        .context("thesis.toml has a tracking experiment")?;
    tracking["trajectories"] = toml_edit::value(toml_edit::Array::from_iter(["circle"]));
    tracking["disturbance_sigma_rad"] = toml_edit::value(toml_edit::Array::from_iter([0.02]));
    let mut sweep = toml_edit::Table::new();
    sweep["samples"] = toml_edit::value(NOISE_SAMPLES);
    sweep["noise_seed"] = toml_edit::value("per-sample");
    doc["sweep"] = toml_edit::Item::Table(sweep);
    Ok(format!(
        "# Made by the default job from thesis.toml: its circle at σ = 0.02 rad, one noise seed per sample.\n{doc}"
    ))
}
