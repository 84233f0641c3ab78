//! Time plots of an overview page (egui_plot), and the axis steps and labels
//! the bar charts share with them.

use super::plot_rules::{
    Envelope, MinSpan, Percentiles, envelope, label_rows, percentile_bins, y_bounds,
};
use super::timeline::{TimeMark, Timeline, timeline};
use super::{Readout, controller_color, controller_label, sig};
use crate::model::quantities::{
    Series, attitude_error, chatter, controller_segments, tracking_error,
};
use crate::model::{DashboardModel, Flight, FlightKind};
use crate::render::{REFERENCE_COLOR, nested_width, nice_step};
use egui::text::{LayoutJob, TextFormat};
use egui::{Align2, Color32, FontId, RichText, Ui, Vec2, vec2};
use egui_plot::{
    AxisHints, FilledArea, HLine, Line, LineStyle, MarkerShape, Plot, PlotPoint, PlotUi, Points,
    Text, VLine,
};
use shared_types::VehicleParams;
use std::collections::BTreeSet;
use std::ops::{Range, RangeInclusive};

/// A time plot: a title, per-flight series (solid, coloured by the
/// controller flying each tick) and optional reference series (dashed;
/// shared = drawn once in black), limits as horizontal lines.
struct TimePlot {
    title: String,
    value: Series,
    reference: Option<(Series, bool)>,
    limits: Vec<f64>,
    min_span: MinSpan,
    /// Compute time: per-second percentile bands instead of every sample.
    compute: bool,
}

