//! The dashboard in the browser (`scripts/build-web.sh` builds it): eframe on
//! wgpu's WebGL2 backend shows the same [`view::ui`] and 3D scenes
//! ([`SceneRenderer`]) as the off-screen report. What the browser adds is only
//! host chrome around that view: a run and page picker, pan/zoom/rotate of the
//! 3D views, a time slider that scrubs a run, follow-live mode on `/ws/live`,
//! and a button that asks a live run to swap its MPC. Data comes from
//! `quadmpc serve` (SPEC §7) through the types of `shared_types::api`.
//!
//! The page's `#status` element tells tests what the app did: `data-state` is
//! `loading`, `drawn` (a frame showed the page with every 3D view rendered)
//! or `error`; `data-live-rows` counts live ticks received; `data-follow`
//! is `true` while the view follows a live run to its newest tick;
//! `data-time` is the time of the last tick the page shows.

use crate::gpu::SceneRenderer;
use crate::model::{DashboardModel, Page};
use crate::scene::{Camera, P3, Scene};
use crate::view::{self, ViewState};
use shared_types::api::{self, LiveMessage, RunSummary, SwapBody};
use shared_types::outputs::RunMetrics;
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::{JsFuture, spawn_local};

/// Starts the dashboard on the canvas with id `canvas_id`. The page's query
/// picks what to show first: `?run=ID` (with `&t=SECONDS`: cut at that time),
/// `?live`, or nothing (the live run if there is one, else the last run by id).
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

/// WebGL2 only: WebGPU in headless Chromium draws nothing to a canvas (PLATFORM.md).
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
    Live,
}

/// Camera changes the user made to one 3D view, applied on top of the
/// view's own framing camera.
#[derive(Clone, Copy, PartialEq)]
struct Orbit {
    /// Azimuth and elevation in degrees once the user rotated the view.
    angles: Option<(f32, f32)>,
    zoom: f32,
    /// Shift in normalised device coordinates.
    pan: [f32; 2],
}

impl Default for Orbit {
    fn default() -> Self {
        Self {
            angles: None,
            zoom: 1.0,
            pan: [0.0; 2],
        }
    }
}

/// Margin of a re-framed (rotated) view, as the report frames its scenes.
const FRAME_MARGIN: f32 = 1.04;

impl Orbit {
    fn camera(&self, base: &Camera, scene: &Scene, aspect: f32) -> Camera {
        let mut camera = match self.angles {
            Some((azimuth, elevation)) => Camera::framing(
                &scene_points(scene),
                azimuth,
                elevation,
                aspect,
                FRAME_MARGIN,
            ),
            None => *base,
        };
        let m = &mut camera.matrix;
        for row in m.iter_mut().take(2) {
            for v in row.iter_mut() {
                *v *= self.zoom;
            }
        }
        m[0][3] += self.pan[0];
        m[1][3] += self.pan[1];
        camera
    }
}

/// Azimuth and elevation (degrees) a camera looks from: its depth row points
/// away from the eye.
fn camera_angles(camera: &Camera) -> (f32, f32) {
    let [fx, fy, fz, _] = camera.matrix[2];
    let n = (fx * fx + fy * fy + fz * fz).sqrt().max(f32::MIN_POSITIVE);
    let elevation = (-fz / n).clamp(-1.0, 1.0).asin().to_degrees();
    let azimuth = (-fy).atan2(-fx).to_degrees();
    (azimuth, elevation)
}

fn scene_points(scene: &Scene) -> Vec<P3> {
    let mut points: Vec<P3> = scene.segments.iter().flat_map(|s| [s.a, s.b]).collect();
    points.extend(scene.triangles.iter().flat_map(|t| t.p));
    points.extend(scene.labels.iter().map(|l| l.at));
    points
}

