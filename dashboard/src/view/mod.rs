//! The dashboard view, written once: egui widgets that draw the model and
//! nothing else. The off-screen report and the browser both call [`ui`] with a
//! [`DashboardModel`] and a [`Page`]. The 3D views are requested through
//! [`ViewState`]; the host renders them with
//! [`crate::render::SceneRenderer`] and hands back texture ids.
//!
//! - `overview`: one experiment/subject/variant, all controllers together.
//! - `comparison`: every flight of an experiment family side by side.
//! - `sweep`: a sweep's distributions, failures and paired comparisons ([`sweep_ui`]).
//! - `title`, `scene_view`, `plots`, `bars`, `tables`: the pieces pages are made of.

mod bars;
mod comparison;
mod overview;
mod plot_rules;
mod plots;
mod scene_view;
mod sweep;
mod tables;
mod timeline;
mod title;

use crate::model::{DashboardModel, Flight, FlightKind, Page, SweepModel};
use crate::render::Scene;
use egui::{Color32, Ui, Vec2, vec2};
use quadmpc_metrics::format;
use shared_types::ControllerKind;
use shared_types::graph;
use shared_types::outputs::Xyz;
use std::collections::{BTreeMap, BTreeSet};
use tables::table_height;

/// Services in the order of the graph table.
fn services() -> impl Iterator<Item = &'static str> {
    graph::LOOP.iter().map(|n| n.service.name())
}

/// A 3D view the page asked for, and its texture once the host has drawn it.
pub struct SceneSlot {
    pub scene: Scene,
    pub size_px: [u32; 2],
    pub pixels_per_point: f32,
    /// Set by the host after rendering `scene` at `size_px`.
    pub texture: Option<egui::TextureId>,
    /// Where the last frame showed it (the browser turns drags on it into camera moves).
    pub rect: egui::Rect,
    revision: u64,
}

/// What the view keeps between frames.
#[derive(Default)]
pub struct ViewState {
    pub scenes: BTreeMap<String, SceneSlot>,
    /// Textures of replaced scenes; the host frees them.
    pub stale_textures: Vec<egui::TextureId>,
    /// Pan/zoom in plots (browser); off for the static report.
    pub interactive: bool,
    /// A time the page is looked at, s (browser): the time plots keep the
    /// whole flight on their axes and mark this time with a cursor and each
    /// series' value there; the 3D views show the paths flown until then.
    pub cursor_s: Option<f64>,
    /// What the time plots read off at the cursor in the last frame.
    pub readouts: Vec<Readout>,
    /// The time clicked in a time plot in the last frame, s (browser: the
    /// host moves the cursor there).
    pub clicked_s: Option<f64>,
    /// Another run over the time plots (browser).
    pub overlay: Option<Overlay>,
    /// Names of the overlay's flights the last frame drew.
    pub overlaid: Vec<String>,
    /// Titles of the time plots not to draw (browser; see [`plot_titles`]).
    pub hidden_plots: BTreeSet<String>,
}

/// Titles of an overview page's time plots for flights of `kind`.
pub fn plot_titles(kind: FlightKind) -> Vec<String> {
    plots::plot_titles(kind)
}

/// Another run drawn over a page's time plots: its flights of the same
/// names as the page's, dotted and lighter.
pub struct Overlay {
    /// What the plots' key calls it ("run r2").
    pub name: String,
    pub model: DashboardModel,
}

impl Overlay {
    /// The overlay's flights of the same names as `flights`.
    fn flights<'o>(&'o self, flights: &[&Flight]) -> Vec<&'o Flight> {
        flights
            .iter()
            .filter_map(|f| self.model.flight(&f.name))
            .collect()
    }
}

/// One series' value at the cursor: that of the flight's last tick at or before it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Readout {
    /// The time plot's title.
    pub plot: String,
    pub flight: String,
    /// Time of the tick read, s.
    pub t_s: f64,
    pub value: f64,
}

impl ViewState {
    /// Scenes to render before the next frame can show them.
    pub fn pending_scenes(&mut self) -> impl Iterator<Item = &mut SceneSlot> {
        self.scenes.values_mut().filter(|s| s.texture.is_none())
    }
}

/// Light theme with slightly larger text: the images are read on screens and paper.
pub fn apply_style(ctx: &egui::Context) {
    ctx.set_visuals(egui::Visuals::light());
    ctx.global_style_mut(|style| {
        use egui::TextStyle::*;
        for (ts, size) in [
            (Heading, 20.0),
            (Body, 13.0),
            (Monospace, 12.5),
            (Button, 13.0),
            (Small, 11.0),
        ] {
            if let Some(f) = style.text_styles.get_mut(&ts) {
                f.size = size;
            }
        }
        style.spacing.item_spacing = ITEM_SPACING;
    });
}