impl TimePlot {
    fn new(title: impl Into<String>, value: Series, min_span: MinSpan) -> Self {
        Self {
            title: title.into(),
            value,
            reference: None,
            limits: Vec::new(),
            min_span,
            compute: false,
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

    /// A plot of one input with its actuator limits `lo` and `hi` stated in
    /// the title; it spans at least [`INPUT_MIN_SPAN`] of their range.
    fn input(title: &str, s: Series, hi: f64, lo: f64) -> Self {
        let range = if lo == -hi {
            format!("limit ±{}", sig(hi))
        } else {
            format!("limits {} to {}", sig(lo), sig(hi))
        };
        let mut p = Self::new(
            format!("{title}, {range}"),
            s,
            centred(INPUT_MIN_SPAN * (hi - lo)),
        );
        p.limits = vec![lo, hi];
        p
    }

    fn compute(title: &str, s: Series) -> Self {
        let mut p = Self::new(title, s, from_zero(COMPUTE_MIN_SPAN_US));
        p.compute = true;
        p
    }

    /// The span a switch must jump against (see [`chatter`]): an input's
    /// limit range, else the data's own range.
    fn physical_span(&self, samples: &[[f64; 2]]) -> f64 {
        match self.limits[..] {
            [lo, hi] => hi - lo,
            _ => {
                let (lo, hi) = value_range(samples.iter().map(|p| p[1]));
                hi - lo
            }
        }
    }
}

/// Smallest y spans: inputs a share of their limit range, angles and
/// positions a floor (the reference is in the data range, so an angle spans
/// at least its command's range), errors and times from 0 up.
const INPUT_MIN_SPAN: f64 = 0.1;
const ANGLE_MIN_SPAN_RAD: f64 = 0.05;
const POSITION_MIN_SPAN_M: f64 = 0.5;
const COMPUTE_MIN_SPAN_US: f64 = 50.0;
const ITERATIONS_MIN_SPAN: f64 = 5.0;
/// A series is drawn as a min/max band when more than this share of its
/// ticks switch (and it has more samples than the plot has pixel columns).
const CHATTER_SHARE: f64 = 0.2;
/// Compute time is summed up per bin of this length, s.
const COMPUTE_BIN_S: f64 = 1.0;

fn centred(span: f64) -> MinSpan {
    MinSpan {
        span,
        from_zero: false,
    }
}

fn from_zero(span: f64) -> MinSpan {
    MinSpan {
        span,
        from_zero: true,
    }
}

/// The actuator limits of the thesis vehicle.
pub(super) struct InputLimits {
    pub(super) u1: f64,
    pub(super) u2: f64,
    pub(super) u3: f64,
    pub(super) u4: f64,
}

impl InputLimits {
    pub(super) fn of_vehicle() -> Self {
        let v = VehicleParams::default();
        let [u2, u3, u4] = v.torque_limits_nm();
        Self {
            u1: v.max_thrust_n(),
            u2,
            u3,
            u4,
        }
    }

    /// Titles short enough for a quarter of a 1280-pixel page, limit included.
    fn torques(&self) -> Vec<TimePlot> {
        vec![
            TimePlot::input("U2 roll [N·m]", |r| r.u2_nm, self.u2, -self.u2),
            TimePlot::input("U3 pitch [N·m]", |r| r.u3_nm, self.u3, -self.u3),
            TimePlot::input("U4 yaw [N·m]", |r| r.u4_nm, self.u4, -self.u4),
        ]
    }
}

/// Roll, pitch and yaw, each against its own commanded value.
fn attitude_angles() -> Vec<TimePlot> {
    let angle = |title: &str, s: Series, cmd: Series| {
        TimePlot::new(title, s, centred(ANGLE_MIN_SPAN_RAD)).own_ref(cmd)
    };
    vec![
        angle("roll φ [rad]", |r| r.roll_rad, |r| r.cmd_roll_rad),
        angle("pitch θ [rad]", |r| r.pitch_rad, |r| r.cmd_pitch_rad),
        angle("yaw ψ [rad]", |r| r.yaw_rad, |r| r.cmd_yaw_rad),
    ]
}

fn position(title: &str, s: Series, reference: Series) -> TimePlot {
    TimePlot::new(title, s, centred(POSITION_MIN_SPAN_M)).shared_ref(reference)
}

/// Rows of plots: position, attitude and compute, inputs.
fn tracking_plots(lim: &InputLimits) -> Vec<Vec<TimePlot>> {
    let mut attitude = attitude_angles();
    attitude.push(TimePlot::compute("attitude-mpc compute [µs]", |r| {
        r.attitude_mpc_us
    }));
    let mut inputs = vec![TimePlot::input("U1 thrust [N]", |r| r.u1_n, lim.u1, 0.0)];
    inputs.extend(lim.torques());
    vec![
        vec![
            position("x [m]", |r| r.x_m, |r| r.ref_x_m),
            position("y [m]", |r| r.y_m, |r| r.ref_y_m),
            position("z [m]", |r| r.z_m, |r| r.ref_z_m),
            TimePlot::new(
                "tracking error |p_ref − p| [m]",
                tracking_error,
                from_zero(POSITION_MIN_SPAN_M),
            ),
        ],
        attitude,
        inputs,
    ]
}

/// Rows of plots: attitude, inputs, error and solver.
fn attitude_plots(lim: &InputLimits) -> Vec<Vec<TimePlot>> {
    vec![
        attitude_angles(),
        lim.torques(),
        vec![
            TimePlot::new(
                "attitude error |η_ref − η| [rad]",
                attitude_error,
                from_zero(ANGLE_MIN_SPAN_RAD),
            ),
            TimePlot::new(
                "solver iterations",
                |r| f64::from(r.solver_iterations),
                from_zero(ITERATIONS_MIN_SPAN),
            ),
            TimePlot::compute("attitude-mpc compute [µs]", |r| r.attitude_mpc_us),
        ],
    ]
}

/// Rows of the time plots of a kind of flight.
fn plots_of(kind: FlightKind) -> Vec<Vec<TimePlot>> {
    let lim = InputLimits::of_vehicle();
    match kind {
        FlightKind::Tracking => tracking_plots(&lim),
        FlightKind::Attitude => attitude_plots(&lim),
    }
}

/// Titles of the time plots of a kind of flight, in page order.
pub(super) fn plot_titles(kind: FlightKind) -> Vec<String> {
    plots_of(kind)
        .into_iter()
        .flatten()
        .map(|p| p.title)
        .collect()
}

/// How the grid of time plots is shown.
#[derive(Clone, Copy)]
pub(super) struct PlotFrame<'o> {
    /// The whole grid.
    pub(super) size: Vec2,
    pub(super) interactive: bool,
    /// See [`super::ViewState::cursor_s`].
    pub(super) cursor_s: Option<f64>,
    /// The name and flights of an overlay (see [`super::Overlay`]).
    pub(super) overlay: Option<(&'o str, &'o [&'o Flight])>,
    /// See [`super::ViewState::hidden_plots`].
    pub(super) hidden: &'o BTreeSet<String>,
}

/// What the time plots read at the cursor, and the time clicked in one.
#[derive(Default)]
pub(super) struct PlotsRead {
    pub(super) readouts: Vec<Readout>,
    pub(super) clicked_s: Option<f64>,
}

/// The time plots of an overview page in a grid that fills the frame's size;
/// only the bottom row labels its time axis.
pub(super) fn time_plots(
    ui: &mut Ui,
    model: &DashboardModel,
    flights: &[&Flight],
    kind: FlightKind,
    frame: PlotFrame,
    id: &str,
) -> PlotsRead {
    let mut size = frame.size;
    let overlay = frame.overlay.map_or(&[][..], |(_, f)| f);
    if let Some((name, _)) = frame.overlay {
        ui.label(
            RichText::new(format!("dotted, lighter: {name}, the same flights"))
                .size(11.0)
                .color(Color32::from_gray(60)),
        );
        size.y -= OVERLAY_KEY_H;
    }
    let rows: Vec<Vec<TimePlot>> = plots_of(kind)
        .into_iter()
        .map(|row| {
            row.into_iter()
                .filter(|p| !frame.hidden.contains(&p.title))
                .collect::<Vec<_>>()
        })
        .filter(|row| !row.is_empty())
        .collect();
    if rows.is_empty() {
        return PlotsRead::default();
    }
    let timelines: Vec<Timeline> = flights
        .iter()
        .map(|f| timeline(&model.metrics.events, f))
        .collect();
    let n_rows = rows.len();
    let title_h = if frame.cursor_s.is_some() {
        17.0 + READOUT_H
    } else {
        17.0
    };
    let mut read = PlotsRead::default();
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
                        if let Some(t) = frame.cursor_s {
                            let values = read_at(&p, flights, t);
                            readout_row(ui, &values);
                            read.readouts.extend(values.into_iter().map(|(r, _)| r));
                        }
                        let h = if last { cell_h + axis_h } else { cell_h };
                        let cell = Cell {
                            size: vec2(cell_w, h),
                            t_label: last,
                            interactive: frame.interactive,
                            cursor_s: frame.cursor_s,
                        };
                        // Another overlay, other plots: bounds kept in
                        // memory would not hold its data.
                        let plot_id = (id, frame.overlay.map(|(name, _)| name), ri, ci);
                        let at = time_plot(ui, plot_id, &p, flights, overlay, &timelines, cell);
                        read.clicked_s = read.clicked_s.or(at);
                    });
                }
                ui.end_row();
            }
        });
    read
}

