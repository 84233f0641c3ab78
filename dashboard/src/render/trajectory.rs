//! The 3D trajectory scene of a page: reference and flown paths in a box with
//! a ground grid and axes in metres, the vehicle's body frame drawn at intervals.

use super::scene::{Camera, Label, P3, Scene, Segment, Triangle, add, nested_width, scale};
use crate::model::Flight;
use egui::{Align2, Color32};

/// One flown path of a trajectory scene.
pub struct ScenePath<'a> {
    pub flight: &'a Flight,
    pub color: Color32,
}

pub const REFERENCE_COLOR: Color32 = Color32::from_rgb(30, 30, 30);
/// Body axes x (forward), y (left), z (up).
pub const BODY_AXIS_COLORS: [Color32; 3] = [
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(31, 119, 180),
];
const GRID_COLOR: Color32 = Color32::from_rgb(200, 200, 200);
const GROUND_COLOR: Color32 = Color32::from_rgb(246, 246, 242);
const AXIS_COLOR: Color32 = Color32::from_rgb(90, 90, 90);
/// Attitude frames drawn along each flown path.
const FRAMES_PER_PATH: usize = 8;
/// matplotlib's default 3D view, which control engineers know.
const AZIMUTH_DEG: f32 = -60.0;
const ELEVATION_DEG: f32 = 30.0;

/// Reference and flown paths in a box with a ground grid and axes in metres,
/// the vehicle's body frame drawn at intervals. `aspect` = width / height of the image.
pub fn trajectory_scene(paths: &[ScenePath], aspect: f32) -> Scene {
    let reference = reference_path(paths);
    let mut all: Vec<P3> = reference.clone();
    for p in paths {
        all.extend(flown(p.flight));
    }
    all.push([0.0; 3]);
    let grid = Grid::around(&all);

    let mut segments = Vec::new();
    let mut labels = Vec::new();
    grid.floor_lines(&mut segments, &mut labels);
    grid.z_axis(&mut segments, &mut labels);
    grid.axis_names(&mut labels);
    // The thin reference on top of the flown paths, as in the time plots.
    polyline(
        &mut segments,
        &reference,
        REFERENCE_COLOR,
        1.5,
        (paths.len() + 1) as f32,
    );
    let arm = 0.07 * grid.extent;
    for (i, p) in paths.iter().enumerate() {
        let width = nested_width(i, paths.len(), 2.0, 1.5);
        let layer = (i + 1) as f32;
        polyline(&mut segments, &flown(p.flight), p.color, width, layer);
        body_frames(&mut segments, p.flight, arm, layer);
    }

    let mut fit: Vec<P3> = all;
    fit.extend(grid.fit_points());
    Scene {
        segments,
        triangles: grid.ground(),
        labels,
        camera: Camera::framing(&fit, AZIMUTH_DEG, ELEVATION_DEG, aspect, 1.04),
        background: Color32::WHITE,
    }
}

fn finite(p: &P3) -> bool {
    p.iter().all(|v| v.is_finite())
}

fn flown(f: &Flight) -> Vec<P3> {
    f.rows
        .iter()
        .map(|r| [r.x_m as f32, r.y_m as f32, r.z_m as f32])
        .filter(finite)
        .collect()
}

/// All flights of a page share one reference; the longest flight has all of it.
fn reference_path(paths: &[ScenePath]) -> Vec<P3> {
    paths
        .iter()
        .max_by_key(|p| p.flight.rows.len())
        .map(|p| {
            p.flight
                .rows
                .iter()
                .map(|r| [r.ref_x_m as f32, r.ref_y_m as f32, r.ref_z_m as f32])
                .filter(finite)
                .collect()
        })
        .unwrap_or_default()
}

/// The vehicle's body axes at a few ticks along its path.
fn body_frames(segments: &mut Vec<Segment>, flight: &Flight, arm: f32, layer: f32) {
    let rows = &flight.rows;
    let every = (rows.len() / FRAMES_PER_PATH).max(1);
    for r in rows.iter().skip(every / 2).step_by(every) {
        let origin = [r.x_m as f32, r.y_m as f32, r.z_m as f32];
        let m = shared_types::frames::rotation([r.roll_rad, r.pitch_rad, r.yaw_rad]);
        if !finite(&origin) || m.iter().flatten().any(|v| !v.is_finite()) {
            continue;
        }
        for (axis, color) in BODY_AXIS_COLORS.iter().enumerate() {
            let dir = [m[0][axis] as f32, m[1][axis] as f32, m[2][axis] as f32];
            // The forward axis is longer, so heading reads at a glance.
            let len = if axis == 0 { arm * 1.4 } else { arm };
            segments.push(Segment {
                a: origin,
                b: add(origin, scale(dir, len)),
                color: *color,
                width: 2.0,
                layer,
            });
        }
    }
}

/// The box the paths are drawn in: a ground grid at z = 0 and a z axis, on
/// round steps that cover every point.
struct Grid {
    /// Largest span of the points along x, y or z (at least 0.5 m).
    extent: f32,
    step: f32,
    gx: [f32; 2],
    gy: [f32; 2],
    z_top: f32,
}

impl Grid {
    fn around(points: &[P3]) -> Self {
        let (lo, hi) = bounds(points);
        let extent = (0..3).map(|i| hi[i] - lo[i]).fold(0.5_f32, f32::max);
        let step = nice_step(f64::from(extent) / 6.0) as f32;
        Self {
            extent,
            step,
            gx: [(lo[0] / step).floor() * step, (hi[0] / step).ceil() * step],
            gy: [(lo[1] / step).floor() * step, (hi[1] / step).ceil() * step],
            z_top: ((hi[2] / step).ceil() * step).max(step),
        }
    }

