//! Grouped bar charts of the comparison pages (egui_plot).

use super::plots::{category_label, category_marks, plot_frame};
use super::{controller_color, controller_label};
use egui::{RichText, Ui, Vec2, vec2};
use egui_plot::{Bar, BarChart, PlotUi};

/// A figure per group and controller; `None` where there is none.
type Figure<'f> = &'f dyn Fn(&String, &String) -> Option<f64>;

/// Grouped bars: one group per `groups` entry, one bar per controller, and
/// beside it a light bar for the thesis's figure where there is one.
pub(super) struct Bars<'a> {
    pub title: &'a str,
    pub id: (&'a str, &'a str),
    pub groups: &'a [String],
    pub controllers: &'a [String],
    pub size: Vec2,
    pub interactive: bool,
}

impl Bars<'_> {
    /// `value`: ours; `thesis`: the thesis's figure for the same bar.
    pub fn show(
        &self,
        ui: &mut Ui,
        value: impl Fn(&String, &String) -> Option<f64>,
        thesis: impl Fn(&String, &String) -> Option<f64>,
    ) {
        let (groups, controllers) = (self.groups, self.controllers);
        ui.vertical(|ui| {
            ui.label(RichText::new(self.title).strong().size(13.0));
            let with_thesis = groups
                .iter()
                .any(|g| controllers.iter().any(|c| thesis(g, c).is_some()));
            let layout = Slots::new(controllers.len(), with_thesis);
            let names = groups.to_vec();
            let size = vec2(self.size.x, self.size.y - 20.0);
            plot_frame(self.id, size, self.interactive)
                .include_y(0.0)
                .x_grid_spacer(category_marks(names.len()))
                .x_axis_formatter(move |mark, _| category_label(&names, mark))
                .show(ui, |pui| {
                    for (ci, c) in controllers.iter().enumerate() {
                        self.controller_bars(pui, &layout, ci, c, &value, &thesis);
                    }
                });
        });
    }

    /// One controller's bars in every group, and its thesis bars beside them.
    fn controller_bars(
        &self,
        pui: &mut PlotUi,
        layout: &Slots,
        ci: usize,
        c: &String,
        value: Figure,
        thesis: Figure,
    ) {
        let slot = ci as f64 * layout.per_controller;
        let bars = |f: Figure, slot: f64| {
            self.groups
                .iter()
                .enumerate()
                .filter_map(|(gi, g)| {
                    f(g, c).filter(|v| v.is_finite()).map(|v| {
                        Bar::new(gi as f64 + layout.offset(slot), v).width(layout.width * 0.95)
                    })
                })
                .collect::<Vec<_>>()
        };
        let color = controller_color(c);
        pui.bar_chart(BarChart::new(controller_label(c), bars(value, slot)).color(color));
        if layout.with_thesis {
            pui.bar_chart(
                BarChart::new(
                    format!("{} (thesis)", controller_label(c)),
                    bars(thesis, slot + 1.0),
                )
                .color(color.gamma_multiply(0.35)),
            );
        }
    }
}

/// Where bars stand within a group: one slot per controller, two with the thesis.
struct Slots {
    with_thesis: bool,
    per_controller: f64,
    /// Slots in a group.
    n: f64,
    /// Width of one slot; a group spans 0.8.
    width: f64,
}

impl Slots {
    fn new(controllers: usize, with_thesis: bool) -> Self {
        let per_controller = if with_thesis { 2.0 } else { 1.0 };
        let n = controllers.max(1) as f64 * per_controller;
        Self {
            with_thesis,
            per_controller,
            n,
            width: 0.8 / n,
        }
    }

    /// Offset of a slot from its group's centre.
    fn offset(&self, slot: f64) -> f64 {
        (slot - (self.n - 1.0) / 2.0) * self.width
    }
}