/// Height of the row of values under a plot's title at a cursor, points.
const READOUT_H: f32 = 14.0;
/// Height of the line above the plots that names an overlay, points.
const OVERLAY_KEY_H: f32 = 17.0;

/// Each flight's value of the plot's series at `t_s`, in the colour of
/// the controller that flew that tick (the colour of the line there).
fn read_at(p: &TimePlot, flights: &[&Flight], t_s: f64) -> Vec<(Readout, Color32)> {
    flights
        .iter()
        .filter_map(|f| {
            let row = f.at(t_s)?;
            let readout = Readout {
                plot: p.title.clone(),
                flight: f.name.clone(),
                t_s: row.t_s,
                value: (p.value)(row),
            };
            Some((readout, controller_color(&row.controller)))
        })
        .collect()
}

fn readout_row(ui: &mut Ui, readouts: &[(Readout, Color32)]) {
    let mut job = LayoutJob::default();
    for (i, (r, color)) in readouts.iter().enumerate() {
        let format = TextFormat {
            font_id: FontId::proportional(11.0),
            color: *color,
            ..Default::default()
        };
        let gap = if i == 0 { 0.0 } else { 8.0 };
        job.append(&sig(r.value), gap, format);
    }
    ui.add(egui::Label::new(job).truncate());
}

/// Where one time plot goes and how it behaves.
#[derive(Clone, Copy)]
struct Cell {
    size: Vec2,
    t_label: bool,
    interactive: bool,
    cursor_s: Option<f64>,
}

/// The settings every plot of the dashboard shares: no hover read-out, pan
/// and zoom only when interactive, y steps of 1, 2 or 5 with a label on
/// each major step only (no faded labels of the minor steps).
pub(super) fn plot_frame(
    id: impl std::hash::Hash + std::fmt::Debug,
    size: Vec2,
    interactive: bool,
) -> Plot<'static> {
    Plot::new(id)
        .width(size.x)
        .height(size.y)
        .show_x(false)
        .show_y(false)
        .allow_drag(interactive)
        .allow_zoom(interactive)
        .allow_scroll(interactive)
        .allow_boxed_zoom(interactive)
        .custom_y_axes(vec![AxisHints::new_y().label_spacing(12.0..=13.0)])
        .y_axis_min_width(44.0)
        .y_grid_spacer(egui_plot::uniform_grid_spacer(steps_125))
        .y_axis_formatter(|mark, range| major_label(mark, range, Y_LABELS))
}

