//! What the browser app does between frames: it loads the runs and sweeps
//! the server lists, follows a live run, and puts the slider's time to the view as its cursor.

use super::net::{
    LiveSocket, fetch_run, fetch_sweep, fetch_sweeps, fetch_text, post_json, query_has, query_value,
};
use super::{App, Inbox, Incoming, Source, set_status};
use crate::model::{DashboardModel, Flight, Page, SweepModel};
use crate::render::SceneRenderer;
use crate::view::{self, Overlay, ViewState};
use shared_types::api::{self, LiveMessage, RunSummary, SwapBody};
use shared_types::outputs::TelemetryRow;
use std::collections::HashMap;
use wasm_bindgen_futures::spawn_local;

impl App {
    pub(super) fn new(cc: &eframe::CreationContext<'_>) -> Result<Self, String> {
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
            .or_else(|| query_value(&query, "sweep").map(Source::Sweep))
            .or_else(|| query_has(&query, "live").then_some(Source::Live));
        let mut app = Self::idle(render, inbox, wanted);
        app.fetch_runs();
        if app.source == Some(Source::Live) {
            app.connect_live();
        } else if let Some(Source::Sweep(id)) = app.source.clone() {
            app.load_sweep(id);
        } else if let Some(Source::Run(id)) = app.source.clone() {
            app.load_run(id);
            app.time_s = query_value(&query, "t")
                .and_then(|t| t.parse().ok())
                .filter(|t: &f64| t.is_finite());
        }
        if let Some(hide) = query_value(&query, "hide") {
            app.state.hidden_plots = hide.split(';').map(String::from).collect();
        }
        if let Some(id) = query_value(&query, "overlay") {
            app.load_overlay(Some(id));
        }
        set_status("loading", &app.message, &[]);
        Ok(app)
    }

    /// Nothing loaded yet; `source` is what to show once the list of runs is in.
    fn idle(render: egui_wgpu::RenderState, inbox: Inbox, source: Option<Source>) -> Self {
        Self {
            scenes: SceneRenderer::new(&render.device),
            render,
            inbox,
            runs: Vec::new(),
            sweeps: Vec::new(),
            source,
            sweep: None,
            model: None,
            generation: 0,
            overlay_run: None,
            scenes_for: 0,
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
        }
    }

    /// Lists the sweeps, then the runs (which picks what to show first, so it
    /// comes second).
    pub(super) fn fetch_runs(&self) {
        let inbox = self.inbox.clone();
        spawn_local(async move {
            inbox.push(Incoming::Sweeps(fetch_sweeps().await));
            let result = async {
                let text = fetch_text("api/runs").await?;
                serde_json::from_str::<Vec<RunSummary>>(&text).map_err(|e| format!("api/runs: {e}"))
            }
            .await;
            inbox.push(Incoming::Runs(result));
        });
    }

