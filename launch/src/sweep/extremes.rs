//! Samples kept as run directories: the worst and best of each controller
//! and case (or every sample, `--telemetry all`), flown again in this
//! process from their draws — a sample depends only on (seed, index), so
//! it is the same flight — with the resolved scenario that `quadmpc run`
//! flies through the process graph.

use super::Plan;
use crate::sim;
use anyhow::{Context, Result};
use quadmpc_sweep::Sample;
use quadmpc_sweep::summary::sample_dir;
use shared_types::scenario::Scenario;
use shared_types::sweep::SweepSummary;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Every sample `summary.extremes` names, under `out/extremes/`.
pub fn write(out: &Path, plan: &Plan, summary: &SweepSummary) -> Result<()> {
    let samples: BTreeSet<u32> = summary.extremes.iter().map(|e| e.sample).collect();
    for i in samples {
        let sample = Sample::new(&plan.scenario, &plan.settings, plan.seed, i)?;
        write_sample(out, "extremes", &sample, plan)?;
    }
    Ok(())
}

/// Sample `sample` as a run directory `out/<kind>/sample-NNNNNN/`.
pub fn write_sample(out: &Path, kind: &str, sample: &Sample, plan: &Plan) -> Result<PathBuf> {
    let dir = out.join(sample_dir(kind, sample.index));
    let src = resolved(&sample.scenario, sample.index, plan)?;
    sim::fly_into(
        &sample.scenario.flights(),
        &sample.scenario.name,
        &src,
        Some(&dir),
        None,
        false,
    )?;
    Ok(dir)
}

/// The scenario of one sample as TOML, with where it came from.
pub fn resolved(scenario: &Scenario, index: u32, plan: &Plan) -> Result<String> {
    let body = toml::to_string(scenario)
        .with_context(|| format!("cannot write the scenario of sample {index}"))?;
    Ok(format!(
        "# Sample {index} of the sweep of '{}' (seed {}): the scenario with the\n# sample's draws applied. Fly it again: `quadmpc run <this file>`.\n\n{body}",
        plan.scenario.name, plan.seed
    ))
}