/// Grid lines at 0, 1, … n − 1 only: the places of named categories.
pub(super) fn category_marks(
    n: usize,
) -> impl Fn(egui_plot::GridInput) -> Vec<egui_plot::GridMark> {
    move |_| {
        (0..n)
            .map(|i| egui_plot::GridMark {
                value: i as f64,
                step_size: 1.0,
            })
            .collect()
    }
}

/// The name of the category at a grid mark of [`category_marks`].
pub(super) fn category_label(names: &[String], mark: egui_plot::GridMark) -> String {
    let i = mark.value.round();
    if (mark.value - i).abs() < 1e-6 && i >= 0.0 {
        names.get(i as usize).cloned().unwrap_or_default()
    } else {
        String::new()
    }
}

/// `(t, value)` of rows `range` of a flight, non-finite values left out.
fn samples(f: &Flight, range: Range<usize>, s: Series) -> Vec<[f64; 2]> {
    f.rows[range]
        .iter()
        .map(|r| [r.t_s, s(r)])
        .filter(|q| q[1].is_finite())
        .collect()
}

fn all_samples(f: &Flight, s: Series) -> Vec<[f64; 2]> {
    samples(f, 0..f.rows.len(), s)
}

fn value_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}

/// Draws one time plot; returns the time clicked in it, if it was (interactive only).
fn time_plot(
    ui: &mut Ui,
    id: impl std::hash::Hash + std::fmt::Debug,
    p: &TimePlot,
    flights: &[&Flight],
    overlay: &[&Flight],
    timelines: &[Timeline],
    cell: Cell,
) -> Option<f64> {
    let (t0, t1) = value_range(flights.iter().flat_map(|f| f.rows.iter().map(|r| r.t_s)));
    let overlay_lines: Vec<(Color32, Vec<[f64; 2]>)> = overlay
        .iter()
        .map(|f| {
            let color = controller_color(&f.key.controller).gamma_multiply(0.55);
            (color, all_samples(f, p.value))
        })
        .collect();
    let overlaid = overlay_lines
        .iter()
        .flat_map(|(_, s)| s.iter().map(|q| q[1]));
    let limits = shown_limits(flights, p);
    let flight_bands = |window| -> Vec<Vec<Band>> {
        flights
            .iter()
            .map(|f| bands(f, p, cell.size.x, window))
            .collect()
    };
    let bands = flight_bands(None);
    let data = bands.iter().flatten().flat_map(Band::extent);
    let reference = p
        .reference
        .iter()
        .flat_map(|&(r, _)| flights.iter().flat_map(move |f| f.rows.iter().map(r)));
    let (lo, hi) = y_bounds(
        value_range(
            data.chain(reference)
                .chain(overlaid)
                .chain(limits.iter().copied()),
        ),
        p.min_span,
    );
    let labels = mark_labels(timelines, (t0, t1), cell.size.x);
    let label_rows = labels.iter().map(|l| l.row + 1).max().unwrap_or(0);
    // Room above the data for the event labels' rows, and a 5 % margin.
    let plot_h = (cell.size.y - if cell.t_label { 32.0 } else { 14.0 }).max(20.0);
    let labels_h = (label_rows as f32 * MARK_LINE_PX).min(0.5 * plot_h);
    let pad = 0.05 * (hi - lo);
    let top = hi + pad;
    let bottom = lo
        - if p.min_span.from_zero && lo == 0.0 {
            0.0
        } else {
            pad
        };
    let top_with_labels = top + (top - bottom) * f64::from(labels_h / (plot_h - labels_h));
    let mut x_axis = AxisHints::new_x()
        .label_spacing(24.0..=25.0)
        .formatter(|mark, range| major_label(mark, range, T_LABELS));
    if cell.t_label {
        x_axis = x_axis.label("t [s]");
    }
    let plot = plot_frame(id, cell.size, cell.interactive)
        .allow_double_click_reset(cell.interactive)
        .custom_x_axes(vec![x_axis])
        .x_grid_spacer(egui_plot::uniform_grid_spacer(time_steps))
        .default_y_bounds(bottom, top_with_labels);
    // The whole flight, not auto bounds: the interactive bands below are
    // binned within the bounds, and bounds fitted to them would creep.
    let plot = if cell.interactive && t0 < t1 {
        plot.default_x_bounds(t0, t1)
    } else {
        plot
    };
    let shown = plot.show(ui, |pui: &mut PlotUi| {
        for &(from, until) in timelines.iter().flat_map(|tl| &tl.fallback_s) {
            let y = [bottom, top_with_labels];
            pui.add(
                FilledArea::new("", &[from, until], &[y[0]; 2], &[y[1]; 2])
                    .fill_color(FALLBACK_FILL),
            );
        }
        if let Some((r, shared)) = p.reference {
            reference_lines(pui, flights, r, shared);
        }
        // Zoomed in (browser): the shown time's samples binned anew, so that
        // a band opens up into its samples.
        let bands = if cell.interactive {
            let t = pui.plot_bounds().range_x();
            flight_bands(Some((*t.start(), *t.end())))
        } else {
            bands
        };
        for (i, of_flight) in bands.into_iter().enumerate() {
            let width = nested_width(i, flights.len(), 1.2, 0.9);
            for band in of_flight {
                band.draw(pui, width, top);
            }
        }
        for (color, samples) in overlay_lines {
            pui.line(
                Line::new("", samples)
                    .color(color)
                    .width(1.5)
                    .style(LineStyle::dotted_dense()),
            );
        }
        if let Some(t) = cell.cursor_s {
            pui.vline(VLine::new("cursor", t).color(CURSOR_COLOR).width(1.0));
        }
        for &l in &limits {
            pui.hline(
                HLine::new("limit", l)
                    .color(Color32::from_rgb(200, 30, 30))
                    .style(LineStyle::dashed_loose()),
            );
        }
        let row_h = (top_with_labels - bottom) * f64::from(MARK_LINE_PX / plot_h);
        for l in labels {
            pui.vline(VLine::new("", l.t_s).color(l.color).width(1.0));
            let y = top_with_labels - row_h * l.row as f64;
            pui.text(
                Text::new(
                    "",
                    PlotPoint::new(l.t_s, y),
                    RichText::new(l.text).size(MARK_FONT).color(l.color),
                )
                .anchor(Align2::LEFT_TOP),
            );
        }
    });
    let clicked = cell.interactive && shown.response.clicked();
    let at = shown.response.interact_pointer_pos().filter(|_| clicked);
    at.map(|pos| shown.transform.value_from_position(pos).x)
}

