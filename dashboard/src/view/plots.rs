//! Time plots of an overview page (egui_plot), and the axis steps and labels
//! the bar charts share with them.

use super::{controller_color, sig};
use crate::model::quantities::{Series, attitude_error, tracking_error};
use crate::model::{Flight, FlightKind};
use crate::render::{REFERENCE_COLOR, nested_width, nice_step};
use egui::{Color32, RichText, Ui, Vec2, vec2};
use egui_plot::{HLine, Line, LineStyle, Plot, PlotPoints, PlotUi};
use shared_types::VehicleParams;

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

    /// A plot of one input with its actuator limits `lo` and `hi` stated in the title.
    fn input(title: &str, s: Series, hi: f64, lo: f64) -> Self {
        let range = if lo == -hi {
            format!("limit ±{}", sig(hi))
        } else {
            format!("limits {} to {}", sig(lo), sig(hi))
        };
        Self::new(format!("{title}, {range}"), s).limits(&[lo, hi])
    }
}

/// The actuator limits of the thesis vehicle.
struct InputLimits {
    u1: f64,
    u2: f64,
    u3: f64,
    u4: f64,
}

impl InputLimits {
    fn of_vehicle() -> Self {
        let v = VehicleParams::default();
        let [u2, u3, u4] = v.torque_limits_nm();
        Self {
            u1: v.max_thrust_n(),
            u2,
            u3,
            u4,
        }
    }

    fn torques(&self) -> Vec<TimePlot> {
        vec![
            TimePlot::input("U2 roll torque [N·m]", |r| r.u2_nm, self.u2, -self.u2),
            TimePlot::input("U3 pitch torque [N·m]", |r| r.u3_nm, self.u3, -self.u3),
            TimePlot::input("U4 yaw torque [N·m]", |r| r.u4_nm, self.u4, -self.u4),
        ]
    }
}

/// Roll, pitch and yaw, each against its own commanded value.
fn attitude_angles() -> Vec<TimePlot> {
    vec![
        TimePlot::new("roll φ [rad]", |r| r.roll_rad).own_ref(|r| r.cmd_roll_rad),
        TimePlot::new("pitch θ [rad]", |r| r.pitch_rad).own_ref(|r| r.cmd_pitch_rad),
        TimePlot::new("yaw ψ [rad]", |r| r.yaw_rad).own_ref(|r| r.cmd_yaw_rad),
    ]
}

/// Rows of plots: position, attitude and compute, inputs.
fn tracking_plots(lim: &InputLimits) -> Vec<Vec<TimePlot>> {
    let mut attitude = attitude_angles();
    attitude.push(TimePlot::new("attitude-mpc compute [µs]", |r| {
        r.attitude_mpc_us
    }));
    let mut inputs = vec![TimePlot::input("U1 thrust [N]", |r| r.u1_n, lim.u1, 0.0)];
    inputs.extend(lim.torques());
    vec![
        vec![
            TimePlot::new("x [m]", |r| r.x_m).shared_ref(|r| r.ref_x_m),
            TimePlot::new("y [m]", |r| r.y_m).shared_ref(|r| r.ref_y_m),
            TimePlot::new("z [m]", |r| r.z_m).shared_ref(|r| r.ref_z_m),
            TimePlot::new("tracking error |p_ref − p| [m]", tracking_error),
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
            TimePlot::new("attitude error |η_ref − η| [rad]", attitude_error),
            TimePlot::new("solver iterations", |r| f64::from(r.solver_iterations)),
            TimePlot::new("attitude-mpc compute [µs]", |r| r.attitude_mpc_us),
        ],
    ]
}

/// The time plots of an overview page in a grid that fills `size`; only the
/// bottom row labels its time axis.
pub(super) fn time_plots(
    ui: &mut Ui,
    flights: &[&Flight],
    kind: FlightKind,
    size: Vec2,
    interactive: bool,
    id: &str,
) {
    let lim = InputLimits::of_vehicle();
    let rows = match kind {
        FlightKind::Tracking => tracking_plots(&lim),
        FlightKind::Attitude => attitude_plots(&lim),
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
                        let size = vec2(cell_w, h);
                        time_plot(ui, (id, ri, ci), &p, flights, size, last, interactive);
                    });
                }
                ui.end_row();
            }
        });
}

/// The settings every plot of the dashboard shares: no hover read-out, pan
/// and zoom only when interactive, y steps of 1, 2 or 5.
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
        .y_axis_min_width(44.0)
        .y_grid_spacer(egui_plot::uniform_grid_spacer(steps_125))
        .y_axis_formatter(|mark, _| mark_label(mark))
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

fn series(f: &Flight, s: Series) -> PlotPoints<'static> {
    f.rows
        .iter()
        .map(|r| [r.t_s, s(r)])
        .filter(|q| q[1].is_finite())
        .collect()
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
    let mut plot = plot_frame(id, size, interactive)
        .allow_double_click_reset(interactive)
        .x_grid_spacer(egui_plot::uniform_grid_spacer(time_steps))
        .x_axis_formatter(|mark, _| mark_label(mark));
    if t_label {
        plot = plot.x_axis_label("t [s]");
    }
    plot.show(ui, |pui: &mut PlotUi| {
        if let Some((r, shared)) = p.reference {
            reference_lines(pui, flights, r, shared);
        }
        for (i, f) in flights.iter().enumerate() {
            pui.line(
                Line::new(f.key.controller.clone(), series(f, p.value))
                    .color(controller_color(&f.key.controller))
                    .width(nested_width(i, flights.len(), 1.2, 0.9)),
            );
        }
        limit_lines(pui, flights, p);
    });
}

/// Dashed references: one in black when the flights share it, else one per
/// flight in its controller's colour.
fn reference_lines(pui: &mut PlotUi, flights: &[&Flight], r: Series, shared: bool) {
    if shared {
        if let Some(longest) = flights.iter().max_by_key(|f| f.rows.len()) {
            pui.line(
                Line::new("reference", series(longest, r))
                    .color(REFERENCE_COLOR)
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

/// Limits far outside the data would flatten it: show them only when the
/// data comes within a quarter of them (the title always states them).
fn limit_lines(pui: &mut PlotUi, flights: &[&Flight], p: &TimePlot) {
    let peak = flights
        .iter()
        .flat_map(|f| f.rows.iter().map(|r| (p.value)(r).abs()))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    for &l in &p.limits {
        if l != 0.0 && peak >= 0.25 * l.abs() {
            pui.hline(
                HLine::new("limit", l)
                    .color(Color32::from_rgb(200, 30, 30))
                    .style(LineStyle::dashed_loose()),
            );
        }
    }
}

/// Grid steps of 1, 2 or 5 × 10ⁿ with about five labelled lines (egui_plot's
/// default steps by 10 and can leave a small signal with a single label).
pub(super) fn steps_125(input: egui_plot::GridInput) -> [f64; 3] {
    grid_steps(input, 5.0)
}

/// Fewer labelled steps along time: its labels are wider.
fn time_steps(input: egui_plot::GridInput) -> [f64; 3] {
    grid_steps(input, 3.0)
}

fn grid_steps(input: egui_plot::GridInput, labels: f64) -> [f64; 3] {
    let range = (input.bounds.1 - input.bounds.0).abs().max(1e-12);
    let large = nice_step(range / labels);
    [large / 10.0, large / 2.0, large]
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
