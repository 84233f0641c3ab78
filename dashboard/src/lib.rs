//! The quadmpc dashboard, in two parts: one with no UI, and an egui view on
//! top of it that only draws.
//!
//! No UI:
//! - [`model`]: what to show: a run's metrics.json and telemetry CSVs (or a
//!   live stream of rows), its pages, the quantities derived from them.
//! - [`render`]: the 3D views as geometry and a framing camera, and a wgpu
//!   renderer that draws them into textures.
//!
//! On top:
//! - [`view`]: the pages in egui: title, 3D views, egui_plot time plots and
//!   bar charts, egui_extras tables.
//!
//! Hosts that put the two together:
//! - [`offscreen`]: a headless wgpu device, pages to PNG, [`render_report`]
//!   (a run) and [`render_sweep`] (a sweep).
//! - `web` (wasm32 only): the browser app on a WebGL2 canvas, fed by `quadmpc serve`.

pub mod model;
#[cfg(not(target_arch = "wasm32"))]
pub mod offscreen;
pub mod render;
pub mod view;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use model::{DashboardModel, FlightKind, LoadError, Page, SweepModel};
#[cfg(not(target_arch = "wasm32"))]
pub use offscreen::{
    OffscreenRenderer, PageSize, RenderedPage, ReportError, RgbaImage, render_report, render_sweep,
};