struct App {
    inbox: Inbox,
    render: egui_wgpu::RenderState,
    scenes: SceneRenderer,
    runs: Vec<RunSummary>,
    source: Option<Source>,
    /// The run or live run as loaded / received.
    model: Option<DashboardModel>,
    /// Counts replacements of `model`.
    generation: u64,
    /// `model` cut at the slider's time, while the slider is not at the end.
    cut: Option<DashboardModel>,
    /// (generation, revision, slider time) `cut` was made for.
    cut_for: Option<(u64, u64, Option<u64>)>,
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

impl App {
    fn new(cc: &eframe::CreationContext<'_>) -> Result<Self, String> {
        let render = cc
            .wgpu_render_state
            .clone()
            .ok_or("eframe gave no wgpu render state")?;
        view::apply_style(&cc.egui_ctx);
        let inbox = Inbox {
            queue: Default::default(),
            ctx: cc.egui_ctx.clone(),
        };
        let query = web_sys::window()
            .and_then(|w| w.location().search().ok())
            .unwrap_or_default();
        let wanted = query_value(&query, "run")
            .map(Source::Run)
            .or_else(|| query_has(&query, "live").then_some(Source::Live));
        let mut app = Self {
            scenes: SceneRenderer::new(&render.device),
            render,
            inbox,
            runs: Vec::new(),
            source: wanted,
            model: None,
            generation: 0,
            cut: None,
            cut_for: None,
            page: 0,
            time_s: None,
            follow_live: true,
            live: None,
            live_run: None,
            live_rows: 0,
            live_dropped: 0,
            swap_to: "nmpc".to_string(),
            swap_reply: String::new(),
            message: "loading the list of runs".to_string(),
            failed: false,
            state: ViewState {
                interactive: true,
                ..Default::default()
            },
            orbits: HashMap::new(),
            cameras: HashMap::new(),
        };
        app.fetch_runs();
        if app.source == Some(Source::Live) {
            app.connect_live();
        } else if let Some(Source::Run(id)) = app.source.clone() {
            app.load_run(id);
            app.time_s = query_value(&query, "t")
                .and_then(|t| t.parse().ok())
                .filter(|t: &f64| t.is_finite());
        }
        set_status("loading", &app.message, &[]);
        Ok(app)
    }

    fn fetch_runs(&self) {
        let inbox = self.inbox.clone();
        spawn_local(async move {
            let result = async {
                let text = fetch_text("api/runs").await?;
                serde_json::from_str::<Vec<RunSummary>>(&text).map_err(|e| format!("api/runs: {e}"))
            }
            .await;
            inbox.push(Incoming::Runs(result));
        });
    }

    fn load_run(&mut self, id: String) {
        self.disconnect_live();
        self.source = Some(Source::Run(id.clone()));
        self.set_model(None);
        self.time_s = None;
        self.failed = false;
        self.message = format!("loading run {id}");
        let inbox = self.inbox.clone();
        spawn_local(async move {
            let result = fetch_run(&id).await;
            inbox.push(Incoming::Run { id, result });
        });
    }

    fn connect_live(&mut self) {
        self.disconnect_live();
        self.source = Some(Source::Live);
        self.set_model(None);
        self.live_run = None;
        self.live_rows = 0;
        self.live_dropped = 0;
        self.follow_live = true;
        self.time_s = None;
        self.failed = false;
        self.message = "waiting for the live run".to_string();
        match LiveSocket::open(self.inbox.clone()) {
            Ok(socket) => self.live = Some(socket),
            Err(e) => self.fail(format!("cannot open /ws/live: {e}")),
        }
    }

    fn disconnect_live(&mut self) {
        if let Some(socket) = self.live.take() {
            socket.close();
        }
    }

