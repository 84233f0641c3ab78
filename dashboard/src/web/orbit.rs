//! Rotating, panning and zooming the 3D views in the browser, on top of the
//! camera the view framed them with, and rendering them into egui textures.

use super::App;
use crate::render::{Camera, P3, Scene};

/// Camera changes the user made to one 3D view, applied on top of the
/// view's own framing camera.
#[derive(Clone, Copy, PartialEq)]
pub(super) struct Orbit {
    /// Azimuth and elevation in degrees once the user rotated the view.
    angles: Option<(f32, f32)>,
    zoom: f32,
    /// Shift in normalised device coordinates.
    pan: [f32; 2],
}

impl Default for Orbit {
    fn default() -> Self {
        Self {
            angles: None,
            zoom: 1.0,
            pan: [0.0; 2],
        }
    }
}

/// Margin of a re-framed (rotated) view, as the report frames its scenes.
const FRAME_MARGIN: f32 = 1.04;

impl Orbit {
    fn camera(&self, base: &Camera, scene: &Scene, aspect: f32) -> Camera {
        let mut camera = match self.angles {
            Some((azimuth, elevation)) => Camera::framing(
                &scene_points(scene),
                azimuth,
                elevation,
                aspect,
                FRAME_MARGIN,
            ),
            None => *base,
        };
        let m = &mut camera.matrix;
        for row in m.iter_mut().take(2) {
            for v in row.iter_mut() {
                *v *= self.zoom;
            }
        }
        m[0][3] += self.pan[0];
        m[1][3] += self.pan[1];
        camera
    }
}

/// Azimuth and elevation (degrees) a camera looks from: its depth row points
/// away from the eye.
fn camera_angles(camera: &Camera) -> (f32, f32) {
    let [fx, fy, fz, _] = camera.matrix[2];
    let n = (fx * fx + fy * fy + fz * fz).sqrt().max(f32::MIN_POSITIVE);
    let elevation = (-fz / n).clamp(-1.0, 1.0).asin().to_degrees();
    let azimuth = (-fy).atan2(-fx).to_degrees();
    (azimuth, elevation)
}

fn scene_points(scene: &Scene) -> Vec<P3> {
    let mut points: Vec<P3> = scene.segments.iter().flat_map(|s| [s.a, s.b]).collect();
    points.extend(scene.triangles.iter().flat_map(|t| t.p));
    points.extend(scene.labels.iter().map(|l| l.at));
    points
}

impl App {
    /// Drag rotates a 3D view, right-drag or shift-drag pans, scroll zooms,
    /// double-click resets.
    pub(super) fn orbit_input(&mut self, ui: &egui::Ui) {
        let keys: Vec<String> = self.state.scenes.keys().cloned().collect();
        for key in keys {
            let rect = self.state.scenes[&key].rect;
            if !rect.is_positive() {
                continue;
            }
            let before = self.orbits.get(&key).copied().unwrap_or_default();
            let orbit = self.moved(ui, &key, rect, before);
            if orbit != before {
                self.orbits.insert(key.clone(), orbit);
                let slot = self.state.scenes.get_mut(&key).expect("listed above");
                if let Some(t) = slot.texture.take() {
                    self.state.stale_textures.push(t);
                }
            }
        }
    }

    /// `orbit` after this frame's pointer input on the 3D view at `rect`.
    fn moved(&self, ui: &egui::Ui, key: &str, rect: egui::Rect, mut orbit: Orbit) -> Orbit {
        let response = ui.interact(
            rect,
            ui.scope_id().with(("orbit", key)),
            egui::Sense::click_and_drag(),
        );
        let delta = response.drag_delta();
        let shift = ui.input(|i| i.modifiers.shift);
        if response.dragged_by(egui::PointerButton::Secondary)
            || (response.dragged_by(egui::PointerButton::Primary) && shift)
        {
            orbit.pan[0] += 2.0 * delta.x / rect.width();
            orbit.pan[1] -= 2.0 * delta.y / rect.height();
        } else if response.dragged_by(egui::PointerButton::Primary) {
            let (az, el) = orbit
                .angles
                .unwrap_or_else(|| camera_angles(&self.base_camera(key)));
            orbit.angles = Some((az - 0.4 * delta.x, (el + 0.4 * delta.y).clamp(-89.0, 89.0)));
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                orbit.zoom = (orbit.zoom * (scroll / 200.0).exp()).clamp(0.2, 20.0);
            }
        }
        if response.double_clicked() {
            orbit = Orbit::default();
        }
        orbit
    }

    /// The camera the view built for a 3D view (before any orbit).
    fn base_camera(&self, key: &str) -> Camera {
        let camera = self.state.scenes[key].scene.camera;
        match self.cameras.get(key) {
            Some((base, drawn)) if *drawn == camera => *base,
            _ => camera,
        }
    }

    /// Frees replaced textures and draws the 3D views the view asked for.
    pub(super) fn render_scenes(&mut self) {
        let mut renderer = self.render.renderer.write();
        for id in self.state.stale_textures.drain(..) {
            renderer.free_texture(&id);
        }
        let keys: Vec<String> = self
            .state
            .scenes
            .iter()
            .filter(|(_, s)| s.texture.is_none())
            .map(|(k, _)| k.clone())
            .collect();
        for key in keys {
            let base = self.base_camera(&key);
            let orbit = self.orbits.get(&key).copied().unwrap_or_default();
            let slot = self.state.scenes.get_mut(&key).expect("listed above");
            let aspect = slot.size_px[0].max(1) as f32 / slot.size_px[1].max(1) as f32;
            slot.scene.camera = orbit.camera(&base, &slot.scene, aspect);
            self.cameras.insert(key, (base, slot.scene.camera));
            let texture = self.scenes.render(
                &self.render.device,
                &self.render.queue,
                &slot.scene,
                slot.size_px,
                slot.pixels_per_point,
            );
            let view = texture.create_view(&Default::default());
            // The view keeps the texture alive until egui frees it.
            slot.texture = Some(renderer.register_native_texture(
                &self.render.device,
                &view,
                wgpu::FilterMode::Linear,
            ));
        }
    }
}
