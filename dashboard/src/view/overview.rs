//! The overview page of one experiment/subject/variant: all its controllers
//! together in a 3D view (tracking), time plots and tables.

use super::plots::{PlotFrame, time_plots};
use super::scene_view::trajectory_view;
use super::tables::{attitude_table, flown_table, service_table, table_height, tracking_table};
use super::title::title;
use super::{ViewState, first_or_say, sig, triple, triple_opt, variant_label, xyz};
use crate::model::quantities::{controller_shares, max3};
use crate::model::{DashboardModel, Flight, FlightKind};
use egui::{Align, Layout, Ui, vec2};

pub(super) fn page(ui: &mut Ui, model: &DashboardModel, group: &str, state: &mut ViewState) {
    let flights = model.group(group);
    let Some(first) = first_or_say(ui, &flights, group) else {
        return;
    };
    let kind = first.kind;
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
        &key_numbers(model, &flights, kind),
        kind == FlightKind::Tracking,
    );

    // Three tables below (metrics, who flew, compute), one row per flight each.
    let table_h = OVERVIEW_TABLES as f32 * table_height(flights.len()) + 28.0;
    let avail = ui.available_size();
    let top_h = avail.y - table_h - 8.0;
    ui.horizontal_top(|ui| {
        let mut plots_w = avail.x;
        if kind == FlightKind::Tracking {
            let scene_w = (top_h * 1.1).min(avail.x * 0.42);
            plots_w -= scene_w + 8.0;
            let size = vec2(scene_w, top_h);
            let key = format!("overview/{group}");
            trajectory_view(ui, state, &key, size, model.revision(), &flights);
        }
        ui.allocate_ui_with_layout(vec2(plots_w, top_h), Layout::top_down(Align::Min), |ui| {
            let size = vec2(plots_w, top_h);
            let overlay = state
                .overlay
                .as_ref()
                .map(|o| (o.name.as_str(), o.flights(&flights)));
            let frame = PlotFrame {
                size,
                interactive: state.interactive,
                cursor_s: state.cursor_s,
                overlay: overlay.as_ref().map(|(name, f)| (*name, &f[..])),
                hidden: &state.hidden_plots,
            };
            let read = time_plots(ui, model, &flights, kind, frame, group);
            state.readouts = read.readouts;
            state.clicked_s = read.clicked_s;
            state.overlaid = overlay
                .iter()
                .flat_map(|(_, f)| f.iter().map(|f| f.name.clone()))
                .collect();
        });
    });
    ui.add_space(6.0);
    match kind {
        FlightKind::Tracking => tracking_table(ui, model, &flights, false),
        FlightKind::Attitude => attitude_table(ui, model, &flights, false),
    }
    ui.add_space(4.0);
    flown_table(ui, &flights, false);
    ui.add_space(4.0);
    service_table(ui, model, &flights, false);
}

/// The tables under an overview page's plots.
pub(super) const OVERVIEW_TABLES: usize = 3;

/// Per controller, the numbers that sum its flight up (a live flight's tick
/// count); then every other controller that flew a flight and its share.
fn key_numbers(
    model: &DashboardModel,
    flights: &[&Flight],
    kind: FlightKind,
) -> Vec<(String, String)> {
    flights
        .iter()
        .flat_map(|f| {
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
            let others = controller_shares(f.rows.iter())
                .into_iter()
                .filter(|(c, _)| *c != f.key.controller)
                .map(|(c, share)| (c, format!("flew {} % of the ticks", sig(100.0 * share))));
            std::iter::once((f.key.controller.clone(), text)).chain(others)
        })
        .collect()
}
