//! The dashboard in the browser (`scripts/build-web.sh` builds it): eframe on
//! wgpu's WebGL2 backend shows the same [`crate::view::ui`] and 3D scenes
//! ([`crate::render::SceneRenderer`]) as the off-screen report. What the browser adds is only
//! host chrome around that view: a run, sweep and page picker, pan/zoom/rotate of the
//! 3D views, a time slider (or a click in a time plot) that puts a cursor on the time plots (their axes keep
//! the whole flight; each series' value at the cursor is printed under the
//! plot's title) and cuts the 3D paths at its time, follow-live mode on `/ws/live`,
//! a button that asks a live run to swap its MPC, download buttons of
//! the shown flights' telemetry CSV, another run drawn over the time plots,
//! and check boxes that pick the time plots drawn. Data comes from
//! `quadmpc serve` through the types of `shared_types::api`.
//!
//! The page's `#status` element tells tests what the app did: `data-state` is
//! `loading`, `drawn` (a frame showed the page with every 3D view rendered,
//! or a sweep's page) or `error`; `data-run` and `data-sweep` name what is shown; `data-live-rows` counts live ticks received; `data-follow`
//! is `true` while the view follows a live run to its newest tick;
//! `data-time` is the time of the last tick the page shows; `data-cursor` is
//! the cursor's time (empty without one) and `data-readout` a JSON list of
//! what the time plots read at it ([`crate::view::Readout`]); `data-csv` lists
//! (space-separated) the telemetry CSV URLs the page offers for download;
//! `data-overlay` is the run drawn over the time plots and `data-overlaid`
//! its flights drawn (space-separated); `data-hidden` the titles of the
//! time plots not drawn (`;`-separated).
//!
//! - `app`: loading runs and sweeps, following a live run, the cursor at the slider's time.
//! - `controls`: the host controls above the view.
//! - `orbit`: rotating, panning and zooming the 3D views, and rendering them.
//! - `net`: fetches, the `/ws/live` socket, the page's query.
//! - `status`: the `#status` element.

mod app;
mod controls;
mod net;
mod orbit;
mod status;

use crate::model::DashboardModel;
use crate::model::SweepModel;
use crate::model::sweep::SweepListing;
use crate::render::{Camera, SceneRenderer};
use crate::view::{self, ViewState};
use app::page_end_s;
use net::LiveSocket;
use orbit::Orbit;
use shared_types::api::{LiveMessage, RunSummary};
use status::set_status;
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

/// Starts the dashboard on the canvas with id `canvas_id`. The page's query
/// picks what to show first: `?run=ID` (with `&t=SECONDS`: the cursor at that time),
/// `?sweep=ID`, `?live`, or nothing (the live run if there is one, else the
/// last run by id, else the last sweep); `&overlay=ID` draws run ID over the time plots,
/// `&hide=TITLE;TITLE` leaves out the time plots of those titles.
#[wasm_bindgen]
pub async fn start(canvas_id: String) -> Result<(), JsValue> {
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or("no document")?;
    let canvas = document
        .get_element_by_id(&canvas_id)
        .ok_or_else(|| format!("no element #{canvas_id}"))?
        .dyn_into::<web_sys::HtmlCanvasElement>()?;
    let options = eframe::WebOptions {
        wgpu_options: webgl2(),
        ..Default::default()
    };
    let result = eframe::WebRunner::new()
        .start(
            canvas,
            options,
            Box::new(|cc| Ok(Box::new(App::new(cc)?) as Box<dyn eframe::App>)),
        )
        .await;
    if let Err(e) = &result {
        set_status("error", &format!("cannot start the dashboard: {e:?}"), &[]);
    }
    result
}

/// WebGL2 only: WebGPU in headless Chromium draws nothing to a canvas.
fn webgl2() -> egui_wgpu::WgpuConfiguration {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.instance_descriptor.backends = wgpu::Backends::GL;
    setup.device_descriptor = std::sync::Arc::new(|adapter| wgpu::DeviceDescriptor {
        label: Some("quadmpc dashboard"),
        required_limits: wgpu::Limits::downlevel_webgl2_defaults()
            .using_resolution(adapter.limits()),
        ..Default::default()
    });
    egui_wgpu::WgpuConfiguration {
        wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
        ..Default::default()
    }
}

