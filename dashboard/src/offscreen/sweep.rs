//! The sweep page to `DIR/report/sweep.png`, for `quadmpc sweep`.

use super::{OffscreenRenderer, PageSize, RenderedPage, ReportError, report_dir};
use crate::model::SweepModel;
use crate::view;
use std::path::Path;
use std::time::Instant;

/// Renders the page of the sweep in `dir` (its summary.json and rows.csv)
/// to `dir/report/sweep.png`, as tall as its cases need.
pub fn render_sweep(dir: &Path) -> Result<RenderedPage, ReportError> {
    let start = Instant::now();
    let model = SweepModel::load(dir)?;
    let mut renderer = OffscreenRenderer::new(OffscreenRenderer::backends_from_env())?;
    let size = PageSize::REPORT.fit_height(view::sweep_page_height(&model));
    let image = renderer.render_ui(size, |ui, state| view::sweep_ui(ui, &model, state))?;
    let path = report_dir(dir)?.join("sweep.png");
    image.save_png(&path)?;
    Ok(RenderedPage {
        path,
        seconds: start.elapsed().as_secs_f64(),
    })
}
