//! The dashboard view, written once: the off-screen report and the browser
//! both call [`ui`] with a [`DashboardModel`] and a [`Page`]. The 3D views are
//! requested through [`ViewState`]; the host renders them with
//! [`crate::gpu::SceneRenderer`] and hands back texture ids.

use crate::model::{DashboardModel, Flight, FlightKind, Page};
use crate::scene::{self, Scene, ScenePath};
use egui::{Align, Color32, FontId, Layout, RichText, Sense, Stroke, Ui, Vec2, pos2, vec2};
use egui_extras::{Column, TableBuilder};
use egui_plot::{Bar, BarChart, HLine, Line, LineStyle, Plot, PlotPoints, PlotUi};
use shared_types::outputs::{AttitudeMetrics, Rpy, TelemetryRow, TrackingMetrics, Xyz};
use shared_types::{ControllerKind, VehicleParams, thesis};
use std::collections::BTreeMap;

/// Services in the order of the loop.
pub const SERVICES: [&str; 5] = [
    "trajectory",
    "position-pid",
    "attitude-mpc",
    "plant",
    "estimator",
];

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
    egui::Frame::new()
        .fill(Color32::WHITE)
        .inner_margin(10.0)
        .show(ui, |ui| {
            ui.set_min_size(ui.available_size());
            match page {
                Page::Overview { group } => overview(ui, model, group, state),
                Page::Comparison { experiment } => comparison(ui, model, experiment, state),
            }
        });
}

// ---------------------------------------------------------------- overview

fn overview(ui: &mut Ui, model: &DashboardModel, group: &str, state: &mut ViewState) {
    let flights = model.group(group);
    let Some(first) = flights.first() else {
        ui.label(format!("no flights in {group}"));
        return;
    };
    let kind = first.kind;
    let key_numbers: Vec<(String, String)> = flights
        .iter()
        .map(|f| {
            let text = match kind {
                FlightKind::Tracking => match model.tracking(&f.name) {
                    Some(m) => format!(
                        "RMSE x/y/z {} m, max error {} m",
                        xyz(m.rmse_m),
                        sig(max3(m.max_err_m))
                    ),
                    None => format!("{} ticks (live)", f.rows.len()),
                },
                FlightKind::Attitude => match model.attitude(&f.name) {
                    Some(m) => format!(
                        "overshoot {} %, settling {} s",
                        triple([
                            m.overshoot_pct.roll,
                            m.overshoot_pct.pitch,
                            m.overshoot_pct.yaw
                        ]),
                        triple_opt([m.settling_s.roll, m.settling_s.pitch, m.settling_s.yaw]),
                    ),
                    None => format!("{} ticks (live)", f.rows.len()),
                },
            };
            (f.key.controller.clone(), text)
        })
        .collect();
    let what = match kind {
        FlightKind::Tracking => format!("{} tracking", first.key.subject),
        FlightKind::Attitude => format!("attitude {} test", first.key.subject),
    };
    title(
        ui,
        model,
        &format!(
            "{what}{} · experiment {}",
            variant_label(&first.key.variant),
            first.key.experiment
        ),
        &key_numbers,
        kind == FlightKind::Tracking,
    );

    // Two tables below (metrics, compute), one row per flight each.
    let table_h = 2.0 * table_height(flights.len()) + 24.0;
    let avail = ui.available_size();
    let top_h = avail.y - table_h - 8.0;
    ui.horizontal_top(|ui| {
        let mut plots_w = avail.x;
        if kind == FlightKind::Tracking {
            let scene_w = (top_h * 1.1).min(avail.x * 0.42);
            plots_w -= scene_w + 8.0;
            let paths: Vec<ScenePath> = flights
                .iter()
                .map(|f| ScenePath {
                    flight: f,
                    color: controller_color(&f.key.controller),
                })
                .collect();
            scene_view(
                ui,
                state,
                &format!("overview/{group}"),
                vec2(scene_w, top_h),
                model.revision(),
                |aspect| scene::trajectory_scene(&paths, aspect),
            );
        }
        ui.allocate_ui_with_layout(vec2(plots_w, top_h), Layout::top_down(Align::Min), |ui| {
            time_plots(
                ui,
                &flights,
                kind,
                vec2(plots_w, top_h),
                state.interactive,
                group,
            );
        });
    });
    ui.add_space(6.0);
    match kind {
        FlightKind::Tracking => tracking_table(ui, model, &flights, false),
        FlightKind::Attitude => attitude_table(ui, model, &flights, false),
    }
    ui.add_space(4.0);
    service_table(ui, model, &flights, false);
}

/// Height of a captioned table of `rows` rows (see [`table`]).
fn table_height(rows: usize) -> f32 {
    let gap = ITEM_SPACING.y;
    CAPTION_H + gap + HEADER_H + gap + rows as f32 * (ROW_H + gap) + 6.0
}

const CAPTION_H: f32 = 20.0;
const ITEM_SPACING: Vec2 = vec2(6.0, 3.0);
const HEADER_H: f32 = 18.0;
const ROW_H: f32 = 17.0;

/// "sigma=0.02/ff" → ", σ = 0.02 rad, feed-forward".
fn variant_label(variant: &str) -> String {
    variant
        .split('/')
        .filter(|p| !p.is_empty())
        .map(|p| match p.split_once('=') {
            Some(("sigma", v)) => format!(", σ = {v} rad"),
            _ if p == "ff" => ", thrust feed-forward".to_string(),
            _ => format!(", {p}"),
        })
        .collect()
}