const CURSOR_COLOR: Color32 = Color32::from_gray(20);
/// Grey at 27 % opacity (premultiplied).
const FALLBACK_FILL: Color32 = Color32::from_rgba_premultiplied(25, 25, 25, 70);
const MARK_FONT: f32 = 9.5;
const MARK_LINE_PX: f32 = 11.0;
/// Width of a marker label per character, points (an estimate at [`MARK_FONT`]).
const MARK_CHAR_PX: f32 = 5.4;

/// A marker on the time axis with its label's row.
struct MarkLabel {
    t_s: f64,
    text: String,
    color: Color32,
    row: usize,
}

/// The markers of the plot's flights, each label in the first row (from
/// the top) where it does not overlap the one before.
fn mark_labels(timelines: &[Timeline], (t0, t1): (f64, f64), width_px: f32) -> Vec<MarkLabel> {
    let mut marks: Vec<&TimeMark> = timelines.iter().flat_map(|t| &t.marks).collect();
    marks.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));
    let px_per_s = width_px as f64 / (t1 - t0).max(1e-9);
    let texts: Vec<(String, Color32)> = marks.iter().map(|m| mark_text(m)).collect();
    let spans: Vec<(f32, f32)> = marks
        .iter()
        .zip(&texts)
        .map(|(m, (t, _))| {
            let x = ((m.t_s() - t0) * px_per_s) as f32;
            (x, MARK_CHAR_PX * t.chars().count() as f32 + 4.0)
        })
        .collect();
    marks
        .iter()
        .zip(texts)
        .zip(label_rows(&spans))
        .map(|((m, (text, color)), row)| MarkLabel {
            t_s: m.t_s(),
            text,
            color,
            row,
        })
        .collect()
}

/// A marker's short label and colour: events in dark grey, a handover in
/// the colour of the controller taking over.
fn mark_text(m: &TimeMark) -> (String, Color32) {
    match m {
        TimeMark::Event { kind, .. } => {
            let text = match kind.as_str() {
                "unresponsive" => "dead",
                k => k,
            };
            (text.to_string(), Color32::from_gray(70))
        }
        TimeMark::Handover { controller, .. } => (
            format!("to {}", controller_label(controller)),
            controller_color(controller),
        ),
    }
}

