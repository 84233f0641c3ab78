//! `quadmpc report DIR`: re-makes what is made from a finished run directory —
//! the dashboard images `DIR/report/*.png` (rendered off-screen on any wgpu
//! adapter, no display) and `DIR/report.md`; of a sweep directory, its
//! report.md and `report/sweep.png`.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

pub fn main(dir: &Path) -> Result<()> {
    if crate::sweep::is_sweep(dir) {
        return crate::sweep::report(dir);
    }
    // report.md first: it needs no GPU, so a renderer that fails cannot cost it.
    let md = crate::report_md::write(dir)?;
    crate::say!("wrote {}", md.display());
    images(dir)?;
    Ok(())
}

/// Renders the dashboard pages of the run in `dir` (an overview per
/// trajectory or test, a comparison per experiment family) to `dir/report/`.
/// `WGPU_BACKEND` picks the adapter; without it, GL (Mesa llvmpipe here).
pub fn images(dir: &Path) -> Result<Vec<PathBuf>> {
    let pages = quadmpc_dashboard::render_report(dir)
        .with_context(|| format!("cannot render the dashboard of {}", dir.display()))?;
    for p in &pages {
        crate::say!("wrote {} ({:.1} s)", p.path.display(), p.seconds);
    }
    Ok(pages.into_iter().map(|p| p.path).collect())
}
