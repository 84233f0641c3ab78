//! The page of a sweep (`quadmpc sweep`): its identity, then per case the
//! RMSE of each controller as a box plot and an empirical CDF, the paired
//! differences with their intervals and verdicts, the failure map over the
//! two swept parameters, and a table of each controller's statistics.

use super::plots::{category_label, category_marks, mark_label, plot_frame, steps_125};
use super::tables::{Cell, caption, controller_cell, table, table_height};
use super::{CHART_H, ITEM_SPACING, controller_color, controller_label, sig};
use crate::model::sweep::{CaseView, ControllerView, MapAxes, SweepModel, cdf_steps};
use egui::{Color32, RichText, Stroke, Ui, Vec2, vec2};
use egui_plot::{
    BoxElem, BoxPlot, BoxSpread, Corner, Legend, Line, MarkerShape, Plot, PlotPoints, Points, VLine,
};
use quadmpc_metrics::format::{self, MISSING};
use shared_types::sweep::{Comparison, ControllerSummary, Stat, SweepSummary};

/// Failed flights on the map, failure counts in the table.
const FAILED_COLOR: Color32 = Color32::from_rgb(210, 30, 30);
/// Differences that are significant after Holm's correction.
const SIGNIFICANT_COLOR: Color32 = Color32::from_rgb(200, 40, 40);
const TITLE_H: f32 = 48.0;
const HEADING_H: f32 = 30.0;
const LINE_H: f32 = 17.0;
const MAP_H: f32 = 210.0;
const MAP_MAX_W: f32 = 480.0;
const GAP: f32 = 8.0;

pub(super) fn page(ui: &mut Ui, model: &SweepModel, interactive: bool) {
    title(ui, &model.summary);
    if model.cases.is_empty() {
        ui.label("the sweep has no cases");
    }
    for case in &model.cases {
        case_section(ui, case, interactive);
    }
}

/// Height (points) the page needs: the title and every case stacked.
pub(super) fn page_height(model: &SweepModel) -> f32 {
    let margins = 2.0 * 10.0 + 20.0;
    TITLE_H + model.cases.iter().map(case_height).sum::<f32>() + margins
}

fn case_height(case: &CaseView) -> f32 {
    let verdicts = (case.differences.len() + case.failure_tests.len()) as f32;
    let map = match case.axes {
        MapAxes::Constant => LINE_H,
        _ => MAP_H,
    };
    HEADING_H
        + CHART_H
        + verdicts * (LINE_H + ITEM_SPACING.y)
        + map
        + table_height(case.controllers.len())
        + 8.0 * ITEM_SPACING.y
}

fn title(ui: &mut Ui, summary: &SweepSummary) {
    ui.horizontal(|ui| {
        ui.heading(
            RichText::new(format!("{}: Monte-Carlo sweep", summary.scenario))
                .strong()
                .color(Color32::BLACK),
        );
        ui.add_space(16.0);
        ui.label(RichText::new(identity(summary)).color(Color32::DARK_GRAY));
    });
    let draws = if summary.draws.is_empty() {
        "nothing drawn".to_string()
    } else {
        format!("draws: {}", summary.draws.join("; "))
    };
    ui.label(RichText::new(draws).color(Color32::DARK_GRAY));
}

/// "8 of 10 samples flown · seed 7 · in-process · …".
fn identity(s: &SweepSummary) -> String {
    let mut parts = vec![
        format!("{} of {} samples flown", s.samples_flown, s.samples),
        format!("seed {}", s.seed),
        s.mode.clone(),
    ];
    if let Some(shard) = s.shard {
        parts.push(format!("shard {} of {}", shard.index, shard.count));
    }
    if !s.random {
        parts.push(format!(
            "deterministic (practical threshold {} %)",
            sig(s.practical_threshold_pct)
        ));
    }
    parts.push(format!("wall {} s", sig(s.wall_s)));
    if !s.complete {
        parts.push("INCOMPLETE".to_string());
    }
    parts.join(" · ")
}