/// What one controller segment of a flight draws: its samples as a line, a
/// chattering signal's per-column envelope, or compute time's percentiles.
enum Band {
    Line {
        color: Color32,
        points: Vec<[f64; 2]>,
    },
    Envelope {
        color: Color32,
        bins: Vec<Envelope>,
    },
    Percentiles {
        color: Color32,
        bins: Vec<Percentiles>,
        above: Vec<[f64; 2]>,
    },
}

/// A flight's segments, one per run of ticks by one controller, in its
/// colour, over the rows within `window` (s; all rows if `None`) and one
/// row either side.
fn bands(f: &Flight, p: &TimePlot, columns: f32, window: Option<(f64, f64)>) -> Vec<Band> {
    let shown = match window {
        Some((t0, t1)) => {
            let first = f.rows.partition_point(|r| r.t_s < t0).saturating_sub(1);
            let end = (f.rows.partition_point(|r| r.t_s <= t1) + 1).min(f.rows.len());
            first..end.max(first)
        }
        None => 0..f.rows.len(),
    };
    let whole = samples(f, shown.clone(), p.value);
    let chatters = whole.len() as f32 > columns
        && chatter(&whole, p.physical_span(&whole)).share > CHATTER_SHARE;
    let duration = whole.last().map(|l| l[0] - whole[0][0]).unwrap_or(0.0);
    controller_segments(&f.rows)
        .into_iter()
        .filter_map(|(controller, range)| {
            let range = range.start.max(shown.start)..range.end.min(shown.end);
            (!range.is_empty()).then_some((controller, range))
        })
        .map(|(controller, range)| {
            let color = controller_color(controller);
            // A line joins the next segment's first sample; compute time
            // keeps to the ticks this controller flew.
            let joined = range.start..(range.end + 1).min(shown.end);
            let points = samples(f, if p.compute { range } else { joined }, p.value);
            let seg_s = points.last().map(|l| l[0] - points[0][0]).unwrap_or(0.0);
            let seg_columns = (f64::from(columns) * seg_s / duration.max(1e-9)).ceil() as usize;
            if p.compute {
                let (bins, above) = percentile_bins(&points, COMPUTE_BIN_S);
                Band::Percentiles { color, bins, above }
            } else if chatters && points.len() > seg_columns.max(1) {
                let bins = envelope(&points, seg_columns.max(1));
                Band::Envelope { color, bins }
            } else {
                Band::Line { color, points }
            }
        })
        .collect()
}

impl Band {
    /// The values the plot's y range must hold (compute time: its bands,
    /// not the samples above them, which are drawn at the top when higher).
    fn extent(&self) -> Vec<f64> {
        match self {
            Band::Line { points, .. } => points.iter().map(|p| p[1]).collect(),
            Band::Envelope { bins, .. } => bins.iter().flat_map(|b| [b.min, b.max]).collect(),
            Band::Percentiles { bins, .. } => bins.iter().flat_map(|b| [b.p50, b.p99]).collect(),
        }
    }