    fn receive(&mut self) {
        let items: Vec<Incoming> = self.inbox.queue.borrow_mut().drain(..).collect();
        for item in items {
            match item {
                Incoming::Runs(Ok(runs)) => {
                    if self.source.is_none() {
                        match runs.iter().find(|r| r.live) {
                            Some(_) => self.connect_live(),
                            None => match runs.last() {
                                Some(r) => self.load_run(r.id.clone()),
                                None => {
                                    self.message = "no runs under the served directory".to_string()
                                }
                            },
                        }
                    }
                    self.runs = runs;
                }
                Incoming::Runs(Err(e)) => self.fail(e),
                Incoming::Run { id, result } => {
                    if self.source != Some(Source::Run(id.clone())) {
                        continue;
                    }
                    match result {
                        Ok(model) => {
                            self.message = format!("run {id}");
                            self.failed = false;
                            self.page = 0;
                            self.set_model(Some(model));
                        }
                        Err(e) => self.fail(format!("run {id}: {e}")),
                    }
                }
                Incoming::Live(m) => self.live_message(m),
                Incoming::LiveClosed => {
                    if self.source == Some(Source::Live) {
                        self.message = "the live stream closed".to_string();
                        self.live = None;
                    }
                }
                Incoming::Swap(reply) => self.swap_reply = reply,
            }
        }
    }

    fn live_message(&mut self, m: LiveMessage) {
        if self.source != Some(Source::Live) {
            return;
        }
        match m {
            LiveMessage::Flight {
                run,
                scenario,
                mode,
                started,
                flight,
                kind,
            } => {
                if self.live_run.as_deref() != Some(run.as_str()) || self.model.is_none() {
                    let mut model = DashboardModel::live(&scenario, &mode);
                    model.metrics.started = started;
                    self.set_model(Some(model));
                }
                let model = self.model.as_mut().expect("set above");
                if model.flight(&flight).is_none() {
                    if let Err(e) = model.begin_flight(&flight, kind) {
                        self.fail(format!("live: {e}"));
                        return;
                    }
                }
                self.live_run = Some(run.clone());
                self.message = format!("live run {run}: {flight}");
                if self.follow_live {
                    self.show_flight(&flight);
                }
            }
            LiveMessage::Rows {
                flight,
                rows,
                dropped,
            } => {
                let Some(model) = &mut self.model else { return };
                self.live_dropped += dropped;
                for row in rows {
                    if let Err(e) = model.push_row(&flight, row) {
                        self.fail(format!("live: {e}"));
                        return;
                    }
                    self.live_rows += 1;
                }
            }
            LiveMessage::Ended { run } => {
                self.message =
                    format!("live run {run} ended; pick it from the list to see its metrics");
                self.fetch_runs();
            }
            LiveMessage::Unavailable { run, reason } => {
                self.message = format!("live run {run}: {reason}");
            }
        }
    }

    /// Turns to the overview page of a flight.
    fn show_flight(&mut self, flight: &str) {
        let Some(model) = &self.model else { return };
        let Some(f) = model.flight(flight) else {
            return;
        };
        let group = f.key.group();
        if let Some(i) = model.pages().iter().position(|p| {
            *p == Page::Overview {
                group: group.clone(),
            }
        }) {
            self.page = i;
        }
    }

    fn swap(&mut self) {
        let body = serde_json::to_string(&SwapBody {
            controller: self.swap_to.clone(),
        })
        .expect("plain struct");
        self.swap_reply = format!("asking to swap to {} ...", self.swap_to);
        let inbox = self.inbox.clone();
        spawn_local(async move {
            let reply = match post_json("api/swap", &body).await {
                Ok(text) => text,
                Err(e) => e,
            };
            inbox.push(Incoming::Swap(reply));
        });
    }