/// Heading, the run's identity, and a colour key with each controller's key numbers.
fn title(
    ui: &mut Ui,
    model: &DashboardModel,
    headline: &str,
    key_numbers: &[(String, String)],
    with_3d: bool,
) {
    let m = &model.metrics;
    ui.horizontal(|ui| {
        ui.heading(RichText::new(headline).strong().color(Color32::BLACK));
        ui.add_space(16.0);
        let mut run = format!(
            "scenario {} · {} · started {}",
            m.scenario,
            m.mode,
            display_time(&m.started)
        );
        if !m.complete {
            run.push_str(" · run INCOMPLETE");
        }
        ui.label(RichText::new(run).color(Color32::DARK_GRAY));
    });
    ui.horizontal_wrapped(|ui| {
        for (controller, text) in key_numbers {
            swatch(ui, controller_color(controller), 3.0);
            ui.label(RichText::new(controller_label(controller)).strong());
            ui.label(text);
            ui.add_space(12.0);
        }
        swatch_dashed(ui, scene::REFERENCE_COLOR);
        ui.label("reference (dashed)");
        if with_3d {
            ui.add_space(12.0);
            for (c, n) in scene::BODY_AXIS_COLORS.iter().zip(["x", "y", "z"]) {
                swatch(ui, *c, 2.0);
                ui.label(format!("body {n}"));
            }
        }
    });
    ui.add_space(4.0);
}

fn swatch(ui: &mut Ui, color: Color32, width: f32) {
    let (rect, _) = ui.allocate_exact_size(vec2(18.0, 12.0), Sense::hover());
    ui.painter().line_segment(
        [rect.left_center(), rect.right_center()],
        Stroke::new(width, color),
    );
}

fn swatch_dashed(ui: &mut Ui, color: Color32) {
    let (rect, _) = ui.allocate_exact_size(vec2(18.0, 12.0), Sense::hover());
    let y = rect.center().y;
    for i in 0..3 {
        let x = rect.left() + i as f32 * 7.0;
        ui.painter()
            .line_segment([pos2(x, y), pos2(x + 4.0, y)], Stroke::new(1.5, color));
    }
}

