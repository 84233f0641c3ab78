//! The metric tables under each page (egui_extras): tracking or attitude
//! metrics beside the thesis's figures, and compute time per service.

use super::plots::InputLimits;
use super::{
    ITEM_SPACING, controller_color, controller_label, services, sig, triple, triple_opt,
    variant_label, xyz,
};
use crate::model::quantities::{controller_shares, increment_rms, torque_chatter_per_s};
use crate::model::{DashboardModel, Flight};
use egui::{Align, Color32, Layout, RichText, Ui};
use egui_extras::{Column, TableBuilder};
use shared_types::outputs::{AttitudeMetrics, TrackingMetrics};
use shared_types::{ControllerKind, thesis};

/// Height of a captioned table of `rows` rows (see [`table`]).
pub(super) fn table_height(rows: usize) -> f32 {
    let gap = ITEM_SPACING.y;
    CAPTION_H + gap + HEADER_H + gap + rows as f32 * (ROW_H + gap) + 6.0
}

const CAPTION_H: f32 = 20.0;
const HEADER_H: f32 = 18.0;
const ROW_H: f32 = 17.0;

/// One table cell: text, and a colour when it should stand out.
pub(super) struct Cell(pub(super) String, pub(super) Option<Color32>);

impl<T: Into<String>> From<T> for Cell {
    fn from(s: T) -> Self {
        Cell(s.into(), None)
    }
}

pub(super) fn table(ui: &mut Ui, id: &str, headers: &[&str], rows: Vec<Vec<Cell>>) {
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

pub(super) fn caption(ui: &mut Ui, title: &str, note: &str) {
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

pub(super) fn controller_cell(controller: &str) -> Cell {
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

pub(super) fn tracking_table(
    ui: &mut Ui,
    model: &DashboardModel,
    flights: &[&Flight],
    with_path: bool,
) {
    caption(
        ui,
        "Tracking",
        "ours in metres; thesis Tables 5.15–5.17 in its \"%\", which has no stated base (compare the ordering only; \
         without disturbance). Triples are x / y / z; ff: the path's velocity and acceleration fed forward to the position loop.",
    );
    let subject = with_path.then_some("path");
    metric_table(ui, "tracking", subject, &TRACKING_COLUMNS, flights, |f| {
        model.tracking(&f.name).map(tracking_cells)
    });
}

const TRACKING_COLUMNS: [&str; 10] = [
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
];

/// A table of one row per flight: its subject (path or test) when `subject`
/// names that column, the controller, then `columns`.
fn metric_table(
    ui: &mut Ui,
    id: &str,
    subject: Option<&str>,
    columns: &[&str],
    flights: &[&Flight],
    metric_cells: impl Fn(&Flight) -> Option<Vec<Cell>>,
) {
    let mut headers = vec![];
    headers.extend(subject);
    headers.push("controller");
    headers.extend(columns);
    let rows = flight_rows(flights, subject.is_some(), metric_cells);
    table(ui, id, &headers, rows);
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
            let mut cells = lead_cells(f, with_subject);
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
        .filter(|_| quadmpc_metrics::findings::compares_with_thesis(m))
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

pub(super) fn attitude_table(
    ui: &mut Ui,
    model: &DashboardModel,
    flights: &[&Flight],
    with_test: bool,
) {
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
    let subject = with_test.then_some("test");
    metric_table(ui, "attitude", subject, &ATTITUDE_COLUMNS, flights, |f| {
        model.attitude(&f.name).map(attitude_cells)
    });
}

const ATTITUDE_COLUMNS: [&str; 8] = [
    "Ts, Np, Nc",
    "overshoot [%] (thesis)",
    "settling 2 % [s] (thesis)",
    "RMSE [rad]",
    "|∫U dt| U2/U3/U4 [N·m·s] (thesis)",
    "∫|U|dt [N·m·s]",
    "solve [µs] median/p99/max",
    "status",
];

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
pub(super) fn service_table(
    ui: &mut Ui,
    model: &DashboardModel,
    flights: &[&Flight],
    with_subject: bool,
) {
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
    headers.extend(services());
    headers.extend(["ticks / wall s", "outside services"]);
    let rows = flights
        .iter()
        .map(|f| service_row(model, f, with_subject))
        .collect();
    table(ui, "services", &headers, rows);
}

/// The cells a flight's row starts with: its path or test, and its controller.
fn lead_cells(f: &Flight, with_subject: bool) -> Vec<Cell> {
    let mut cells: Vec<Cell> = Vec::new();
    if with_subject {
        cells.push(f.key.subject.clone().into());
    }
    cells.push(controller_cell(&f.key.controller));
    cells
}

/// A flight's compute per service, the loop's rate and the share outside the services.
fn service_row(model: &DashboardModel, f: &Flight, with_subject: bool) -> Vec<Cell> {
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
    for svc in services() {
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
}

/// Who flew each flight (share of its ticks by the controller flying them)
/// and how its torques chattered: sign changes of the tick-to-tick
/// increment by more than a tenth of the limit range per second, and the RMS
/// of that increment.
pub(super) fn flown_table(ui: &mut Ui, flights: &[&Flight], with_subject: bool) {
    caption(
        ui,
        "Who flew, input chatter",
        "share of ticks by the controller flying them; chatter: sign changes of a torque's tick-to-tick \
         increment with a jump over 10 % of its limit range, per second; RMS of that increment",
    );
    let mut headers = vec![];
    if with_subject {
        headers.push("path / test");
    }
    headers.extend([
        "controller",
        "flown by [% of ticks]",
        "chatter U2/U3/U4 [switches/s]",
        "RMS ΔU per tick U1 [N] / U2..U4 [N·m]",
    ]);
    let lim = InputLimits::of_vehicle();
    let rows = flights
        .iter()
        .map(|f| {
            let mut cells = lead_cells(f, with_subject);
            let shares = controller_shares(f.rows.iter())
                .into_iter()
                .map(|(c, share)| format!("{} {}", controller_label(&c), sig(100.0 * share)))
                .collect::<Vec<_>>()
                .join(", ");
            cells.push(shares.into());
            let samples = |s: fn(&shared_types::outputs::TelemetryRow) -> f64| {
                f.rows.iter().map(|r| [r.t_s, s(r)]).collect::<Vec<_>>()
            };
            cells.push(triple(torque_chatter_per_s(&f.rows, [lim.u2, lim.u3, lim.u4])).into());
            let rms = |s| increment_rms(&samples(s).iter().map(|p| p[1]).collect::<Vec<_>>());
            cells.push(
                format!(
                    "{} / {}",
                    sig(rms(|r| r.u1_n)),
                    triple([rms(|r| r.u2_nm), rms(|r| r.u3_nm), rms(|r| r.u4_nm)])
                )
                .into(),
            );
            cells
        })
        .collect();
    table(ui, "flown", &headers, rows);
}