    /// Draws it; samples of compute time above `top` are marked at `top`
    /// with the largest one's value.
    fn draw(self, pui: &mut PlotUi, width: f32, top: f64) {
        match self {
            Band::Line { color, points } => {
                pui.line(Line::new("", points).color(color).width(width));
            }
            Band::Envelope { color, bins } => {
                let t: Vec<f64> = bins.iter().map(|b| b.t_s).collect();
                let min: Vec<f64> = bins.iter().map(|b| b.min).collect();
                let max: Vec<f64> = bins.iter().map(|b| b.max).collect();
                pui.add(FilledArea::new("", &t, &min, &max).fill_color(color.gamma_multiply(0.3)));
                let mean: Vec<[f64; 2]> = bins.iter().map(|b| [b.t_s, b.mean]).collect();
                pui.line(Line::new("", mean).color(color).width(width));
            }
            Band::Percentiles { color, bins, above } => {
                // Steps: each bin's values hold from its first to its last sample.
                let t: Vec<f64> = bins.iter().flat_map(|b| [b.from_s, b.to_s]).collect();
                let p50: Vec<f64> = bins.iter().flat_map(|b| [b.p50; 2]).collect();
                let p99: Vec<f64> = bins.iter().flat_map(|b| [b.p99; 2]).collect();
                pui.add(FilledArea::new("", &t, &p50, &p99).fill_color(color.gamma_multiply(0.3)));
                let median: Vec<[f64; 2]> = t.iter().zip(&p50).map(|(t, v)| [*t, *v]).collect();
                pui.line(Line::new("", median).color(color).width(width));
                let (inside, outside): (Vec<[f64; 2]>, Vec<[f64; 2]>) =
                    above.into_iter().partition(|s| s[1] <= top);
                pui.points(Points::new("", inside).color(color).radius(1.8));
                if let Some(peak) = outside.iter().max_by(|a, b| a[1].total_cmp(&b[1])) {
                    pui.text(
                        Text::new(
                            "",
                            PlotPoint::new(peak[0], top),
                            RichText::new(format!("{} µs", sig(peak[1])))
                                .size(MARK_FONT)
                                .color(color),
                        )
                        .anchor(Align2::LEFT_TOP),
                    );
                    let at_top: Vec<[f64; 2]> = outside.iter().map(|s| [s[0], top]).collect();
                    pui.points(
                        Points::new("", at_top)
                            .color(color)
                            .shape(MarkerShape::Up)
                            .filled(true)
                            .radius(3.0),
                    );
                }
            }
        }
    }
}

/// Dashed references: one in black when the flights share it, else one per
/// flight in its controller's colour.
fn reference_lines(pui: &mut PlotUi, flights: &[&Flight], r: Series, shared: bool) {
    if shared {
        if let Some(longest) = flights.iter().max_by_key(|f| f.rows.len()) {
            pui.line(
                Line::new("reference", all_samples(longest, r))
                    .color(REFERENCE_COLOR)
                    .width(1.5)
                    .style(LineStyle::dashed_dense()),
            );
        }
    } else {
        for f in flights {
            let c = controller_color(&f.key.controller);
            pui.line(
                Line::new(format!("{} reference", f.key.controller), all_samples(f, r))
                    .color(c.gamma_multiply(0.8))
                    .width(1.2)
                    .style(LineStyle::dashed_dense()),
            );
        }
    }
}

/// Limits far outside the data would flatten it: show them only when the
/// data comes within a quarter of them (the title always states them).
fn shown_limits(flights: &[&Flight], p: &TimePlot) -> Vec<f64> {
    let peak = flights
        .iter()
        .flat_map(|f| f.rows.iter().map(|r| (p.value)(r).abs()))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    p.limits
        .iter()
        .copied()
        .filter(|&l| l != 0.0 && peak >= 0.25 * l.abs())
        .collect()
}

/// About this many labelled steps along y, and fewer along time: its labels
/// are wider.
const Y_LABELS: f64 = 5.0;
const T_LABELS: f64 = 4.0;

/// Grid steps of 1, 2 or 5 × 10ⁿ with about five labelled lines (egui_plot's
/// default steps by 10 and can leave a small signal with a single label).
pub(super) fn steps_125(input: egui_plot::GridInput) -> [f64; 3] {
    grid_steps(input.bounds, Y_LABELS)
}

fn time_steps(input: egui_plot::GridInput) -> [f64; 3] {
    grid_steps(input.bounds, T_LABELS)
}

/// Steps of 1, 2 or 5 × 10ⁿ giving about `labels` labelled lines: the next
/// smaller step when rounding up would leave fewer than 60 % of them.
fn grid_steps(bounds: (f64, f64), labels: f64) -> [f64; 3] {
    let range = (bounds.1 - bounds.0).abs().max(1e-12);
    let mut large = nice_step(range / labels);
    if range / large < 0.6 * labels {
        let mantissa = large / 10f64.powf(large.log10().floor());
        large *= if (mantissa - 5.0).abs() < 1e-6 {
            0.4
        } else {
            0.5
        };
    }
    [large / 10.0, large / 2.0, large]
}

/// The label of a major grid line (the largest of [`grid_steps`] for the
/// shown `range`); minor lines stay unlabelled.
fn major_label(mark: egui_plot::GridMark, range: &RangeInclusive<f64>, labels: f64) -> String {
    let [.., large] = grid_steps((*range.start(), *range.end()), labels);
    if mark.step_size < 0.99 * large {
        String::new()
    } else {
        mark_label(mark)
    }
}