/// Shows a 3D scene at `size`, asking the host to render it when it is new,
/// resized or the data changed; labels are painted by egui on top.
fn scene_view(
    ui: &mut Ui,
    state: &mut ViewState,
    key: &str,
    size: Vec2,
    revision: u64,
    build: impl FnOnce(f32) -> Scene,
) {
    let ppp = ui.ctx().pixels_per_point();
    let size_px = [(size.x * ppp).round() as u32, (size.y * ppp).round() as u32];
    let fresh = state.scenes.get(key).is_some_and(|s| {
        s.size_px == size_px && s.revision == revision && s.pixels_per_point == ppp
    });
    if !fresh {
        let scene = build(size.x / size.y);
        if let Some(old) = state.scenes.insert(
            key.to_string(),
            SceneSlot {
                scene,
                size_px,
                pixels_per_point: ppp,
                texture: None,
                rect: egui::Rect::NOTHING,
                revision,
            },
        ) && let Some(t) = old.texture
        {
            state.stale_textures.push(t);
        }
    }
    let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
    let slot = state.scenes.get_mut(key).expect("inserted above");
    slot.rect = rect;
    let painter = ui.painter_at(rect);
    match slot.texture {
        Some(tex) => {
            painter.image(
                tex,
                rect,
                egui::Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        None => {
            painter.rect_filled(rect, 0.0, slot.scene.background);
        }
    }
    for label in &slot.scene.labels {
        let [u, v] = slot.scene.camera.uv(label.at);
        let at = rect.min + vec2(u * rect.width(), v * rect.height());
        painter.text(
            at,
            label.anchor,
            &label.text,
            FontId::proportional(12.0),
            Color32::from_gray(60),
        );
    }
    painter.rect_stroke(
        rect,
        0.0,
        Stroke::new(1.0, Color32::from_gray(190)),
        egui::StrokeKind::Inside,
    );
}

// -------------------------------------------------------------- time plots

type Series = fn(&TelemetryRow) -> f64;

/// A time plot: a title, per-flight series (solid) and optional reference
/// series (dashed; shared = drawn once in black), limits as horizontal lines.
struct TimePlot {
    title: String,
    value: Series,
    reference: Option<(Series, bool)>,
    limits: Vec<f64>,
}

impl TimePlot {
    fn new(title: impl Into<String>, value: Series) -> Self {
        Self {
            title: title.into(),
            value,
            reference: None,
            limits: Vec::new(),
        }
    }
    fn shared_ref(mut self, r: Series) -> Self {
        self.reference = Some((r, true));
        self
    }
    fn own_ref(mut self, r: Series) -> Self {
        self.reference = Some((r, false));
        self
    }
    fn limits(mut self, l: &[f64]) -> Self {
        self.limits = l.to_vec();
        self
    }
}

fn time_plots(
    ui: &mut Ui,
    flights: &[&Flight],
    kind: FlightKind,
    size: Vec2,
    interactive: bool,
    id: &str,
) {
    let v = VehicleParams::default();
    let [u2_max, u3_max, u4_max] = v.torque_limits_nm();
    let u1_max = v.max_thrust_n();
    let u = |title: &str, s: Series, lim: f64, lo: f64| {
        let range = if lo == -lim {
            format!("limit ±{}", sig(lim))
        } else {
            format!("limits {} to {}", sig(lo), sig(lim))
        };
        TimePlot::new(format!("{title}, {range}"), s).limits(&[lo, lim])
    };
    let attitude_err: Series = |r| {
        let e = [
            r.cmd_roll_rad - r.roll_rad,
            r.cmd_pitch_rad - r.pitch_rad,
            wrap(r.cmd_yaw_rad - r.yaw_rad),
        ];
        (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
    };
    let rows: Vec<Vec<TimePlot>> = match kind {
        FlightKind::Tracking => vec![
            vec![
                TimePlot::new("x [m]", |r| r.x_m).shared_ref(|r| r.ref_x_m),
                TimePlot::new("y [m]", |r| r.y_m).shared_ref(|r| r.ref_y_m),
                TimePlot::new("z [m]", |r| r.z_m).shared_ref(|r| r.ref_z_m),
                TimePlot::new("tracking error |p_ref − p| [m]", |r| {
                    ((r.ref_x_m - r.x_m).powi(2)
                        + (r.ref_y_m - r.y_m).powi(2)
                        + (r.ref_z_m - r.z_m).powi(2))
                    .sqrt()
                }),
            ],
            vec![
                TimePlot::new("roll φ [rad]", |r| r.roll_rad).own_ref(|r| r.cmd_roll_rad),
                TimePlot::new("pitch θ [rad]", |r| r.pitch_rad).own_ref(|r| r.cmd_pitch_rad),
                TimePlot::new("yaw ψ [rad]", |r| r.yaw_rad).own_ref(|r| r.cmd_yaw_rad),
                TimePlot::new("attitude-mpc compute [µs]", |r| r.attitude_mpc_us),
            ],
            vec![
                u("U1 thrust [N]", |r| r.u1_n, u1_max, 0.0),
                u("U2 roll torque [N·m]", |r| r.u2_nm, u2_max, -u2_max),
                u("U3 pitch torque [N·m]", |r| r.u3_nm, u3_max, -u3_max),
                u("U4 yaw torque [N·m]", |r| r.u4_nm, u4_max, -u4_max),
            ],
        ],
        FlightKind::Attitude => vec![
            vec![
                TimePlot::new("roll φ [rad]", |r| r.roll_rad).own_ref(|r| r.cmd_roll_rad),
                TimePlot::new("pitch θ [rad]", |r| r.pitch_rad).own_ref(|r| r.cmd_pitch_rad),
                TimePlot::new("yaw ψ [rad]", |r| r.yaw_rad).own_ref(|r| r.cmd_yaw_rad),
            ],
            vec![
                u("U2 roll torque [N·m]", |r| r.u2_nm, u2_max, -u2_max),
                u("U3 pitch torque [N·m]", |r| r.u3_nm, u3_max, -u3_max),
                u("U4 yaw torque [N·m]", |r| r.u4_nm, u4_max, -u4_max),
            ],
            vec![
                TimePlot::new("attitude error |η_ref − η| [rad]", attitude_err),
                TimePlot::new("solver iterations", |r| f64::from(r.solver_iterations)),
                TimePlot::new("attitude-mpc compute [µs]", |r| r.attitude_mpc_us),
            ],
        ],
    };
    let n_rows = rows.len();
    let title_h = 17.0;
    let axis_h = 16.0;
    let cell_h = (size.y - axis_h) / n_rows as f32 - title_h - 4.0;
    egui::Grid::new(("plots", id))
        .spacing(vec2(8.0, 4.0))
        .show(ui, |ui| {
            for (ri, row) in rows.into_iter().enumerate() {
                let cols = row.len() as f32;
                let cell_w = (size.x - 8.0 * (cols - 1.0)) / cols - 1.0;
                let last = ri + 1 == n_rows;
                for (ci, p) in row.into_iter().enumerate() {
                    ui.vertical(|ui| {
                        ui.set_width(cell_w);
                        ui.add(
                            egui::Label::new(RichText::new(&p.title).strong().size(12.0))
                                .truncate(),
                        );
                        let h = if last { cell_h + axis_h } else { cell_h };
                        time_plot(
                            ui,
                            (id, ri, ci),
                            &p,
                            flights,
                            vec2(cell_w, h),
                            last,
                            interactive,
                        );
                    });
                }
                ui.end_row();
            }
        });
}

fn time_plot(
    ui: &mut Ui,
    id: impl std::hash::Hash + std::fmt::Debug,
    p: &TimePlot,
    flights: &[&Flight],
    size: Vec2,
    t_label: bool,
    interactive: bool,
) {
    let series = |f: &Flight, s: Series| -> PlotPoints<'static> {
        f.rows
            .iter()
            .map(|r| [r.t_s, s(r)])
            .filter(|q| q[1].is_finite())
            .collect()
    };
    // Limits far outside the data would flatten it: show them only when the
    // data comes within a quarter of them (the title always states them).
    let peak = flights
        .iter()
        .flat_map(|f| f.rows.iter().map(|r| (p.value)(r).abs()))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let mut plot = Plot::new(id)
        .width(size.x)
        .height(size.y)
        .show_x(false)
        .show_y(false)
        .allow_drag(interactive)
        .allow_zoom(interactive)
        .allow_scroll(interactive)
        .allow_boxed_zoom(interactive)
        .allow_double_click_reset(interactive)
        .y_axis_min_width(44.0)
        .y_grid_spacer(egui_plot::uniform_grid_spacer(steps_125))
        .y_axis_formatter(|mark, _| mark_label(mark))
        .x_grid_spacer(egui_plot::uniform_grid_spacer(time_steps))
        .x_axis_formatter(|mark, _| mark_label(mark));
    if t_label {
        plot = plot.x_axis_label("t [s]");
    }
    plot.show(ui, |pui: &mut PlotUi| {
        if let Some((r, shared)) = p.reference {
            if shared {
                if let Some(longest) = flights.iter().max_by_key(|f| f.rows.len()) {
                    pui.line(
                        Line::new("reference", series(longest, r))
                            .color(scene::REFERENCE_COLOR)
                            .width(1.5)
                            .style(LineStyle::dashed_dense()),
                    );
                }
            } else {
                for f in flights {
                    let c = controller_color(&f.key.controller);
                    pui.line(
                        Line::new(format!("{} reference", f.key.controller), series(f, r))
                            .color(c.gamma_multiply(0.8))
                            .width(1.2)
                            .style(LineStyle::dashed_dense()),
                    );
                }
            }
        }
        for (i, f) in flights.iter().enumerate() {
            pui.line(
                Line::new(f.key.controller.clone(), series(f, p.value))
                    .color(controller_color(&f.key.controller))
                    .width(nested_width(i, flights.len(), 1.2, 0.9)),
            );
        }
        for &l in &p.limits {
            if l != 0.0 && peak >= 0.25 * l.abs() {
                pui.hline(
                    HLine::new("limit", l)
                        .color(Color32::from_rgb(200, 30, 30))
                        .style(LineStyle::dashed_loose()),
                );
            }
        }
    });
}

/// Grid steps of 1, 2 or 5 × 10ⁿ with about five labelled lines (egui_plot's
/// default steps by 10 and can leave a small signal with a single label).
fn steps_125(input: egui_plot::GridInput) -> [f64; 3] {
    grid_steps(input, 5.0)
}

/// Fewer labelled steps along time: its labels are wider.
fn time_steps(input: egui_plot::GridInput) -> [f64; 3] {
    grid_steps(input, 3.0)
}

fn grid_steps(input: egui_plot::GridInput, labels: f64) -> [f64; 3] {
    let range = (input.bounds.1 - input.bounds.0).abs().max(1e-12);
    let large = scene::nice_step(range / labels);
    [large / 10.0, large / 2.0, large]
}

/// A grid label with as many decimals as its step needs (0.025 → 3).
fn mark_label(mark: egui_plot::GridMark) -> String {
    let v = if mark.value.abs() < mark.step_size * 1e-6 {
        0.0
    } else {
        mark.value
    };
    let decimals = (0..5).find(|&d| {
        let k = mark.step_size * 10f64.powi(d);
        (k - k.round()).abs() < 1e-6 * k
    });
    match decimals {
        Some(d) => format!("{v:.0$}", d as usize),
        None if v == 0.0 => "0".into(),
        None => format!("{v:.1e}"),
    }
}

/// Line width of the i-th of n overlaid flights: the first widest, so that
/// flights that coincide still show every colour.
pub fn nested_width(i: usize, n: usize, thinnest: f32, step: f32) -> f32 {
    thinnest + step * (n.saturating_sub(1 + i)) as f32
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

// ------------------------------------------------------------------ tables

/// One table cell: text, and a colour when it should stand out.
struct Cell(String, Option<Color32>);

impl<T: Into<String>> From<T> for Cell {
    fn from(s: T) -> Self {
        Cell(s.into(), None)
    }
}

fn table(ui: &mut Ui, id: &str, headers: &[&str], rows: Vec<Vec<Cell>>) {
    TableBuilder::new(ui)
        .id_salt(id)
        .striped(true)
        .vscroll(false)
        .cell_layout(Layout::left_to_right(Align::Center))
        .columns(Column::auto().at_least(30.0), headers.len())
        .header(HEADER_H, |mut h| {
            for name in headers {
                h.col(|ui| {
                    ui.label(RichText::new(*name).strong().size(12.0));
                });
            }
        })
        .body(|mut body| {
            for cells in rows {
                body.row(ROW_H, |mut row| {
                    for Cell(text, color) in cells {
                        row.col(|ui| {
                            let mut t = RichText::new(text).size(12.0);
                            if let Some(c) = color {
                                t = t.color(c).strong();
                            }
                            ui.label(t);
                        });
                    }
                });
            }
        });
}

fn caption(ui: &mut Ui, title: &str, note: &str) {
    ui.horizontal(|ui| {
        ui.set_height(CAPTION_H);
        ui.label(
            RichText::new(title)
                .strong()
                .size(14.0)
                .color(Color32::BLACK),
        );
        ui.label(RichText::new(note).size(11.5).color(Color32::DARK_GRAY));
    });
}

fn controller_cell(controller: &str) -> Cell {
    Cell(
        controller_label(controller),
        Some(controller_color(controller)),
    )
}

fn status_cell(diverged: bool, complete: bool, diagnosis: &Option<String>) -> Cell {
    if diverged {
        // A long diagnosis would widen the whole table; its start says which
        // service and quantity, report.md has all of it.
        let why = diagnosis.as_deref().unwrap_or("diverged");
        let why = match why.char_indices().nth(60) {
            Some((i, _)) => format!("{}…", &why[..i]),
            None => why.to_string(),
        };
        Cell(
            format!("DIVERGED: {why}"),
            Some(Color32::from_rgb(200, 20, 20)),
        )
    } else if !complete {
        Cell("incomplete".into(), Some(Color32::from_rgb(200, 120, 0)))
    } else {
        "ok".into()
    }
}

fn tracking_table(ui: &mut Ui, model: &DashboardModel, flights: &[&Flight], with_path: bool) {
    caption(
        ui,
        "Tracking",
        "ours in metres; thesis Tables 5.15–5.17 in its \"%\", which has no stated base (compare the ordering only; \
         without disturbance). Triples are x / y / z; ff: thrust feed-forward.",
    );
    let mut headers = vec![];
    if with_path {
        headers.push("path");
    }
    headers.extend([
        "controller",
        "σ [rad], ff",
        "Ts, Np, Nc",
        "RMSE [m]",
        "thesis RMSE [\"%\"]",
        "IAE [m·s]",
        "max |e| [m]",
        "∫|U|dt U1 [N·s] / U2..U4 [N·m·s]",
        "at limit U2/U3/U4 [%]",
        "missed",
        "status",
    ]);
    let rows = flight_rows(flights, with_path, |f| {
        model.tracking(&f.name).map(tracking_cells)
    });
    table(ui, "tracking", &headers, rows);
}

/// One row per flight: its path or test if asked, the controller, then the
/// flight's metric cells — or, while it flies, how far it has come.
fn flight_rows(
    flights: &[&Flight],
    with_subject: bool,
    metric_cells: impl Fn(&Flight) -> Option<Vec<Cell>>,
) -> Vec<Vec<Cell>> {
    flights
        .iter()
        .map(|f| {
            let mut cells: Vec<Cell> = Vec::new();
            if with_subject {
                cells.push(f.key.subject.clone().into());
            }
            cells.push(controller_cell(&f.key.controller));
            match metric_cells(f) {
                Some(m) => cells.extend(m),
                None => cells.push(format!("{} ticks so far", f.rows.len()).into()),
            }
            cells
        })
        .collect()
}

fn tracking_cells(m: &TrackingMetrics) -> Vec<Cell> {
    let thesis = ControllerKind::from_name(&m.controller)
        .filter(|_| m.disturbance_sigma_rad == 0.0)
        .and_then(|c| thesis::tracking_rmse_pct(&m.trajectory, c));
    let s = m.torque_sat_frac;
    vec![
        format!(
            "{}{}",
            sig(m.disturbance_sigma_rad),
            if m.position_feedforward { ", ff" } else { "" }
        )
        .into(),
        format!("{}, {}, {}", sig(m.ts_s), m.np, m.nc).into(),
        xyz(m.rmse_m).into(),
        thesis.map(xyz).unwrap_or_else(|| "—".into()).into(),
        xyz(m.iae_m_s).into(),
        xyz(m.max_err_m).into(),
        format!(
            "{} / {}",
            sig(m.effort_abs.u1),
            triple([m.effort_abs.u2, m.effort_abs.u3, m.effort_abs.u4])
        )
        .into(),
        triple([100.0 * s.u2, 100.0 * s.u3, 100.0 * s.u4]).into(),
        Cell(
            m.missed_ticks.to_string(),
            (m.missed_ticks > 0).then_some(Color32::from_rgb(200, 120, 0)),
        ),
        status_cell(m.diverged, m.complete, &m.diagnosis),
    ]
}

fn attitude_table(ui: &mut Ui, model: &DashboardModel, flights: &[&Flight], with_test: bool) {
    let t = thesis::ATTITUDE_SETTINGS;
    caption(
        ui,
        "Attitude",
        &format!(
            "ours (thesis Tables 5.1–5.3 overshoot/settling, 5.4–5.5 signed |∫U dt|; thesis at Ts {} s, Np {}, Nc {}). \
             Triples are roll / pitch / yaw.",
            t.ts_s, t.np, t.nc
        ),
    );
    let mut headers = vec![];
    if with_test {
        headers.push("test");
    }
    headers.extend([
        "controller",
        "Ts, Np, Nc",
        "overshoot [%] (thesis)",
        "settling 2 % [s] (thesis)",
        "RMSE [rad]",
        "|∫U dt| U2/U3/U4 [N·m·s] (thesis)",
        "∫|U|dt [N·m·s]",
        "solve [µs] median/p99/max",
        "status",
    ]);
    let rows = flight_rows(flights, with_test, |f| {
        model.attitude(&f.name).map(attitude_cells)
    });
    table(ui, "attitude", &headers, rows);
}

fn attitude_cells(m: &AttitudeMetrics) -> Vec<Cell> {
    let kind = ControllerKind::from_name(&m.controller);
    let transient = kind
        .filter(|_| m.test == "step")
        .and_then(thesis::step_transient);
    let effort = kind.and_then(|k| thesis::attitude_effort_signed(&m.test, k));
    let beside = |ours: String, theirs: Option<String>| match theirs {
        Some(t) => format!("{ours} ({t})"),
        None => ours,
    };
    let o = m.overshoot_pct;
    let s = m.settling_s;
    let e = m.effort_signed_abs;
    vec![
        format!("{}, {}, {}", sig(m.ts_s), m.np, m.nc).into(),
        beside(
            triple([o.roll, o.pitch, o.yaw]),
            transient.map(|t| {
                triple([
                    t.overshoot_pct.roll,
                    t.overshoot_pct.pitch,
                    t.overshoot_pct.yaw,
                ])
            }),
        )
        .into(),
        beside(
            triple_opt([s.roll, s.pitch, s.yaw]),
            transient.map(|t| triple([t.settling_s.roll, t.settling_s.pitch, t.settling_s.yaw])),
        )
        .into(),
        triple([m.rmse_rad.roll, m.rmse_rad.pitch, m.rmse_rad.yaw]).into(),
        beside(
            triple([e.u2, e.u3, e.u4]),
            effort.map(|t| triple([t.u2, t.u3, t.u4])),
        )
        .into(),
        triple([m.effort_abs.u2, m.effort_abs.u3, m.effort_abs.u4]).into(),
        format!(
            "{} / {} / {}",
            sig(m.solve_us.median),
            sig(m.solve_us.p99),
            sig(m.solve_us.max)
        )
        .into(),
        status_cell(m.diverged, m.complete, &m.diagnosis),
    ]
}

/// Per-service compute time, one row per flight.
fn service_table(ui: &mut Ui, model: &DashboardModel, flights: &[&Flight], with_subject: bool) {
    caption(
        ui,
        "Compute per service",
        "µs per tick, median / p99 / max; ticks per wall second of the whole loop; \
         share of a tick's wall time outside the services (IPC, waiting)",
    );
    let mut headers = vec![];
    if with_subject {
        headers.extend(["path / test", "variant"]);
    }
    headers.push("controller");
    headers.extend(SERVICES);
    headers.extend(["ticks / wall s", "outside services"]);
    let rows = flights
        .iter()
        .map(|f| {
            let mut cells: Vec<Cell> = Vec::new();
            if with_subject {
                cells.push(f.key.subject.clone().into());
                cells.push(
                    variant_label(&f.key.variant)
                        .trim_start_matches(", ")
                        .to_string()
                        .into(),
                );
            }
            cells.push(controller_cell(&f.key.controller));
            let s = model.services(&f.name);
            for svc in SERVICES {
                let text = s
                    .and_then(|s| s.services.get(svc))
                    .map(|m| {
                        format!(
                            "{} / {} / {}",
                            sig(m.compute_us.median),
                            sig(m.compute_us.p99),
                            sig(m.compute_us.max)
                        )
                    })
                    .unwrap_or_else(|| "—".into());
                cells.push(text.into());
            }
            cells.push(
                s.map(|s| sig(s.ticks_per_s))
                    .unwrap_or_else(|| "—".into())
                    .into(),
            );
            cells.push(
                s.map(|s| format!("{} %", sig(100.0 * s.ipc_share)))
                    .unwrap_or_else(|| "—".into())
                    .into(),
            );
            cells
        })
        .collect();
    table(ui, "services", &headers, rows);
}

// -------------------------------------------------------------- comparison

fn comparison(ui: &mut Ui, model: &DashboardModel, experiment: &str, state: &mut ViewState) {
    let flights = model.experiment(experiment);
    let Some(first) = flights.first() else {
        ui.label(format!("no flights in {experiment}"));
        return;
    };
    let kind = first.kind;
    let controllers = unique(flights.iter().map(|f| f.key.controller.clone()));
    let key_numbers: Vec<(String, String)> = controllers
        .iter()
        .map(|c| {
            let of_c = flights.iter().filter(|f| &f.key.controller == c);
            let text = match kind {
                FlightKind::Tracking => {
                    let rmse: Vec<f64> = of_c
                        .filter_map(|f| model.tracking(&f.name))
                        .map(|m| norm(m.rmse_m))
                        .collect();
                    format!(
                        "mean RMSE norm {} m over {} flights",
                        sig(mean(&rmse)),
                        rmse.len()
                    )
                }
                FlightKind::Attitude => {
                    let p99: Vec<f64> = of_c
                        .filter_map(|f| model.attitude(&f.name))
                        .map(|m| m.solve_us.p99)
                        .collect();
                    format!(
                        "solve p99 up to {} µs",
                        sig(p99.iter().copied().fold(0.0, f64::max))
                    )
                }
            };
            (c.clone(), text)
        })
        .collect();
    let headline = match kind {
        FlightKind::Tracking => format!("{experiment}: controllers compared on every path"),
        FlightKind::Attitude => format!("{experiment}: attitude controllers compared"),
    };
    title(
        ui,
        model,
        &headline,
        &key_numbers,
        kind == FlightKind::Tracking,
    );
    match kind {
        FlightKind::Tracking => {
            tracking_comparison(ui, model, &flights, &controllers, experiment, state)
        }
        FlightKind::Attitude => {
            attitude_comparison(ui, model, &flights, &controllers, experiment, state)
        }
    }
}

fn tracking_comparison(
    ui: &mut Ui,
    model: &DashboardModel,
    flights: &[&Flight],
    controllers: &[String],
    experiment: &str,
    state: &mut ViewState,
) {
    let width = ui.available_width();
    let paths = unique(flights.iter().map(|f| f.key.subject.clone()));
    let variants = unique(flights.iter().map(|f| f.key.variant.clone()));
    // One 3D view per path, for the first variant (usually no disturbance).
    let n = paths.len().max(1) as f32;
    let scene_w = ((width - 8.0 * (n - 1.0)) / n).min(COMPARISON_SCENE_H * 1.8);
    ui.horizontal_top(|ui| {
        for path in &paths {
            let of_path: Vec<&Flight> = flights
                .iter()
                .copied()
                .filter(|f| &f.key.subject == path && f.key.variant == variants[0])
                .collect();
            ui.vertical(|ui| {
                ui.label(
                    RichText::new(format!("{path}{}", variant_label(&variants[0])))
                        .strong()
                        .size(13.0),
                );
                let ps: Vec<ScenePath> = of_path
                    .iter()
                    .map(|f| ScenePath {
                        flight: f,
                        color: controller_color(&f.key.controller),
                    })
                    .collect();
                scene_view(
                    ui,
                    state,
                    &format!("comparison/{experiment}/{path}"),
                    vec2(scene_w, COMPARISON_SCENE_H - 18.0),
                    model.revision(),
                    |aspect| scene::trajectory_scene(&ps, aspect),
                );
            });
        }
    });
    ui.add_space(4.0);
    ui.horizontal_top(|ui| {
        let n = variants.len() as f32 + 1.0;
        let w = (width - 8.0 * n) / n;
        for variant in &variants {
            bar_chart(
                ui,
                &format!("RMSE, norm of x, y, z [m]{}", variant_label(variant)),
                (experiment, variant.as_str()),
                &paths,
                controllers,
                |path, c| {
                    flights
                        .iter()
                        .find(|f| {
                            &f.key.subject == path
                                && &f.key.controller == c
                                && &f.key.variant == variant
                        })
                        .and_then(|f| model.tracking(&f.name))
                        .map(|m| norm(m.rmse_m))
                },
                |_, _| None,
                vec2(w, CHART_H),
                state.interactive,
            );
        }
        ui.vertical(|ui| {
            ui.set_width(w);
            ui.label(
                RichText::new("Ordering by RMSE norm (thesis: NMPC ≤ FBL+LMPC < LMPC)")
                    .strong()
                    .size(13.0),
            );
            for variant in &variants {
                for path in &paths {
                    let mut ranked: Vec<(String, f64)> = flights
                        .iter()
                        .filter(|f| &f.key.subject == path && &f.key.variant == variant)
                        .filter_map(|f| {
                            model
                                .tracking(&f.name)
                                .map(|m| (f.key.controller.clone(), norm(m.rmse_m)))
                        })
                        .collect();
                    ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
                    ui.horizontal(|ui| {
                        ui.label(
                            RichText::new(format!("{path}{}:", variant_label(variant))).size(12.0),
                        );
                        for (i, (c, r)) in ranked.iter().enumerate() {
                            if i > 0 {
                                // Equal to the digits shown is a tie, not an order.
                                let tie = sig(ranked[i - 1].1) == sig(*r);
                                ui.label(RichText::new(if tie { "≈" } else { "<" }).size(12.0));
                            }
                            ui.label(
                                RichText::new(format!("{} {}", controller_label(c), sig(*r)))
                                    .size(12.0)
                                    .color(controller_color(c)),
                            );
                        }
                    });
                }
            }
        });
    });
    ui.add_space(4.0);
    tracking_table(ui, model, flights, true);
    ui.add_space(4.0);
    service_table(ui, model, flights, true);
}

const TITLE_H: f32 = 64.0;
const COMPARISON_SCENE_H: f32 = 300.0;
const CHART_H: f32 = 230.0;

/// Height (points) a page needs to show all its rows; the off-screen report
/// makes tall comparison pages taller than the screen.
pub fn page_height(model: &DashboardModel, page: &Page) -> f32 {
    let margins = 2.0 * 10.0 + 20.0;
    match page {
        Page::Overview { group } => {
            TITLE_H + 480.0 + 2.0 * table_height(model.group(group).len()) + margins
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

fn attitude_comparison(
    ui: &mut Ui,
    model: &DashboardModel,
    flights: &[&Flight],
    controllers: &[String],
    experiment: &str,
    state: &mut ViewState,
) {
    let width = ui.available_width();
    let tests = unique(flights.iter().map(|f| f.key.subject.clone()));
    let axes = ["roll".to_string(), "pitch".to_string(), "yaw".to_string()];
    let find = |test: &str, c: &str| -> Option<&AttitudeMetrics> {
        flights
            .iter()
            .find(|f| f.key.subject == test && f.key.controller == c)
            .and_then(|f| model.attitude(&f.name))
    };
    let pick = |axis: &str, v: Rpy<f64>| match axis {
        "roll" => v.roll,
        "pitch" => v.pitch,
        _ => v.yaw,
    };
    let thesis_step = |c: &String| ControllerKind::from_name(c).and_then(thesis::step_transient);
    let t = thesis::ATTITUDE_SETTINGS;
    let light = format!("light: thesis at Ts {} s, Np {}, Nc {}", t.ts_s, t.np, t.nc);
    ui.horizontal_top(|ui| {
        let n = 2.0 + tests.len() as f32;
        let w = (width - 8.0 * n) / n;
        let h = CHART_H + 50.0;
        bar_chart(
            ui,
            &format!("step overshoot [%] ({light})"),
            (experiment, "overshoot"),
            &axes,
            controllers,
            |axis, c| find("step", c).map(|m| pick(axis, m.overshoot_pct)),
            |axis, c| thesis_step(c).map(|t| pick(axis, t.overshoot_pct)),
            vec2(w, h),
            state.interactive,
        );
        bar_chart(
            ui,
            "step settling time, 2 % [s] (none: never settled)",
            (experiment, "settling"),
            &axes,
            controllers,
            |axis, c| {
                find("step", c).and_then(|m| {
                    let s = m.settling_s;
                    match axis.as_str() {
                        "roll" => s.roll,
                        "pitch" => s.pitch,
                        _ => s.yaw,
                    }
                })
            },
            |axis, c| thesis_step(c).map(|t| pick(axis, t.settling_s)),
            vec2(w, h),
            state.interactive,
        );
        for test in &tests {
            bar_chart(
                ui,
                &format!("{test}: ∫|U|dt [N·m·s]"),
                (experiment, test.as_str()),
                &["U2".to_string(), "U3".to_string(), "U4".to_string()],
                controllers,
                |axis, c| {
                    find(test, c).map(|m| match axis.as_str() {
                        "U2" => m.effort_abs.u2,
                        "U3" => m.effort_abs.u3,
                        _ => m.effort_abs.u4,
                    })
                },
                |_, _| None,
                vec2(w, h),
                state.interactive,
            );
        }
    });
    ui.add_space(6.0);
    attitude_table(ui, model, flights, true);
    ui.add_space(4.0);
    service_table(ui, model, flights, true);
}

/// Grouped bars: one group per `groups` entry, one bar per controller, and
/// beside it a light bar for the thesis's figure where `thesis` has one.
#[allow(clippy::too_many_arguments)]
fn bar_chart(
    ui: &mut Ui,
    title: &str,
    id: impl std::hash::Hash + std::fmt::Debug,
    groups: &[String],
    controllers: &[String],
    value: impl Fn(&String, &String) -> Option<f64>,
    thesis: impl Fn(&String, &String) -> Option<f64>,
    size: Vec2,
    interactive: bool,
) {
    ui.vertical(|ui| {
        ui.label(RichText::new(title).strong().size(13.0));
        let with_thesis = groups
            .iter()
            .any(|g| controllers.iter().any(|c| thesis(g, c).is_some()));
        let per_controller = if with_thesis { 2.0 } else { 1.0 };
        let n = controllers.len().max(1) as f64 * per_controller;
        let width = 0.8 / n;
        let names = groups.to_vec();
        let offset = move |slot: f64| (slot - (n - 1.0) / 2.0) * width;
        Plot::new(id)
            .width(size.x)
            .height(size.y - 20.0)
            .show_x(false)
            .show_y(false)
            .allow_drag(interactive)
            .allow_zoom(interactive)
            .allow_scroll(interactive)
            .allow_boxed_zoom(interactive)
            .include_y(0.0)
            .y_axis_min_width(44.0)
            .y_grid_spacer(egui_plot::uniform_grid_spacer(steps_125))
            .y_axis_formatter(|mark, _| mark_label(mark))
            .x_grid_spacer(move |_| {
                (0..names.len())
                    .map(|i| egui_plot::GridMark {
                        value: i as f64,
                        step_size: 1.0,
                    })
                    .collect()
            })
            .x_axis_formatter({
                let names = groups.to_vec();
                move |mark, _| {
                    let i = mark.value.round();
                    if (mark.value - i).abs() < 1e-6 && i >= 0.0 {
                        names.get(i as usize).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                }
            })
            .show(ui, |pui| {
                for (ci, c) in controllers.iter().enumerate() {
                    let slot = ci as f64 * per_controller;
                    let bars = |f: &dyn Fn(&String, &String) -> Option<f64>, slot: f64| {
                        groups
                            .iter()
                            .enumerate()
                            .filter_map(|(gi, g)| {
                                f(g, c).filter(|v| v.is_finite()).map(|v| {
                                    Bar::new(gi as f64 + offset(slot), v).width(width * 0.95)
                                })
                            })
                            .collect::<Vec<_>>()
                    };
                    let color = controller_color(c);
                    pui.bar_chart(
                        BarChart::new(controller_label(c), bars(&value, slot)).color(color),
                    );
                    if with_thesis {
                        pui.bar_chart(
                            BarChart::new(
                                format!("{} (thesis)", controller_label(c)),
                                bars(&thesis, slot + 1.0),
                            )
                            .color(color.gamma_multiply(0.35)),
                        );
                    }
                }
            });
    });
}

// ------------------------------------------------------------- formatting

/// Three significant digits, plain notation for everyday magnitudes.
pub fn sig(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else if a >= 0.001 {
        format!("{v:.3}")
    } else {
        format!("{v:.1e}")
    }
}

fn triple(v: [f64; 3]) -> String {
    format!("{} / {} / {}", sig(v[0]), sig(v[1]), sig(v[2]))
}

fn triple_opt(v: [Option<f64>; 3]) -> String {
    let f = |x: Option<f64>| x.map(sig).unwrap_or_else(|| "never".into());
    format!("{} / {} / {}", f(v[0]), f(v[1]), f(v[2]))
}

fn xyz(v: Xyz) -> String {
    triple([v.x, v.y, v.z])
}

fn norm(v: Xyz) -> f64 {
    (v.x * v.x + v.y * v.y + v.z * v.z).sqrt()
}

fn max3(v: Xyz) -> f64 {
    v.x.max(v.y).max(v.z)
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn unique(items: impl Iterator<Item = String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for i in items {
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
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
    fn numbers_keep_three_significant_digits() {
        assert_eq!(sig(0.0), "0");
        assert_eq!(sig(0.12345), "0.123");
        assert_eq!(sig(1.2345), "1.23");
        assert_eq!(sig(12.345), "12.3");
        assert_eq!(sig(-123.45), "-123");
        assert_eq!(sig(1.827e-13), "1.8e-13");
    }

    #[test]
    fn yaw_error_wraps_to_the_short_way_round() {
        assert!((wrap(2.0 * std::f64::consts::PI - 0.1) + 0.1).abs() < 1e-12);
        assert!((wrap(0.3) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn run_start_time_is_shown_in_utc() {
        assert_eq!(display_time("2026-12-03T14:05:09Z"), "2026-12-03 14:05 UTC");
        assert_eq!(display_time(""), "(unknown)");
    }
}
