//! A page's heading: what it shows, the run it comes from, and a colour key
//! with each controller's key numbers.

use super::{ITEM_SPACING, controller_color, controller_label, display_time};
use crate::model::DashboardModel;
use crate::render::{BODY_AXIS_COLORS, REFERENCE_COLOR};
use egui::{Color32, RichText, Sense, Stroke, Ui, pos2, vec2};

/// Heading, the run's identity, and a colour key with each controller's key numbers.
pub(super) fn title(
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
    // One line, so that the key never wraps into the plots: the key numbers
    // in smaller type when they would not fit, or left out.
    let body = egui::TextStyle::Body.resolve(ui.style()).size;
    let numbers_size = [body, 11.5, 10.5]
        .into_iter()
        .find(|&size| key_width(ui, key_numbers, with_3d, size) <= ui.available_width());
    ui.horizontal(|ui| {
        for (controller, text) in key_numbers {
            swatch(ui, controller_color(controller), 3.0);
            ui.label(RichText::new(controller_label(controller)).strong());
            if let Some(size) = numbers_size {
                ui.label(RichText::new(text).size(size));
            }
            ui.add_space(12.0);
        }
        swatch_dashed(ui, REFERENCE_COLOR);
        ui.label("reference (dashed)");
        if with_3d {
            ui.add_space(12.0);
            for (c, n) in BODY_AXIS_COLORS.iter().zip(["x", "y", "z"]) {
                swatch(ui, *c, 2.0);
                ui.label(format!("body {n}"));
            }
        }
    });
    ui.add_space(4.0);
}

/// Width (points) of the colour key with every controller's numbers at
/// `numbers_size`.
fn key_width(ui: &Ui, key_numbers: &[(String, String)], with_3d: bool, numbers_size: f32) -> f32 {
    let body = egui::TextStyle::Body.resolve(ui.style());
    let width_at = |text: &str, font: egui::FontId| {
        ui.painter()
            .layout_no_wrap(text.to_string(), font, Color32::BLACK)
            .size()
            .x
    };
    let width = |text: &str| width_at(text, body.clone());
    let numbers = |text: &str| width_at(text, egui::FontId::new(numbers_size, body.family.clone()));
    let gap = ITEM_SPACING.x;
    let controllers: f32 = key_numbers
        .iter()
        .map(|(c, text)| 18.0 + width(&controller_label(c)) + numbers(text) + 12.0 + 4.0 * gap)
        .sum();
    let reference = 18.0 + width("reference (dashed)") + 2.0 * gap;
    let axes = if with_3d {
        12.0 + 3.0 * (18.0 + width("body x") + 2.0 * gap)
    } else {
        0.0
    };
    controllers + reference + axes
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