fn case_section(ui: &mut Ui, case: &CaseView, interactive: bool) {
    ui.separator();
    ui.label(
        RichText::new(format!("{}   (RMSE in {})", case.case, case.unit))
            .strong()
            .size(16.0)
            .color(Color32::BLACK),
    );
    let width = ui.available_width();
    let size = vec2((width - 2.0 * GAP) / 3.0, CHART_H);
    ui.horizontal_top(|ui| {
        rmse_box_plot(ui, case, size, interactive);
        rmse_cdf(ui, case, size, interactive);
        differences(ui, case, size, interactive);
    });
    verdicts(ui, case);
    failure_maps(ui, case, width, interactive);
    controller_table(ui, case);
}

/// A titled plot of `size` in all.
fn chart(ui: &mut Ui, title: &str, size: Vec2, plot: impl FnOnce(&mut Ui, Vec2)) {
    ui.vertical(|ui| {
        ui.set_width(size.x);
        ui.label(RichText::new(title).strong().size(13.0));
        plot(ui, vec2(size.x, size.y - 20.0));
    });
}

/// `plot_frame` with the grid and labels of a value axis along x too.
fn value_plot(id: (&str, &str), size: Vec2, interactive: bool) -> Plot<'static> {
    plot_frame((id.0.to_string(), id.1.to_string()), size, interactive)
        .x_grid_spacer(egui_plot::uniform_grid_spacer(steps_125))
        .x_axis_formatter(|mark, _| mark_label(mark))
}

fn points(xy: impl Iterator<Item = [f64; 2]>) -> PlotPoints<'static> {
    xy.collect()
}

fn rmse_box_plot(ui: &mut Ui, case: &CaseView, size: Vec2, interactive: bool) {
    let names: Vec<String> = case
        .controllers
        .iter()
        .map(|c| controller_label(&c.summary.controller))
        .collect();
    let n = names.len();
    chart(ui, "RMSE of the finished flights", size, |ui, size| {
        plot_frame((case.case.clone(), "box"), size, interactive)
            .y_axis_label(format!("RMSE [{}]", case.unit))
            .x_grid_spacer(category_marks(n))
            .x_axis_formatter(move |mark, _| category_label(&names, mark))
            .include_x(-0.6)
            .include_x(n as f64 - 0.4)
            .show(ui, |pui| {
                for (i, c) in case.controllers.iter().enumerate() {
                    let Some(b) = &c.rmse_box else { continue };
                    let color = controller_color(&c.summary.controller);
                    let x = i as f64;
                    let spread = BoxSpread::new(b.whisker_lo, b.q1, b.median, b.q3, b.whisker_hi);
                    let elem = BoxElem::new(x, spread)
                        .fill(color.gamma_multiply(0.25))
                        .stroke(Stroke::new(1.5, color))
                        .box_width(0.5)
                        .whisker_width(0.25);
                    let label = controller_label(&c.summary.controller);
                    pui.box_plot(BoxPlot::new(label.clone(), vec![elem]).color(color));
                    pui.points(
                        Points::new(label, points(b.outliers.iter().map(|&v| [x, v])))
                            .color(color)
                            .radius(3.0)
                            .filled(false),
                    );
                }
            });
    });
}

fn rmse_cdf(ui: &mut Ui, case: &CaseView, size: Vec2, interactive: bool) {
    let title = "Empirical CDF of RMSE (a failed flight counts as worse than any)";
    chart(ui, title, size, |ui, size| {
        value_plot((&case.case, "cdf"), size, interactive)
            .x_axis_label(format!("RMSE [{}]", case.unit))
            .y_axis_label("share of flights ≤ x")
            .include_y(0.0)
            .include_y(1.0)
            .legend(Legend::default().position(Corner::RightBottom))
            .show(ui, |pui| {
                for c in &case.controllers {
                    pui.line(
                        Line::new(
                            controller_label(&c.summary.controller),
                            cdf_steps(&c.rmse_sorted, c.flights),
                        )
                        .color(controller_color(&c.summary.controller))
                        .width(1.6)
                        // Steps, not a dense signal to draw as a band.
                        .allow_band(false),
                    );
                }
            });
    });
}