/// What arrives from fetches and the WebSocket between frames.
enum Incoming {
    Runs(Result<Vec<RunSummary>, String>),
    Run {
        id: String,
        result: Result<DashboardModel, String>,
    },
    Overlay {
        id: String,
        result: Result<DashboardModel, String>,
    },
    Sweeps(Vec<SweepListing>),
    Sweep {
        id: String,
        result: Result<SweepModel, String>,
    },
    Live(LiveMessage),
    LiveClosed,
    Swap(String),
}

#[derive(Clone, Default)]
struct Inbox {
    queue: Rc<RefCell<Vec<Incoming>>>,
    ctx: egui::Context,
}

impl Inbox {
    fn push(&self, item: Incoming) {
        self.queue.borrow_mut().push(item);
        self.ctx.request_repaint();
    }
}

#[derive(Clone, PartialEq)]
enum Source {
    Run(String),
    Sweep(String),
    Live,
}

struct App {
    inbox: Inbox,
    render: egui_wgpu::RenderState,
    scenes: SceneRenderer,
    runs: Vec<RunSummary>,
    sweeps: Vec<SweepListing>,
    source: Option<Source>,
    /// The sweep shown, when `source` is one (then `model` is `None`).
    sweep: Option<SweepModel>,
    /// The run or live run as loaded / received.
    model: Option<DashboardModel>,
    /// Counts replacements of `model`.
    generation: u64,
    /// The run picked to draw over the time plots (`state.overlay` once loaded).
    overlay_run: Option<String>,
    /// The generation of `model` whose 3D views `state` holds.
    scenes_for: u64,
    page: usize,
    /// Time the slider shows, s; `None` = the whole run.
    time_s: Option<f64>,
    follow_live: bool,
    live: Option<LiveSocket>,
    live_run: Option<String>,
    live_rows: u64,
    live_dropped: u64,
    swap_to: String,
    swap_reply: String,
    message: String,
    /// The last load or stream failed (the status element says `error`).
    failed: bool,
    state: ViewState,
    orbits: HashMap<String, Orbit>,
    /// Per 3D view: the view's own camera and the one drawn with the orbit applied.
    cameras: HashMap<String, (Camera, Camera)>,
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.receive();
        if self.source == Some(Source::Live) && self.follow_live {
            self.time_s = None;
        }
        let pages = self.model.as_ref().map(|m| m.pages()).unwrap_or_default();
        self.page = self.page.min(pages.len().saturating_sub(1));
        let end_s = match (&self.model, pages.get(self.page)) {
            (Some(model), Some(page)) => page_end_s(model, page),
            _ => 0.0,
        };
        egui::Panel::top("controls").show(ui, |ui| self.controls(ui, &pages, end_s));
        self.update_view();
        egui::CentralPanel::no_frame().show(ui, |ui| {
            match (&self.sweep, &self.model, pages.get(self.page)) {
                // A sweep's cases stack taller than a screen.
                (Some(sweep), _, _) => {
                    egui::ScrollArea::vertical()
                        .show(ui, |ui| view::sweep_ui(ui, sweep, &self.state));
                }
                (None, Some(model), Some(page)) => view::ui(ui, model, page, &mut self.state),
                _ => {
                    ui.centered_and_justified(|ui| ui.label(&self.message));
                }
            }
        });
        // A click in a time plot moves the cursor (and the slider) there.
        if let Some(t) = self.state.clicked_s.take() {
            self.time_s = (t < end_s).then_some(t.max(0.0));
            self.follow_live = false;
            ui.ctx().request_repaint();
        }
        self.orbit_input(ui);
        let had_pending = self.state.scenes.values().any(|s| s.texture.is_none());
        self.render_scenes();
        if had_pending {
            // Lay the page out again with the new textures, rather than
            // showing empty 3D views for a frame (a live run changes them often).
            ui.ctx().request_discard("3D views were rendered");
            ui.ctx().request_repaint();
        }
        self.report_status(!had_pending);
    }
}
