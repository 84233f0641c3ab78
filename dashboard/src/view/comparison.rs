//! The comparison page of one experiment family: every flight side by side,
//! as 3D views and bar charts beside the thesis's figures, then the tables.

use super::bars::Bars;
use super::scene_view::trajectory_view;
use super::tables::{attitude_table, service_table, tracking_table};
use super::title::title;
use super::{CHART_H, COMPARISON_SCENE_H, ViewState, first_or_say};
use super::{controller_color, controller_label, sig, variant_label};
use crate::model::quantities::{controller_shares, mean, norm, unique};
use crate::model::{DashboardModel, Flight, FlightKind};
use egui::{RichText, Ui, Vec2, vec2};
use shared_types::outputs::{AttitudeMetrics, Rpy};
use shared_types::{ControllerKind, thesis};

/// The flights of one experiment family and the controllers that flew them.
struct Family<'a> {
    model: &'a DashboardModel,
    experiment: &'a str,
    flights: Vec<&'a Flight>,
    /// In the order they first flew.
    controllers: Vec<String>,
}

pub(super) fn page(ui: &mut Ui, model: &DashboardModel, experiment: &str, state: &mut ViewState) {
    let flights = model.experiment(experiment);
    let Some(first) = first_or_say(ui, &flights, experiment) else {
        return;
    };
    let kind = first.kind;
    let controllers = unique(flights.iter().map(|f| f.key.controller.clone()));
    let family = Family {
        model,
        experiment,
        flights,
        controllers,
    };
    let headline = match kind {
        FlightKind::Tracking => format!("{experiment}: controllers compared on every path"),
        FlightKind::Attitude => format!("{experiment}: attitude controllers compared"),
    };
    title(
        ui,
        model,
        &headline,
        &family.key_numbers(kind),
        kind == FlightKind::Tracking,
    );
    match kind {
        FlightKind::Tracking => family.tracking(ui, state),
        FlightKind::Attitude => family.attitude(ui, state),
    }
}