    /// Ground corners just below the grid lines, so the lines win the depth test.
    fn corners(&self) -> [P3; 4] {
        let (gx, gy) = (self.gx, self.gy);
        let g = -1e-3 * self.extent;
        [
            [gx[0], gy[0], g],
            [gx[1], gy[0], g],
            [gx[1], gy[1], g],
            [gx[0], gy[1], g],
        ]
    }

    /// A light ground plane.
    fn ground(&self) -> Vec<Triangle> {
        let corners = self.corners();
        vec![
            Triangle {
                p: [corners[0], corners[1], corners[2]],
                color: GROUND_COLOR,
            },
            Triangle {
                p: [corners[0], corners[2], corners[3]],
                color: GROUND_COLOR,
            },
        ]
    }

    /// Grid lines across x, then across y, each with its tick label.
    fn floor_lines(&self, segments: &mut Vec<Segment>, labels: &mut Vec<Label>) {
        let (gx, gy, step) = (self.gx, self.gy, self.step);
        for x in ticks(gx, step) {
            segments.push(grid_line([x, gy[0], 0.0], [x, gy[1], 0.0]));
            labels.push(Label {
                at: [x, gy[0] - 0.15 * step, 0.0],
                text: fmt_tick(x),
                anchor: Align2::CENTER_TOP,
            });
        }
        for y in ticks(gy, step) {
            segments.push(grid_line([gx[0], y, 0.0], [gx[1], y, 0.0]));
            labels.push(Label {
                at: [gx[1] + 0.15 * step, y, 0.0],
                text: fmt_tick(y),
                anchor: Align2::LEFT_TOP,
            });
        }
    }

    /// The z axis stands at the left corner of the grid as seen from the camera.
    fn z_base(&self) -> [f32; 2] {
        [self.gx[0], self.gy[0]]
    }

    fn z_axis(&self, segments: &mut Vec<Segment>, labels: &mut Vec<Label>) {
        let (z_base, step) = (self.z_base(), self.step);
        segments.push(axis_line(
            [z_base[0], z_base[1], 0.0],
            [z_base[0], z_base[1], self.z_top],
        ));
        for z in ticks([0.0, self.z_top], step) {
            let tick = 0.12 * step;
            segments.push(axis_line(
                [z_base[0], z_base[1], z],
                [z_base[0] - tick, z_base[1], z],
            ));
            labels.push(Label {
                at: [z_base[0] - 1.5 * tick, z_base[1], z],
                text: fmt_tick(z),
                anchor: Align2::RIGHT_CENTER,
            });
        }
    }

    fn axis_names(&self, labels: &mut Vec<Label>) {
        let (gx, gy, step, z_base) = (self.gx, self.gy, self.step, self.z_base());
        labels.push(Label {
            at: [mid(gx), gy[0] - 0.7 * step, 0.0],
            text: "x [m]".into(),
            anchor: Align2::CENTER_TOP,
        });
        labels.push(Label {
            at: [gx[1] + 0.7 * step, mid(gy), 0.0],
            text: "y [m]".into(),
            anchor: Align2::LEFT_TOP,
        });
        labels.push(Label {
            at: [z_base[0], z_base[1], self.z_top + 0.3 * step],
            text: "z [m]".into(),
            anchor: Align2::CENTER_BOTTOM,
        });
    }

    /// Points the camera must frame besides the paths: the ground and room
    /// for the labels around it.
    fn fit_points(&self) -> Vec<P3> {
        let (gx, gy, step, z_base) = (self.gx, self.gy, self.step, self.z_base());
        let mut fit = self.corners().to_vec();
        fit.push([z_base[0], z_base[1], self.z_top + 0.6 * step]);
        fit.push([mid(gx), gy[0] - 1.0 * step, 0.0]);
        fit.push([gx[1] + 1.2 * step, mid(gy), 0.0]);
        fit.push([z_base[0] - 0.8 * step, z_base[1], 0.0]);
        fit
    }
}

fn mid(r: [f32; 2]) -> f32 {
    (r[0] + r[1]) / 2.0
}

fn grid_line(a: P3, b: P3) -> Segment {
    Segment {
        a,
        b,
        color: GRID_COLOR,
        width: 1.0,
        layer: 0.0,
    }
}

fn axis_line(a: P3, b: P3) -> Segment {
    Segment {
        a,
        b,
        color: AXIS_COLOR,
        width: 1.5,
        layer: 0.0,
    }
}

fn polyline(out: &mut Vec<Segment>, points: &[P3], color: Color32, width: f32, layer: f32) {
    out.extend(points.windows(2).map(|w| Segment {
        a: w[0],
        b: w[1],
        color,
        width,
        layer,
    }));
}

fn bounds(points: &[P3]) -> (P3, P3) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for i in 0..3 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    (lo, hi)
}

/// 1, 2 or 5 times a power of ten, at least `raw`.
pub fn nice_step(raw: f64) -> f64 {
    let mag = 10f64.powf(raw.max(1e-300).log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

fn ticks(range: [f32; 2], step: f32) -> impl Iterator<Item = f32> {
    let n = ((range[1] - range[0]) / step).round() as i32;
    (0..=n).map(move |i| range[0] + i as f32 * step)
}

fn fmt_tick(v: f32) -> String {
    let v = if v.abs() < 1e-6 { 0.0 } else { v };
    if (v - v.round()).abs() < 1e-4 {
        format!("{}", v.round() as i64)
    } else {
        format!("{v:.1}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(1.2), 2.0);
        assert_eq!(nice_step(3.0), 5.0);
        assert!((nice_step(0.03) - 0.05).abs() < 1e-12);
        assert!((nice_step(2e-7) - 2e-7).abs() < 1e-18);
    }
}