    /// Host controls above the view.
    fn controls(&mut self, ui: &mut egui::Ui, pages: &[Page], end_s: f64) {
        ui.horizontal_wrapped(|ui| {
            let current = match &self.source {
                Some(Source::Run(id)) => id.clone(),
                Some(Source::Live) => "● live run".to_string(),
                None => "(none)".to_string(),
            };
            let mut pick: Option<Source> = None;
            egui::ComboBox::from_label("run")
                .selected_text(current)
                .show_ui(ui, |ui| {
                    if self.runs.iter().any(|r| r.live)
                        && ui
                            .selectable_label(self.source == Some(Source::Live), "● live run")
                            .clicked()
                    {
                        pick = Some(Source::Live);
                    }
                    for r in &self.runs {
                        let text = format!(
                            "{} — {}{}",
                            r.id,
                            r.scenario,
                            if r.complete { "" } else { " (incomplete)" }
                        );
                        if ui
                            .selectable_label(self.source == Some(Source::Run(r.id.clone())), text)
                            .clicked()
                        {
                            pick = Some(Source::Run(r.id.clone()));
                        }
                    }
                });
            if ui
                .button("⟳")
                .on_hover_text("reload the list of runs")
                .clicked()
            {
                self.fetch_runs();
            }
            match pick {
                Some(Source::Live) => self.connect_live(),
                Some(Source::Run(id)) => self.load_run(id),
                None => {}
            }

            if !pages.is_empty() {
                ui.separator();
                if ui.button("◀").clicked() {
                    self.page = (self.page + pages.len() - 1) % pages.len();
                }
                egui::ComboBox::from_label("page")
                    .selected_text(page_label(&pages[self.page]))
                    .show_ui(ui, |ui| {
                        for (i, p) in pages.iter().enumerate() {
                            ui.selectable_value(&mut self.page, i, page_label(p));
                        }
                    });
                if ui.button("▶").clicked() {
                    self.page = (self.page + 1) % pages.len();
                }
            }

            if end_s > 0.0 {
                ui.separator();
                let mut t = self.time_s.unwrap_or(end_s).min(end_s);
                let slider = ui.add(
                    // No clamping: it would round the value and report a change
                    // nobody made, leaving follow-live mode on its own.
                    egui::Slider::new(&mut t, 0.0..=end_s)
                        .text("t [s]")
                        .max_decimals(2)
                        .clamping(egui::SliderClamping::Never),
                );
                if slider.changed() {
                    self.time_s = (t < end_s).then_some(t);
                    self.follow_live = false;
                }
            }
            if self.source == Some(Source::Live) {
                ui.separator();
                if ui.checkbox(&mut self.follow_live, "follow live").changed() && self.follow_live {
                    self.time_s = None;
                }
                egui::ComboBox::from_id_salt("swap-to")
                    .selected_text(self.swap_to.clone())
                    .show_ui(ui, |ui| {
                        for k in shared_types::ControllerKind::MPC {
                            ui.selectable_value(&mut self.swap_to, k.name().to_string(), k.label());
                        }
                    });
                if ui
                    .button("swap MPC")
                    .on_hover_text("ask the live run to hand control to this controller")
                    .clicked()
                {
                    self.swap();
                }
                if !self.swap_reply.is_empty() {
                    ui.label(&self.swap_reply);
                }
                ui.label(format!(
                    "{} ticks received, {} dropped",
                    self.live_rows, self.live_dropped
                ));
            }
            ui.separator();
            ui.label(&self.message);
        });
    }

    fn set_model(&mut self, model: Option<DashboardModel>) {
        self.model = model;
        self.generation += 1;
    }

    fn fail(&mut self, message: String) {
        self.message = message;
        self.failed = true;
    }

    /// What the view draws: the model, or its cut at the slider's time.
    fn shown(&self) -> Option<&DashboardModel> {
        self.cut.as_ref().or(self.model.as_ref())
    }

    /// Re-cuts the model when it or the slider changed.
    fn update_cut(&mut self) {
        let time = self.time_s.map(f64::to_bits);
        let key = self
            .model
            .as_ref()
            .map(|m| (self.generation, m.revision(), time));
        if key == self.cut_for {
            return;
        }
        let same_source = self.cut_for.map(|k| (k.0, k.2)) == key.map(|k| (k.0, k.2));
        self.cut = match (&self.model, self.time_s) {
            (Some(model), Some(t)) => Some(until(model, t)),
            _ => None,
        };
        self.cut_for = key;
        // A growing live model changes its revision, which the view notices;
        // another model or cut may repeat a revision: make the view rebuild its scenes.
        if !same_source || self.cut.is_some() {
            let slots = std::mem::take(&mut self.state.scenes);
            self.state
                .stale_textures
                .extend(slots.into_values().filter_map(|s| s.texture));
        }
    }