impl Family<'_> {
    /// Per controller: the mean RMSE norm of its flights, or its worst p99
    /// solve time; then each controller that only flew after a swap or as
    /// the fallback, and its share of all the family's ticks.
    fn key_numbers(&self, kind: FlightKind) -> Vec<(String, String)> {
        let model = self.model;
        let rows = self.flights.iter().flat_map(|f| &f.rows);
        let others: Vec<(String, String)> = controller_shares(rows)
            .into_iter()
            .filter(|(c, _)| !self.controllers.contains(c))
            .map(|(c, share)| (c, format!("flew {} % of the ticks", sig(100.0 * share))))
            .collect();
        self.controllers
            .iter()
            .map(|c| {
                let of_c = self.flights.iter().filter(|f| &f.key.controller == c);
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
            .chain(others)
            .collect()
    }

    fn tracking(&self, ui: &mut Ui, state: &mut ViewState) {
        let width = ui.available_width();
        let paths = unique(self.flights.iter().map(|f| f.key.subject.clone()));
        let variants = unique(self.flights.iter().map(|f| f.key.variant.clone()));
        self.path_scenes(ui, state, width, &paths, &variants[0]);
        ui.add_space(4.0);
        ui.horizontal_top(|ui| {
            let n = variants.len() as f32 + 1.0;
            let w = (width - 8.0 * n) / n;
            for variant in &variants {
                self.rmse_chart(ui, &paths, variant, vec2(w, CHART_H), state.interactive);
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
                        self.rmse_ordering(ui, path, variant);
                    }
                }
            });
        });
        ui.add_space(4.0);
        tracking_table(ui, self.model, &self.flights, true);
        ui.add_space(4.0);
        service_table(ui, self.model, &self.flights, true);
    }

    /// One 3D view per path, for one variant (the first: usually no disturbance).
    fn path_scenes(
        &self,
        ui: &mut Ui,
        state: &mut ViewState,
        width: f32,
        paths: &[String],
        variant: &str,
    ) {
        let n = paths.len().max(1) as f32;
        let scene_w = ((width - 8.0 * (n - 1.0)) / n).min(COMPARISON_SCENE_H * 1.8);
        ui.horizontal_top(|ui| {
            for path in paths {
                let of_path: Vec<&Flight> = self
                    .flights
                    .iter()
                    .copied()
                    .filter(|f| &f.key.subject == path && f.key.variant == variant)
                    .collect();
                ui.vertical(|ui| {
                    ui.label(
                        RichText::new(format!("{path}{}", variant_label(variant)))
                            .strong()
                            .size(13.0),
                    );
                    let key = format!("comparison/{}/{path}", self.experiment);
                    let size = vec2(scene_w, COMPARISON_SCENE_H - 18.0);
                    trajectory_view(ui, state, &key, size, self.model.revision(), &of_path);
                });
            }
        });
    }

    /// RMSE norm per path and controller, for one variant.
    fn rmse_chart(
        &self,
        ui: &mut Ui,
        paths: &[String],
        variant: &String,
        size: Vec2,
        interactive: bool,
    ) {
        let title = format!("RMSE, norm of x, y, z [m]{}", variant_label(variant));
        self.bars(&title, variant, paths, size, interactive).show(
            ui,
            |path, c| {
                self.flights
                    .iter()
                    .find(|f| {
                        &f.key.subject == path
                            && &f.key.controller == c
                            && &f.key.variant == variant
                    })
                    .and_then(|f| self.model.tracking(&f.name))
                    .map(|m| norm(m.rmse_m))
            },
            |_, _| None,
        );
    }

    /// The controllers of one path and variant from the smallest RMSE norm up.
    fn rmse_ordering(&self, ui: &mut Ui, path: &str, variant: &str) {
        let mut ranked: Vec<(String, f64)> = self
            .flights
            .iter()
            .filter(|f| f.key.subject == path && f.key.variant == variant)
            .filter_map(|f| {
                self.model
                    .tracking(&f.name)
                    .map(|m| (f.key.controller.clone(), norm(m.rmse_m)))
            })
            .collect();
        ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
        ui.horizontal(|ui| {
            ui.label(RichText::new(format!("{path}{}:", variant_label(variant))).size(12.0));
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

    fn attitude(&self, ui: &mut Ui, state: &mut ViewState) {
        let width = ui.available_width();
        let tests = unique(self.flights.iter().map(|f| f.key.subject.clone()));
        ui.horizontal_top(|ui| {
            let n = 2.0 + tests.len() as f32;
            let w = (width - 8.0 * n) / n;
            let size = vec2(w, CHART_H + 50.0);
            self.step_charts(ui, size, state.interactive);
            let inputs = ["U2".to_string(), "U3".to_string(), "U4".to_string()];
            for test in &tests {
                let title = format!("{test}: ∫|U|dt [N·m·s]");
                self.bars(&title, test, &inputs, size, state.interactive)
                    .show(
                        ui,
                        |axis, c| {
                            self.attitude_metrics(test, c).map(|m| match axis.as_str() {
                                "U2" => m.effort_abs.u2,
                                "U3" => m.effort_abs.u3,
                                _ => m.effort_abs.u4,
                            })
                        },
                        |_, _| None,
                    );
            }
        });
        ui.add_space(6.0);
        attitude_table(ui, self.model, &self.flights, true);
        ui.add_space(4.0);
        service_table(ui, self.model, &self.flights, true);
    }

    /// Overshoot and settling of the step test per axis, beside the thesis's.
    fn step_charts(&self, ui: &mut Ui, size: Vec2, interactive: bool) {
        let axes = ["roll".to_string(), "pitch".to_string(), "yaw".to_string()];
        let thesis_step =
            |c: &String| ControllerKind::from_name(c).and_then(thesis::step_transient);
        let t = thesis::ATTITUDE_SETTINGS;
        let light = format!("light: thesis at Ts {} s, Np {}, Nc {}", t.ts_s, t.np, t.nc);
        let title = format!("step overshoot [%] ({light})");
        self.bars(&title, "overshoot", &axes, size, interactive)
            .show(
                ui,
                |axis, c| {
                    self.attitude_metrics("step", c)
                        .map(|m| pick(axis, m.overshoot_pct))
                },
                |axis, c| thesis_step(c).map(|t| pick(axis, t.overshoot_pct)),
            );
        let title = "step settling time, 2 % [s] (none: never settled)";
        self.bars(title, "settling", &axes, size, interactive).show(
            ui,
            |axis, c| {
                self.attitude_metrics("step", c)
                    .and_then(|m| pick(axis, m.settling_s))
            },
            |axis, c| thesis_step(c).map(|t| pick(axis, t.settling_s)),
        );
    }

    /// A bar chart of this family's controllers; `id` tells it from the page's others.
    fn bars<'b>(
        &'b self,
        title: &'b str,
        id: &'b str,
        groups: &'b [String],
        size: Vec2,
        interactive: bool,
    ) -> Bars<'b> {
        Bars {
            title,
            id: (self.experiment, id),
            groups,
            controllers: &self.controllers,
            size,
            interactive,
        }
    }

    fn attitude_metrics(&self, test: &str, controller: &str) -> Option<&AttitudeMetrics> {
        self.flights
            .iter()
            .find(|f| f.key.subject == test && f.key.controller == controller)
            .and_then(|f| self.model.attitude(&f.name))
    }
}

/// The roll, pitch or yaw value of a triple, by the axis's name.
fn pick<T>(axis: &str, v: Rpy<T>) -> T {
    match axis {
        "roll" => v.roll,
        "pitch" => v.pitch,
        _ => v.yaw,
    }
}