/// A grid label with as many decimals as its step needs (0.025 → 3).
pub(super) fn mark_label(mark: egui_plot::GridMark) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;
    use egui_plot::GridMark;

    /// The labelled marks egui_plot would get for bounds `lo..hi`.
    fn labels(lo: f64, hi: f64) -> Vec<String> {
        let steps = grid_steps((lo, hi), Y_LABELS);
        let mut marks: Vec<GridMark> = Vec::new();
        for step_size in steps {
            let first = (lo / step_size).ceil() as i64;
            let last = (hi / step_size).floor() as i64;
            for i in first..=last {
                let value = i as f64 * step_size;
                // A value on a larger step is that step's mark (as egui_plot keeps it).
                marks.retain(|m| (m.value - value).abs() > 0.1 * steps[0]);
                marks.push(GridMark { value, step_size });
            }
        }
        marks
            .into_iter()
            .map(|m| major_label(m, &(lo..=hi), Y_LABELS))
            .filter(|l| !l.is_empty())
            .collect()
    }

    fn flight(u4_nm: impl Fn(usize) -> f64) -> Flight {
        let name = "swap/circle/lmpc";
        Flight {
            name: name.into(),
            key: crate::model::FlightKey::parse(name).unwrap(),
            kind: FlightKind::Tracking,
            rows: (0..1000)
                .map(|i| shared_types::outputs::TelemetryRow {
                    t_s: 0.01 * i as f64,
                    u4_nm: u4_nm(i),
                    controller: "lmpc".into(),
                    ..Default::default()
                })
                .collect(),
        }
    }

    #[test]
    fn a_chattering_input_is_a_band_when_it_outnumbers_the_pixel_columns() {
        let lim = InputLimits::of_vehicle();
        let u4 = &lim.torques()[2];
        let bang = flight(|i| if i % 2 == 0 { lim.u4 } else { -lim.u4 });
        match &bands(&bang, u4, 200.0, None)[..] {
            [Band::Envelope { bins, .. }] => {
                assert!(bins.len() <= 200 && bins.len() > 150, "{}", bins.len());
                assert!(bins.iter().all(|b| b.min == -lim.u4 && b.max == lim.u4));
            }
            _ => panic!("not an envelope"),
        }
        // Every sample has its own column: a line.
        assert!(matches!(
            &bands(&bang, u4, 2000.0, None)[..],
            [Band::Line { .. }]
        ));
        // Zoomed in on a tenth of it (100 samples in 200 columns): its samples.
        let zoomed = bands(&bang, u4, 200.0, Some((2.0, 3.0)));
        match &zoomed[..] {
            [Band::Line { points, .. }] => assert_eq!(points.len(), 103),
            _ => panic!("not a line"),
        }
        // A smooth input is a line however many samples it has.
        let smooth = flight(|i| 0.1 * (0.01 * i as f64).sin());
        assert!(matches!(
            &bands(&smooth, u4, 200.0, None)[..],
            [Band::Line { .. }]
        ));
    }

    #[test]
    fn minor_grid_lines_have_no_labels() {
        // 0..1: major steps of 0.2; 0.1 and 0.5 are minor marks.
        let range = 0.0..=1.0;
        let minor = GridMark {
            value: 0.1,
            step_size: 0.02,
        };
        let half = GridMark {
            value: 0.5,
            step_size: 0.1,
        };
        let major = GridMark {
            value: 0.4,
            step_size: 0.2,
        };
        assert_eq!(major_label(minor, &range, Y_LABELS), "");
        assert_eq!(major_label(half, &range, Y_LABELS), "");
        assert_eq!(major_label(major, &range, Y_LABELS), "0.4");
    }

    #[test]
    fn grid_steps_give_about_the_labels_asked_for() {
        // 1.02 / 5 rounds up to 0.5, two labels: 0.2 gives five.
        assert_eq!(grid_steps((0.0, 1.02), Y_LABELS)[2], 0.2);
        assert_eq!(grid_steps((0.0, 6.3), T_LABELS)[2], 2.0);
        // 2.5 / 5 = 0.5 exactly.
        assert_eq!(grid_steps((0.0, 2.5), Y_LABELS)[2], 0.5);
    }

    #[test]
    fn a_yaw_of_numerical_noise_gets_a_scale_not_a_lone_zero() {
        let (lo, hi) = y_bounds((0.0, 8e-7), centred(ANGLE_MIN_SPAN_RAD));
        // ±0.025 about the noise: steps of 0.01, one label each.
        assert_eq!(labels(lo, hi), ["-0.02", "-0.01", "0.00", "0.01", "0.02"]);
    }
}
