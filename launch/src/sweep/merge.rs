//! `quadmpc sweep merge DIR… --out DIR`: the shards of one sweep joined,
//! refused when they are not of the same sweep or when a sample is missing
//! or flown twice, and the statistics recomputed from the merged rows.

use super::{Plan, extremes, files, report_md};
use anyhow::{Context, Result, bail};
use quadmpc_sweep::summarize;
use shared_types::scenario::Scenario;
use shared_types::sweep::{SweepRow, SweepSummary};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

struct Part {
    dir: PathBuf,
    summary: SweepSummary,
    scenario: String,
    rows: Vec<SweepRow>,
}

pub fn main(dirs: &[PathBuf], out: &Path) -> Result<()> {
    let parts = dirs.iter().map(|d| read(d)).collect::<Result<Vec<_>>>()?;
    let first = parts
        .first()
        .context("sweep merge: name at least one sweep directory")?;
    check_same_sweep(&parts)?;
    let rows = join(&parts)?;
    let scenario = Scenario::parse(&first.scenario)
        .map_err(|e| anyhow::anyhow!("{}/scenario.toml: {e}", first.dir.display()))?;
    let mut plan = Plan::new(scenario, first.scenario.clone());
    (plan.seed, plan.samples) = (first.summary.seed, first.summary.samples);
    files::create_dir(out)?;
    std::fs::write(out.join("scenario.toml"), &plan.src)?;
    files::write_rows(out, &rows)?;
    let wall_s = parts.iter().map(|p| p.summary.wall_s).sum();
    let summary = summarize(&rows, plan.context(&first.summary.mode, true, wall_s));
    files::write_summary(out, &summary)?;
    crate::say!(
        "merged {}: {}, {} into {}",
        crate::count(parts.len(), "shard"),
        crate::count(summary.samples_flown as usize, "sample"),
        crate::count(rows.len(), "row"),
        out.display()
    );
    extremes::write(out, &plan, &summary)?;
    report_md::write(out, &summary)?;
    super::render_page(out);
    Ok(())
}

fn read(dir: &Path) -> Result<Part> {
    let scenario_file = dir.join("scenario.toml");
    Ok(Part {
        summary: files::read_summary(dir)?,
        scenario: std::fs::read_to_string(&scenario_file)
            .with_context(|| format!("cannot read {}", scenario_file.display()))?,
        rows: files::read_rows(dir)?,
        dir: dir.to_path_buf(),
    })
}

/// The same scenario text, seed, sample count and mode in every part.
fn check_same_sweep(parts: &[Part]) -> Result<()> {
    let first = &parts[0];
    for p in &parts[1..] {
        let differs = |what: &str| {
            anyhow::anyhow!(
                "{} and {} are not shards of one sweep: their {what} differ",
                first.dir.display(),
                p.dir.display()
            )
        };
        if p.scenario != first.scenario {
            return Err(differs("scenario.toml files"));
        }
        let (a, b) = (&first.summary, &p.summary);
        if (a.seed, a.samples) != (b.seed, b.samples) {
            return Err(differs("seeds or sample counts"));
        }
        if a.mode != b.mode {
            return Err(differs("modes (in-process, graph)"));
        }
    }
    Ok(())
}

/// Every row once, in sample order; every sample 0..samples with every
/// flight.
fn join(parts: &[Part]) -> Result<Vec<SweepRow>> {
    let mut seen: BTreeMap<(u32, &str, &str), &Path> = BTreeMap::new();
    for p in parts {
        for r in &p.rows {
            if let Some(other) = seen.insert((r.sample, &r.case, &r.controller), &p.dir) {
                bail!(
                    "sample {} ({} with {}) is in both {} and {}: a shard was given twice, or two shards overlap",
                    r.sample,
                    r.case,
                    r.controller,
                    other.display(),
                    p.dir.display()
                );
            }
        }
    }
    let flights: BTreeSet<(&str, &str)> = seen.keys().map(|k| (k.1, k.2)).collect();
    let samples = parts[0].summary.samples;
    let missing: Vec<u32> = (0..samples)
        .filter(|&i| flights.iter().any(|f| !seen.contains_key(&(i, f.0, f.1))))
        .collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(10).map(u32::to_string).collect();
        bail!(
            "{} of {samples} samples are missing or incomplete (e.g. {}{}): merge every shard, and re-fly an interrupted one",
            missing.len(),
            shown.join(", "),
            if missing.len() > 10 { ", …" } else { "" }
        );
    }
    let mut rows: Vec<SweepRow> = parts.iter().flat_map(|p| p.rows.iter().cloned()).collect();
    rows.sort_by_key(|r| r.sample);
    Ok(rows)
}