/// "lmpc − nmpc, RMSE".
fn difference_label(d: &Comparison) -> String {
    let metric = match d.metric.as_str() {
        "rmse" => "RMSE",
        "max_err" => "max |e|",
        "failures" => "failure rate",
        other => other,
    };
    format!("{} − {}, {metric}", d.a, d.b)
}

fn differences(ui: &mut Ui, case: &CaseView, size: Vec2, interactive: bool) {
    let n = case.differences.len();
    // The first comparison on top.
    let y_of = move |j: usize| (n - 1 - j) as f64;
    let mut names: Vec<String> = case.differences.iter().map(difference_label).collect();
    names.reverse();
    let title = "Paired a − b: mean and 95 % interval (red: significant after Holm)";
    chart(ui, title, size, |ui, size| {
        value_plot((&case.case, "differences"), size, interactive)
            .x_axis_label(format!("a − b [{}]", case.unit))
            .y_grid_spacer(category_marks(n))
            .y_axis_formatter(move |mark, _| category_label(&names, mark))
            .y_axis_min_width(120.0)
            .include_y(-0.5)
            .include_y(n as f64 - 0.5)
            .include_x(0.0)
            .show(ui, |pui| {
                pui.vline(VLine::new("0", 0.0).color(Color32::BLACK).width(1.0));
                for (j, d) in case.differences.iter().enumerate() {
                    let (color, width) = match d.significant {
                        true => (SIGNIFICANT_COLOR, 3.0),
                        false => (Color32::from_gray(110), 1.5),
                    };
                    let y = y_of(j);
                    if let Some([lo, hi]) = d.ci95 {
                        pui.line(
                            Line::new(difference_label(d), vec![[lo, y], [hi, y]])
                                .color(color)
                                .width(width),
                        );
                    }
                    pui.points(
                        Points::new(difference_label(d), vec![[d.mean_diff, y]])
                            .color(color)
                            .radius(4.0)
                            .filled(true),
                    );
                }
            });
    });
}

/// One line per comparison of the case: what was tested and the verdict.
fn verdicts(ui: &mut Ui, case: &CaseView) {
    for d in case.differences.iter().chain(&case.failure_tests) {
        let mut test = format!("{}, n = {}", d.test, d.n);
        if let Some([only_a, only_b]) = d.discordant {
            test.push_str(&format!(
                ", only {} failed {only_a}, only {} {only_b}",
                d.a, d.b
            ));
        }
        if let (Some(p), Some(p_holm)) = (d.p_value, d.p_holm) {
            test.push_str(&format!(", p = {} (Holm {})", sig(p), sig(p_holm)));
        }
        let color = match d.significant {
            true => SIGNIFICANT_COLOR,
            false => Color32::DARK_GRAY,
        };
        let text = format!("{} ({test}): {}", difference_label(d), d.verdict);
        ui.label(RichText::new(text).size(12.0).color(color));
    }
}

fn failure_maps(ui: &mut Ui, case: &CaseView, width: f32, interactive: bool) {
    let (x_label, y_label) = match &case.axes {
        MapAxes::Two(x, y) => (x.name, y.name),
        MapAxes::One(y) => ("sample", y.name),
        MapAxes::Constant => {
            ui.label("No failure map: no drawn parameter varies in this case.");
            return;
        }
    };
    let n = case.controllers.len().max(1) as f32;
    let size = vec2(((width - GAP * (n - 1.0)) / n).min(MAP_MAX_W), MAP_H);
    ui.horizontal_top(|ui| {
        for c in &case.controllers {
            let title = format!(
                "{}: {} of {} failed (red ×)",
                controller_label(&c.summary.controller),
                c.summary.failures,
                c.summary.n
            );
            chart(ui, &title, size, |ui, size| {
                let id = format!("{}/{}", case.case, c.summary.controller);
                value_plot((&id, "map"), size, interactive)
                    .x_axis_label(x_label)
                    .y_axis_label(y_label)
                    .show(ui, |pui| map_points(pui, c));
            });
        }
    });
}