    /// Drag rotates a 3D view, right-drag or shift-drag pans, scroll zooms,
    /// double-click resets.
    fn orbit_input(&mut self, ui: &egui::Ui) {
        let keys: Vec<String> = self.state.scenes.keys().cloned().collect();
        for key in keys {
            let slot = &self.state.scenes[&key];
            if !slot.rect.is_positive() {
                continue;
            }
            let rect = slot.rect;
            let response = ui.interact(
                rect,
                ui.scope_id().with(("orbit", &key)),
                egui::Sense::click_and_drag(),
            );
            let before = self.orbits.get(&key).copied().unwrap_or_default();
            let mut orbit = before;
            let delta = response.drag_delta();
            let shift = ui.input(|i| i.modifiers.shift);
            if response.dragged_by(egui::PointerButton::Secondary)
                || (response.dragged_by(egui::PointerButton::Primary) && shift)
            {
                orbit.pan[0] += 2.0 * delta.x / rect.width();
                orbit.pan[1] -= 2.0 * delta.y / rect.height();
            } else if response.dragged_by(egui::PointerButton::Primary) {
                let (az, el) = orbit
                    .angles
                    .unwrap_or_else(|| camera_angles(&self.base_camera(&key)));
                orbit.angles = Some((az - 0.4 * delta.x, (el + 0.4 * delta.y).clamp(-89.0, 89.0)));
            }
            if response.hovered() {
                let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                if scroll != 0.0 {
                    orbit.zoom = (orbit.zoom * (scroll / 200.0).exp()).clamp(0.2, 20.0);
                }
            }
            if response.double_clicked() {
                orbit = Orbit::default();
            }
            if orbit != before {
                self.orbits.insert(key.clone(), orbit);
                let slot = self.state.scenes.get_mut(&key).expect("listed above");
                if let Some(t) = slot.texture.take() {
                    self.state.stale_textures.push(t);
                }
            }
        }
    }

    /// The camera the view built for a 3D view (before any orbit).
    fn base_camera(&self, key: &str) -> Camera {
        let camera = self.state.scenes[key].scene.camera;
        match self.cameras.get(key) {
            Some((base, drawn)) if *drawn == camera => *base,
            _ => camera,
        }
    }

    /// Frees replaced textures and draws the 3D views the view asked for.
    fn render_scenes(&mut self) {
        let mut renderer = self.render.renderer.write();
        for id in self.state.stale_textures.drain(..) {
            renderer.free_texture(&id);
        }
        let keys: Vec<String> = self
            .state
            .scenes
            .iter()
            .filter(|(_, s)| s.texture.is_none())
            .map(|(k, _)| k.clone())
            .collect();
        for key in keys {
            let base = self.base_camera(&key);
            let orbit = self.orbits.get(&key).copied().unwrap_or_default();
            let slot = self.state.scenes.get_mut(&key).expect("listed above");
            let aspect = slot.size_px[0].max(1) as f32 / slot.size_px[1].max(1) as f32;
            slot.scene.camera = orbit.camera(&base, &slot.scene, aspect);
            self.cameras.insert(key, (base, slot.scene.camera));
            let texture = self.scenes.render(
                &self.render.device,
                &self.render.queue,
                &slot.scene,
                slot.size_px,
                slot.pixels_per_point,
            );
            let view = texture.create_view(&Default::default());
            // The view keeps the texture alive until egui frees it.
            slot.texture = Some(renderer.register_native_texture(
                &self.render.device,
                &view,
                wgpu::FilterMode::Linear,
            ));
        }
    }