    pub(super) fn load_run(&mut self, id: String) {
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

    /// Draws run `id` over the time plots (`None`: nothing).
    pub(super) fn load_overlay(&mut self, id: Option<String>) {
        self.state.overlay = None;
        self.overlay_run = id.clone();
        let Some(id) = id else { return };
        let inbox = self.inbox.clone();
        spawn_local(async move {
            let result = fetch_run(&id).await;
            inbox.push(Incoming::Overlay { id, result });
        });
    }

    pub(super) fn load_sweep(&mut self, id: String) {
        self.disconnect_live();
        self.source = Some(Source::Sweep(id.clone()));
        self.set_model(None);
        self.time_s = None;
        self.failed = false;
        self.message = format!("loading sweep {id}");
        let inbox = self.inbox.clone();
        spawn_local(async move {
            let result = fetch_sweep(&id).await;
            inbox.push(Incoming::Sweep { id, result });
        });
    }

    pub(super) fn connect_live(&mut self) {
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

    /// Takes in what fetches and the socket delivered since the last frame.
    pub(super) fn receive(&mut self) {
        let items: Vec<Incoming> = self.inbox.queue.borrow_mut().drain(..).collect();
        for item in items {
            match item {
                Incoming::Runs(Ok(runs)) => self.runs_listed(runs),
                Incoming::Runs(Err(e)) => self.fail(e),
                Incoming::Run { id, result } => self.run_loaded(id, result),
                Incoming::Overlay { id, result } => self.overlay_loaded(id, result),
                Incoming::Sweeps(sweeps) => self.sweeps = sweeps,
                Incoming::Sweep { id, result } => self.sweep_loaded(id, result),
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

    /// With nothing picked yet, shows the live run if there is one, else the
    /// last run, else the last sweep.
    fn runs_listed(&mut self, runs: Vec<RunSummary>) {
        if self.source.is_none() {
            match (
                runs.iter().find(|r| r.live),
                runs.last(),
                self.sweeps.last(),
            ) {
                (Some(_), _, _) => self.connect_live(),
                (None, Some(r), _) => self.load_run(r.id.clone()),
                (None, None, Some(s)) => self.load_sweep(s.id.clone()),
                (None, None, None) => {
                    self.message = "no runs or sweeps under the served directory".to_string()
                }
            }
        }
        self.runs = runs;
    }

    /// A run arrived; it is shown only if it is still the one asked for.
    fn run_loaded(&mut self, id: String, result: Result<DashboardModel, String>) {
        if self.source != Some(Source::Run(id.clone())) {
            return;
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

    /// An overlay arrived; it is drawn only if it is still the one asked for.
    fn overlay_loaded(&mut self, id: String, result: Result<DashboardModel, String>) {
        if self.overlay_run.as_ref() != Some(&id) {
            return;
        }
        match result {
            Ok(model) => {
                self.state.overlay = Some(Overlay {
                    name: format!("run {id}"),
                    model,
                })
            }
            // The page itself is fine: say so, but not as its error.
            Err(e) => self.message = format!("overlay run {id}: {e}"),
        }
    }

    /// A sweep arrived; it is shown only if it is still the one asked for.
    fn sweep_loaded(&mut self, id: String, result: Result<SweepModel, String>) {
        if self.source != Some(Source::Sweep(id.clone())) {
            return;
        }
        match result {
            Ok(sweep) => {
                self.message = format!("sweep {id}");
                self.failed = false;
                self.sweep = Some(sweep);
            }
            Err(e) => self.fail(format!("sweep {id}: {e}")),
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
            } => self.append_live_rows(&flight, rows, dropped),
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

    fn append_live_rows(&mut self, flight: &str, rows: Vec<TelemetryRow>, dropped: u64) {
        let Some(model) = &mut self.model else { return };
        self.live_dropped += dropped;
        for row in rows {
            if let Err(e) = model.push_row(flight, row) {
                self.fail(format!("live: {e}"));
                return;
            }
            self.live_rows += 1;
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

    pub(super) fn swap(&mut self) {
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

    /// Replaces the run shown; whatever it is, it is no longer a sweep.
    fn set_model(&mut self, model: Option<DashboardModel>) {
        self.model = model;
        self.sweep = None;
        self.generation += 1;
    }

    fn fail(&mut self, message: String) {
        self.message = message;
        self.failed = true;
    }

    /// Puts the slider's time to the view as its cursor; a new model drops
    /// the old one's 3D views (it may repeat a revision).
    pub(super) fn update_view(&mut self) {
        self.state.cursor_s = self.time_s;
        if self.scenes_for != self.generation {
            let slots = std::mem::take(&mut self.state.scenes);
            self.state
                .stale_textures
                .extend(slots.into_values().filter_map(|s| s.texture));
            self.scenes_for = self.generation;
        }
    }

    /// Time of the last tick the page shows (at the cursor, if there is one), s.
    pub(super) fn shown_until(&self) -> Option<f64> {
        let model = self.model.as_ref()?;
        let pages = model.pages();
        let t = self.time_s.unwrap_or(f64::INFINITY);
        Some(last_tick_s(model, pages.get(self.page)?, t))
    }
}

pub(super) fn page_flights<'m>(model: &'m DashboardModel, page: &Page) -> Vec<&'m Flight> {
    match page {
        Page::Overview { group } => model.group(group),
        Page::Comparison { experiment } => model.experiment(experiment),
    }
}

/// Time of the last tick of the page's flights, s.
pub(super) fn page_end_s(model: &DashboardModel, page: &Page) -> f64 {
    last_tick_s(model, page, f64::INFINITY)
}

/// Time of the last tick at or before `t_s` of the page's flights, s.
fn last_tick_s(model: &DashboardModel, page: &Page, t_s: f64) -> f64 {
    page_flights(model, page)
        .iter()
        .filter_map(|f| f.at(t_s))
        .map(|r| r.t_s)
        .fold(0.0, f64::max)
}

impl App {
    /// (flight, URL) of the telemetry CSV of each flight of the page shown,
    /// for a finished run (a live run's files are still being written).
    pub(super) fn csv_links(&self) -> Vec<(String, String)> {
        let (Some(Source::Run(id)), Some(model)) = (&self.source, &self.model) else {
            return Vec::new();
        };
        let Some(page) = model.pages().get(self.page).cloned() else {
            return Vec::new();
        };
        page_flights(model, &page)
            .iter()
            .map(|f| (f.name.clone(), api::telemetry_url(id, &f.name)))
            .collect()
    }
}