/// Finished flights as small dots in the controller's colour, failed ones as red crosses.
fn map_points(pui: &mut egui_plot::PlotUi, c: &ControllerView) {
    let at = |failed: bool| {
        points(
            c.map
                .iter()
                .filter(move |p| p.failed == failed)
                .map(|p| [p.x, p.y]),
        )
    };
    pui.points(
        Points::new("finished", at(false))
            .color(controller_color(&c.summary.controller))
            .radius(2.0)
            .filled(true),
    );
    pui.points(
        Points::new("failed", at(true))
            .color(FAILED_COLOR)
            .shape(MarkerShape::Cross)
            .radius(5.0),
    );
}

fn controller_table(ui: &mut Ui, case: &CaseView) {
    caption(
        ui,
        "Per controller",
        &format!(
            "RMSE and max |e| [{}] over the flights that finished; failure rate with its 95 % Wilson interval; \
             solve: median over flights of each flight's p50 and p99",
            case.unit
        ),
    );
    let headers = [
        "controller",
        "n",
        "failures",
        "failure rate [95 %]",
        "RMSE mean ± sd",
        "RMSE 95 % CI",
        "RMSE CVaR(0.5)",
        "max |e| mean",
        "solve p50 / p99 [µs]",
        "missed",
    ];
    let rows = case
        .controllers
        .iter()
        .map(|c| controller_row(&c.summary))
        .collect();
    table(ui, &format!("sweep/{}", case.case), &headers, rows);
}

fn controller_row(s: &ControllerSummary) -> Vec<Cell> {
    let rmse = s.rmse.as_ref();
    let [lo, hi] = s.failure_interval;
    vec![
        controller_cell(&s.controller),
        s.n.to_string().into(),
        Cell(
            s.failures.to_string(),
            (s.failures > 0).then_some(FAILED_COLOR),
        ),
        format!(
            "{} [{} – {}]",
            format::pct(s.failure_rate),
            format::pct(lo),
            format::pct(hi)
        )
        .into(),
        rmse.map_or(MISSING.into(), mean_sd).into(),
        rmse.and_then(|r| r.ci95)
            .map_or(MISSING.into(), |[lo, hi]| {
                format!("{} – {}", sig(lo), sig(hi))
            })
            .into(),
        rmse.map_or(MISSING.into(), |r| sig(r.cvar50)).into(),
        s.max_err.map_or(MISSING.into(), |r| sig(r.mean)).into(),
        format!("{} / {}", sig(s.solve_p50_us), sig(s.solve_p99_us)).into(),
        s.missed_ticks.to_string().into(),
    ]
}

fn mean_sd(r: &Stat) -> String {
    match r.sd {
        Some(sd) => format!("{} ± {}", sig(r.mean), sig(sd)),
        None => sig(r.mean),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary() -> SweepSummary {
        SweepSummary {
            schema: shared_types::sweep::SUMMARY_SCHEMA.into(),
            scenario: "s".into(),
            seed: 3,
            samples: 10,
            samples_flown: 4,
            shard: None,
            complete: false,
            mode: "graph".into(),
            random: false,
            practical_threshold_pct: 2.0,
            draws: vec![],
            cases: vec![],
            comparisons: vec![],
            extremes: vec![],
            wall_s: 12.0,
        }
    }

    #[test]
    fn a_deterministic_sweep_says_so_and_its_threshold() {
        assert_eq!(
            identity(&summary()),
            "4 of 10 samples flown · seed 3 · graph · deterministic (practical threshold 2 %) \
             · wall 12 s · INCOMPLETE"
        );
        let random = SweepSummary {
            random: true,
            complete: true,
            ..summary()
        };
        assert!(!identity(&random).contains("deterministic"));
    }
}
