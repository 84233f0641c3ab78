//! Loading scenarios: from a file, or the embedded thesis matrix.

use anyhow::{Context, Result};
use shared_types::scenario::{
    FlightPlan, MAX_SCENARIO_BYTES, Scenario, ScenarioWarning, too_large,
};
use std::io::Read;
use std::path::Path;

/// The default job: the whole thesis experiment matrix, the same file as
/// `scenarios/thesis.toml`.
pub const THESIS_TOML: &str = include_str!("../../scenarios/thesis.toml");

/// The default job's robustness sweep, the same file as
/// `scenarios/circle-sweep.toml`.
pub const CIRCLE_SWEEP_TOML: &str = include_str!("../../scenarios/circle-sweep.toml");

/// Reads and validates a scenario; `None` gives the embedded default.
/// Returns the scenario and its source text (recorded in the run directory).
/// Its warnings go to stderr, one line each.
pub fn load(path: Option<&Path>) -> Result<(Scenario, String)> {
    load_with(path, &[])
}

/// As [`load`], with the command line's `--set key=value` overrides applied
/// before validation; the text returned is the edited one, so a run
/// directory's scenario.toml flies the same again.
pub fn load_with(path: Option<&Path>, overrides: &[String]) -> Result<(Scenario, String)> {
    let (scenario, src, warnings) = load_with_warnings(path, overrides)?;
    for w in &warnings {
        eprintln!("warning: {}: {w}", origin(path, overrides));
    }
    Ok((scenario, src))
}

/// [`load_with`] without printing: the scenario, its text and its warnings.
pub fn load_with_warnings(
    path: Option<&Path>,
    overrides: &[String],
) -> Result<(Scenario, String, Vec<ScenarioWarning>)> {
    let src = match path {
        Some(p) => read_capped(p)?,
        None => THESIS_TOML.to_string(),
    };
    let src = crate::overrides::apply(&src, overrides).with_context(|| origin(path, &[]))?;
    let scenario =
        Scenario::parse(&src).map_err(|e| anyhow::anyhow!("{}: {e}", origin(path, overrides)))?;
    let warnings = scenario.warnings(&src);
    Ok((scenario, src, warnings))
}

/// Where a scenario's text came from, for its messages (whose lines are of
/// the edited text when there are overrides).
fn origin(path: Option<&Path>, overrides: &[String]) -> String {
    let file = path.map_or("embedded thesis.toml".into(), |p| p.display().to_string());
    if overrides.is_empty() {
        file
    } else {
        format!("{file} with --set")
    }
}

/// The flights of `scenario` whose name contains `only` (all without it);
/// none matching is an error. Each keeps its `index` in the scenario.
pub fn select(scenario: &Scenario, only: Option<&str>) -> Result<Vec<FlightPlan>> {
    let flights: Vec<_> = scenario
        .flights()
        .into_iter()
        .filter(|f| only.is_none_or(|o| f.name.contains(o)))
        .collect();
    if flights.is_empty() {
        anyhow::bail!(
            "no flight of '{}' matches --only '{}'",
            scenario.name,
            only.unwrap_or("")
        );
    }
    Ok(flights)
}

/// Refuses an output directory that holds files (`what`: "run directory").
pub fn refuse_non_empty(dir: &Path, what: &str) -> Result<()> {
    if dir.read_dir().is_ok_and(|mut d| d.next().is_some()) {
        anyhow::bail!(
            "{what} {} is not empty: choose another --out",
            dir.display()
        );
    }
    Ok(())
}

/// The file's text, refused without reading on when it is larger than any
/// scenario can be (it may be a 50 MB log or `/dev/zero`).
fn read_capped(p: &Path) -> Result<String> {
    let cannot = || format!("cannot read scenario {}", p.display());
    let file = std::fs::File::open(p).with_context(cannot)?;
    let mut bytes = Vec::new();
    file.take(MAX_SCENARIO_BYTES as u64 + 1)
        .read_to_end(&mut bytes)
        .with_context(cannot)?;
    if bytes.len() > MAX_SCENARIO_BYTES {
        let len = std::fs::metadata(p)
            .ok()
            .filter(|m| m.is_file())
            .map(|m| m.len());
        anyhow::bail!("{}: {}", p.display(), too_large(len));
    }
    String::from_utf8(bytes).map_err(|e| {
        anyhow::anyhow!(
            "{}: (file): not UTF-8 text (invalid byte at offset {})",
            p.display(),
            e.utf8_error().valid_up_to()
        )
    })
}

/// `quadmpc check`: validate and summarise (warnings on stderr), with the
/// `--set` overrides applied.
pub fn check(path: &Path, overrides: &[String]) -> Result<()> {
    let (scenario, _) = load_with(Some(path), overrides)?;
    // Written, not printed: `quadmpc check f | head` must not panic, and
    // the pipe closed early is what the reader wanted, not an error.
    match summarise(&mut std::io::stdout().lock(), path, &scenario) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}

/// `check`'s listing: the count, one line per flight, the sweep.
fn summarise(
    out: &mut impl std::io::Write,
    path: &Path,
    scenario: &Scenario,
) -> std::io::Result<()> {
    let flights = scenario.flights();
    let n = crate::count(flights.len(), "flight");
    writeln!(out, "{}: ok — {n}", path.display())?;
    for f in &flights {
        writeln!(
            out,
            "  {:>3}  {}  ({:.1} s, ts {} s)",
            f.index,
            f.name,
            f.duration_s,
            f.ts_s()
        )?;
    }
    if let Some(sweep) = &scenario.sweep {
        writeln!(
            out,
            "  sweep: {}, seed {}: {}",
            crate::count(sweep.samples as usize, "sample"),
            sweep.seed,
            sweep.describe().join("; ")
        )?;
    }
    Ok(())
}
