//! The quadmpc dashboard: one model ([`DashboardModel`], from a run directory
//! or a live stream of telemetry rows) and one view ([`view::ui`]), drawn
//! off-screen to PNG here and in the browser by the WebAssembly build.
//!
//! - [`model`]: what to show (metrics.json + telemetry CSVs, SPEC §7), pages.
//! - [`scene`]: the 3D trajectory view as geometry + a framing camera.
//! - [`gpu`]: draws a scene with wgpu into a texture egui shows.
//! - [`view`]: the pages: title, 3D views, egui_plot time plots, egui_extras tables.
//! - `offscreen`: a headless wgpu device, pages to PNG, [`render_report`].
//! - `web` (wasm32 only): the browser app on a WebGL2 canvas, fed by `quadmpc serve`.

pub mod gpu;
pub mod model;
#[cfg(not(target_arch = "wasm32"))]
pub mod offscreen;
pub mod scene;
pub mod view;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use model::{DashboardModel, FlightKind, LoadError, Page};
#[cfg(not(target_arch = "wasm32"))]
pub use offscreen::{
    OffscreenRenderer, PageSize, RenderedPage, ReportError, RgbaImage, render_report,
};
