//! A 3D view on a page: the view asks the host to render its scene (see
//! [`super::ViewState`]), shows the texture it gets back and paints the scene's
//! labels on top.

use super::{SceneSlot, ViewState, controller_color};
use crate::model::Flight;
use crate::render::{Scene, ScenePath, trajectory_scene};
use egui::{Color32, FontId, Sense, Stroke, Ui, Vec2, pos2, vec2};
use std::hash::{DefaultHasher, Hash, Hasher};

/// The trajectory scene of `flights`, each in its controller's colour; at
/// a cursor (see [`ViewState::cursor_s`]) the paths flown until its time.
pub(super) fn trajectory_view(
    ui: &mut Ui,
    state: &mut ViewState,
    key: &str,
    size: Vec2,
    revision: u64,
    flights: &[&Flight],
) {
    let cursor_s = state.cursor_s;
    let revision = match cursor_s {
        Some(t) => {
            let mut h = DefaultHasher::new();
            (revision, t.to_bits()).hash(&mut h);
            h.finish()
        }
        None => revision,
    };
    scene_view(ui, state, key, size, revision, |aspect| {
        let cut: Vec<Flight> = match cursor_s {
            Some(t) => flights.iter().map(|f| f.until(t)).collect(),
            None => Vec::new(),
        };
        let shown: Vec<&Flight> = match cursor_s {
            Some(_) => cut.iter().collect(),
            None => flights.to_vec(),
        };
        let paths: Vec<ScenePath> = shown
            .iter()
            .map(|f| ScenePath {
                flight: f,
                color: controller_color(&f.key.controller),
            })
            .collect();
        trajectory_scene(&paths, aspect)
    });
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
        let slot = SceneSlot {
            scene: build(size.x / size.y),
            size_px,
            pixels_per_point: ppp,
            texture: None,
            rect: egui::Rect::NOTHING,
            revision,
        };
        if let Some(old) = state.scenes.insert(key.to_string(), slot)
            && let Some(t) = old.texture
        {
            state.stale_textures.push(t);
        }
    }
    let (rect, _) = ui.allocate_exact_size(size, Sense::hover());
    let slot = state.scenes.get_mut(key).expect("inserted above");
    slot.rect = rect;
    paint(ui, slot, rect);
}

/// The rendered texture (the background until there is one), labels, a frame.
fn paint(ui: &Ui, slot: &SceneSlot, rect: egui::Rect) {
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