    /// `painted_all`: this frame showed every 3D view the page has.
    fn report_status(&self, painted_all: bool) {
        let state = if self.failed {
            "error"
        } else if self.shown().is_some() && painted_all {
            "drawn"
        } else {
            "loading"
        };
        let run = match &self.source {
            Some(Source::Run(id)) => id.clone(),
            Some(Source::Live) => self.live_run.clone().unwrap_or_default(),
            None => String::new(),
        };
        set_status(
            state,
            &self.message,
            &[
                ("run", run),
                ("scenes", self.state.scenes.len().to_string()),
                ("live-rows", self.live_rows.to_string()),
                (
                    "follow",
                    (self.source == Some(Source::Live) && self.follow_live).to_string(),
                ),
                ("swap-reply", self.swap_reply.clone()),
                (
                    "time",
                    self.shown_until()
                        .map_or(String::new(), |t| format!("{t:.3}")),
                ),
            ],
        );
    }

    /// Time of the last tick the page shows, s.
    fn shown_until(&self) -> Option<f64> {
        let model = self.shown()?;
        let pages = model.pages();
        Some(page_end_s(model, pages.get(self.page)?))
    }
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
        self.update_cut();
        let shown = self.cut.as_ref().or(self.model.as_ref());
        egui::CentralPanel::no_frame().show(ui, |ui| match (shown, pages.get(self.page)) {
            (Some(model), Some(page)) => view::ui(ui, model, page, &mut self.state),
            _ => {
                ui.centered_and_justified(|ui| ui.label(&self.message));
            }
        });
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

/// Time of the last tick of the page's flights, s.
fn page_end_s(model: &DashboardModel, page: &Page) -> f64 {
    let flights = match page {
        Page::Overview { group } => model.group(group),
        Page::Comparison { experiment } => model.experiment(experiment),
    };
    flights
        .iter()
        .filter_map(|f| f.rows.last())
        .map(|r| r.t_s)
        .fold(0.0, f64::max)
}

/// `model` with every flight cut at time `t_s`.
fn until(model: &DashboardModel, t_s: f64) -> DashboardModel {
    let mut cut = DashboardModel::default();
    cut.metrics = model.metrics.clone();
    for f in &model.flights {
        cut.begin_flight(&f.name, f.kind)
            .expect("names of a loaded model are valid and unique");
        for r in f.rows.iter().take_while(|r| r.t_s <= t_s) {
            cut.push_row(&f.name, r.clone())
                .expect("flight begun above");
        }
    }
    cut
}

fn page_label(page: &Page) -> String {
    match page {
        Page::Overview { group } => group.clone(),
        Page::Comparison { experiment } => format!("{experiment} (comparison)"),
    }
}

fn query_value(query: &str, key: &str) -> Option<String> {
    query.trim_start_matches('?').split('&').find_map(|kv| {
        let (k, v) = kv.split_once('=')?;
        (k == key && !v.is_empty()).then(|| {
            js_sys::decode_uri_component(v)
                .ok()
                .map(String::from)
                .unwrap_or_else(|| v.to_string())
        })
    })
}

fn query_has(query: &str, key: &str) -> bool {
    query
        .trim_start_matches('?')
        .split('&')
        .any(|kv| kv == key || kv.starts_with(&format!("{key}=")))
}

/// metrics.json and every flight's telemetry of a run, as one model.
async fn fetch_run(id: &str) -> Result<DashboardModel, String> {
    let metrics_json = fetch_text(&api::run_url(id)).await?;
    let metrics: RunMetrics =
        serde_json::from_str(&metrics_json).map_err(|e| format!("metrics.json: {e}"))?;
    let names = metrics
        .tracking
        .iter()
        .map(|m| &m.flight)
        .chain(metrics.attitude.iter().map(|m| &m.flight));
    let mut files = HashMap::new();
    for name in names {
        let text = fetch_text(&api::telemetry_url(id, name)).await?;
        files.insert(shared_types::outputs::telemetry_file(name), text);
    }
    DashboardModel::from_sources(&format!("run {id}"), &metrics_json, |file| {
        Ok(files.remove(file))
    })
    .map_err(|e| e.to_string())
}

async fn fetch_text(url: &str) -> Result<String, String> {
    let init = web_sys::RequestInit::new();
    init.set_method("GET");
    request(url, &init).await
}

async fn post_json(url: &str, body: &str) -> Result<String, String> {
    let init = web_sys::RequestInit::new();
    init.set_method("POST");
    init.set_body(&JsValue::from_str(body));
    let headers = web_sys::Headers::new().map_err(js_error)?;
    headers
        .set("content-type", "application/json")
        .map_err(js_error)?;
    // A server that listens beyond loopback wants its token on a POST: the
    // page was opened with it (`?token=...`) and passes it on.
    let query = web_sys::window()
        .and_then(|w| w.location().search().ok())
        .unwrap_or_default();
    if let Some(token) = query_value(&query, "token") {
        headers
            .set("authorization", &format!("Bearer {token}"))
            .map_err(js_error)?;
    }
    init.set_headers(&headers);
    request(url, &init).await
}

/// The response body; an HTTP error becomes `Err` with its status and body.
async fn request(url: &str, init: &web_sys::RequestInit) -> Result<String, String> {
    let window = web_sys::window().ok_or("no window")?;
    let response: web_sys::Response = JsFuture::from(window.fetch_with_str_and_init(url, init))
        .await
        .map_err(js_error)?
        .dyn_into()
        .map_err(js_error)?;
    let text = JsFuture::from(response.text().map_err(js_error)?)
        .await
        .map_err(js_error)?
        .as_string()
        .unwrap_or_default();
    if response.ok() {
        Ok(text)
    } else {
        Err(format!("{url}: HTTP {} {}", response.status(), text.trim()))
    }
}

fn js_error(e: JsValue) -> String {
    e.as_string().unwrap_or_else(|| format!("{e:?}"))
}

/// The `/ws/live` connection and the callbacks that must live as long as it.
struct LiveSocket {
    socket: web_sys::WebSocket,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_close: Closure<dyn FnMut(web_sys::CloseEvent)>,
}

impl LiveSocket {
    fn open(inbox: Inbox) -> Result<Self, String> {
        let location = web_sys::window().ok_or("no window")?.location();
        let scheme = if location.protocol().map_err(js_error)? == "https:" {
            "wss"
        } else {
            "ws"
        };
        let url = format!("{scheme}://{}/ws/live", location.host().map_err(js_error)?);
        let socket = web_sys::WebSocket::new(&url).map_err(js_error)?;
        let messages = inbox.clone();
        let on_message =
            Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |e: web_sys::MessageEvent| {
                if let Some(text) = e.data().as_string() {
                    match serde_json::from_str::<LiveMessage>(&text) {
                        Ok(m) => messages.push(Incoming::Live(m)),
                        Err(err) => web_sys::console::warn_1(
                            &format!("unreadable /ws/live frame: {err}").into(),
                        ),
                    }
                }
            });
        let on_close = Closure::<dyn FnMut(web_sys::CloseEvent)>::new(move |_| {
            inbox.push(Incoming::LiveClosed)
        });
        socket.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        socket.set_onclose(Some(on_close.as_ref().unchecked_ref()));
        Ok(Self {
            socket,
            _on_message: on_message,
            _on_close: on_close,
        })
    }

    fn close(self) {
        self.socket.set_onmessage(None);
        self.socket.set_onclose(None);
        let _ = self.socket.close();
    }
}

/// Writes what the app is doing into the page's `#status` element.
fn set_status(state: &str, text: &str, data: &[(&str, String)]) {
    let Some(element) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("status"))
    else {
        return;
    };
    if element.get_attribute("data-state").as_deref() != Some(state) {
        let _ = element.set_attribute("data-state", state);
    }
    if element.text_content().as_deref() != Some(text) {
        element.set_text_content(Some(text));
    }
    for (key, value) in data {
        let name = format!("data-{key}");
        if element.get_attribute(&name).as_deref() != Some(value.as_str()) {
            let _ = element.set_attribute(&name, value);
        }
    }
}
