//! Loading scenarios: from a file, or the embedded thesis matrix.

use anyhow::{Context, Result};
use shared_types::scenario::Scenario;
use std::path::Path;

/// The default job: the whole thesis experiment matrix (SPEC §6), the same
/// file as `scenarios/thesis.toml`.
pub const THESIS_TOML: &str = include_str!("../../scenarios/thesis.toml");

/// Reads and validates a scenario; `None` gives the embedded default.
/// Returns the scenario and its source text (recorded in the run directory).
pub fn load(path: Option<&Path>) -> Result<(Scenario, String)> {
    let (src, origin) = match path {
        Some(p) => (
            std::fs::read_to_string(p)
                .with_context(|| format!("cannot read scenario {}", p.display()))?,
            p.display().to_string(),
        ),
        None => (THESIS_TOML.to_string(), "embedded thesis.toml".to_string()),
    };
    let scenario = Scenario::parse(&src).map_err(|e| anyhow::anyhow!("{origin}: {e}"))?;
    Ok((scenario, src))
}

/// `quadmpc check`: validate and summarise.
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
            f.index, f.name, f.duration_s, f.mpc.ts_s
        )?;
    }
    Ok(())
}
