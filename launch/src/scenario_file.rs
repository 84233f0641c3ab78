//! Loading scenarios: from a file, or the embedded thesis matrix.

use anyhow::{Context, Result};
use shared_types::scenario::{MAX_SCENARIO_BYTES, Scenario, ScenarioWarning, too_large};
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
    let (scenario, src, warnings) = load_with_warnings(path)?;
    let origin = path.map_or("embedded thesis.toml".into(), |p| p.display().to_string());
    for w in &warnings {
        eprintln!("warning: {origin}: {w}");
    }
    Ok((scenario, src))
}

/// [`load`] without printing: the scenario, its text and its warnings.
pub fn load_with_warnings(path: Option<&Path>) -> Result<(Scenario, String, Vec<ScenarioWarning>)> {
    let (src, origin) = match path {
        Some(p) => (read_capped(p)?, p.display().to_string()),
        None => (THESIS_TOML.to_string(), "embedded thesis.toml".to_string()),
    };
    let scenario = Scenario::parse(&src).map_err(|e| anyhow::anyhow!("{origin}: {e}"))?;
    let warnings = scenario.warnings(&src);
    Ok((scenario, src, warnings))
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

/// `quadmpc check`: validate and summarise (warnings on stderr).
pub fn check(path: &Path) -> Result<()> {
    use std::io::Write;
    let (scenario, _) = load(Some(path))?;
    let flights = scenario.flights();
    // Written, not printed: `quadmpc check f | head` must not panic on a closed pipe.
    let mut out = std::io::stdout().lock();
    writeln!(out, "{}: ok — {} flights", path.display(), flights.len())?;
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
            "  sweep: {} samples, seed {}: {}",
            sweep.samples,
            sweep.seed,
            sweep.describe().join("; ")
        )?;
    }
    Ok(())
}