/// Colour of a controller, the same on every page.
pub fn controller_color(controller: &str) -> Color32 {
    match ControllerKind::from_name(controller) {
        Some(ControllerKind::Lmpc) => Color32::from_rgb(240, 120, 0),
        Some(ControllerKind::FblLmpc) => Color32::from_rgb(148, 80, 200),
        Some(ControllerKind::Nmpc) => Color32::from_rgb(0, 160, 190),
        Some(ControllerKind::AdaptiveFblLmpc) => Color32::from_rgb(40, 150, 70),
        Some(ControllerKind::FallbackPd) => Color32::from_rgb(120, 120, 120),
        None => Color32::from_rgb(150, 110, 60),
    }
}

pub fn controller_label(controller: &str) -> String {
    ControllerKind::from_name(controller)
        .map(|k| k.label().to_string())
        .unwrap_or_else(|| controller.to_string())
}

/// Draws one page of the dashboard into `ui` (its whole available rectangle).
pub fn ui(ui: &mut Ui, model: &DashboardModel, page: &Page, state: &mut ViewState) {
    state.readouts.clear();
    state.clicked_s = None;
    state.overlaid.clear();
    page_frame(ui, |ui| match page {
        Page::Overview { group } => overview::page(ui, model, group, state),
        Page::Comparison { experiment } => comparison::page(ui, model, experiment, state),
    });
}

/// Draws the page of a sweep into `ui` (its whole available rectangle).
pub fn sweep_ui(ui: &mut Ui, model: &SweepModel, state: &ViewState) {
    page_frame(ui, |ui| sweep::page(ui, model, state.interactive));
}

/// Height (points) the sweep page needs to show all its cases.
pub fn sweep_page_height(model: &SweepModel) -> f32 {
    sweep::page_height(model)
}

/// A page on white with a margin, filling `ui`.
fn page_frame(ui: &mut Ui, contents: impl FnOnce(&mut Ui)) {
    egui::Frame::new()
        .fill(Color32::WHITE)
        .inner_margin(10.0)
        .show(ui, |ui| {
            ui.set_min_size(ui.available_size());
            contents(ui);
        });
}

/// The first of a page's flights; a page with none says so instead.
fn first_or_say<'f>(ui: &mut Ui, flights: &[&'f Flight], page: &str) -> Option<&'f Flight> {
    let first = flights.first().copied();
    if first.is_none() {
        ui.label(format!("no flights in {page}"));
    }
    first
}

const TITLE_H: f32 = 64.0;
const COMPARISON_SCENE_H: f32 = 300.0;
const CHART_H: f32 = 230.0;
const ITEM_SPACING: Vec2 = vec2(6.0, 3.0);

/// Height (points) a page needs to show all its rows; the off-screen report
/// makes tall comparison pages taller than the screen.
pub fn page_height(model: &DashboardModel, page: &Page) -> f32 {
    let margins = 2.0 * 10.0 + 20.0;
    match page {
        Page::Overview { group } => {
            let tables = overview::OVERVIEW_TABLES as f32;
            TITLE_H + 480.0 + tables * table_height(model.group(group).len()) + margins
        }
        Page::Comparison { experiment } => {
            let flights = model.experiment(experiment);
            let charts = match flights.first().map(|f| f.kind) {
                Some(FlightKind::Tracking) => COMPARISON_SCENE_H + CHART_H + 28.0,
                _ => CHART_H + 70.0,
            };
            TITLE_H + charts + 2.0 * table_height(flights.len()) + margins
        }
    }
}

/// "sigma=0.02/ff" → ", σ = 0.02 rad, path feed-forward".
fn variant_label(variant: &str) -> String {
    variant
        .split('/')
        .filter(|p| !p.is_empty())
        .map(|p| match p.split_once('=') {
            Some(("sigma", v)) => format!(", σ = {v} rad"),
            _ if p == "ff" => ", path feed-forward".to_string(),
            _ => format!(", {p}"),
        })
        .collect()
}

// ------------------------------------------------------------- formatting

// A number in a cell: the one formatter of report.md and the dashboard.
use quadmpc_metrics::format::num as sig;

fn triple(v: [f64; 3]) -> String {
    format::join_in(&v, " / ", sig)
}

fn triple_opt(v: [Option<f64>; 3]) -> String {
    format::join_or_never(&v, " / ", sig)
}

fn xyz(v: Xyz) -> String {
    triple([v.x, v.y, v.z])
}

/// "2026-12-03T14:05:09Z" → "2026-12-03 14:05 UTC"; anything else as it is.
fn display_time(rfc3339: &str) -> String {
    match (rfc3339.get(..10), rfc3339.get(11..16)) {
        (Some(d), Some(t)) if rfc3339.ends_with('Z') => format!("{d} {t} UTC"),
        _ if rfc3339.is_empty() => "(unknown)".into(),
        _ => rfc3339.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_start_time_is_shown_in_utc() {
        assert_eq!(display_time("2026-12-03T14:05:09Z"), "2026-12-03 14:05 UTC");
        assert_eq!(display_time(""), "(unknown)");
    }
}
