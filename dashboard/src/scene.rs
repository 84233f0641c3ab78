//! The 3D trajectory view as plain geometry: thick line segments, triangles,
//! text labels anchored in world space, and a fixed orthographic camera that
//! frames them. `gpu` draws the geometry; the view paints the labels with egui
//! on top, using the same camera to place them.

use crate::model::Flight;
use egui::{Align2, Color32};

pub type P3 = [f32; 3];

#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub a: P3,
    pub b: P3,
    pub color: Color32,
    /// Width in points (the renderer scales it by pixels per point).
    pub width: f32,
    /// Drawn in front of lower layers at the same depth: flights that
    /// coincide stay visible as nested lines (grid and axes: 0).
    pub layer: f32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Triangle {
    pub p: [P3; 3],
    pub color: Color32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub at: P3,
    pub text: String,
    /// Which point of the text sits at `at`.
    pub anchor: Align2,
}

/// World (z up) → normalised device coordinates, wgpu conventions (depth 0..1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Row-major 4×4.
    pub matrix: [[f32; 4]; 4],
}

impl Camera {
    /// Orthographic camera looking at the points from azimuth/elevation
    /// (degrees, matplotlib's convention: azimuth from +x towards +y), framing
    /// them in a viewport of `aspect` = width / height with equal scale on all axes.
    pub fn framing(
        points: &[P3],
        azimuth_deg: f32,
        elevation_deg: f32,
        aspect: f32,
        margin: f32,
    ) -> Self {
        let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        // Unit vector from the scene towards the eye.
        let back = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
        let forward = scale(back, -1.0);
        let right = normalise(cross(forward, [0.0, 0.0, 1.0]));
        let up = cross(right, forward);
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in points {
            for (i, axis) in [right, up, forward].iter().enumerate() {
                let v = dot(*p, *axis);
                lo[i] = lo[i].min(v);
                hi[i] = hi[i].max(v);
            }
        }
        if !lo[0].is_finite() {
            (lo, hi) = ([-1.0; 3], [1.0; 3]);
        }
        let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        let mut half_w = ((hi[0] - lo[0]) / 2.0).max(1e-3) * margin;
        let mut half_h = ((hi[1] - lo[1]) / 2.0).max(1e-3) * margin;
        if half_w / half_h < aspect {
            half_w = half_h * aspect;
        } else {
            half_h = half_w / aspect;
        }
        let depth = (hi[2] - lo[2]).max(1e-3);
        let near = lo[2] - 0.1 * depth;
        let far = hi[2] + 0.1 * depth;
        let row = |axis: P3, offset: f32, half: f32| {
            [
                axis[0] / half,
                axis[1] / half,
                axis[2] / half,
                -offset / half,
            ]
        };
        Self {
            matrix: [
                row(right, centre[0], half_w),
                row(up, centre[1], half_h),
                {
                    let d = far - near;
                    [forward[0] / d, forward[1] / d, forward[2] / d, -near / d]
                },
                [0.0, 0.0, 0.0, 1.0],
            ],
        }
    }

    /// Normalised device coordinates (x right, y up in −1..1) and depth (0..1).
    pub fn ndc(&self, p: P3) -> P3 {
        let m = &self.matrix;
        let f = |r: usize| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3];
        [f(0), f(1), f(2)]
    }

    /// Position in the image, 0..1 from the top left.
    pub fn uv(&self, p: P3) -> [f32; 2] {
        let [x, y, _] = self.ndc(p);
        [(x + 1.0) / 2.0, (1.0 - y) / 2.0]
    }

    /// Column-major, as WGSL's `mat4x4<f32>` reads it.
    pub fn column_major(&self) -> [[f32; 4]; 4] {
        let m = &self.matrix;
        std::array::from_fn(|c| std::array::from_fn(|r| m[r][c]))
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub segments: Vec<Segment>,
    pub triangles: Vec<Triangle>,
    pub labels: Vec<Label>,
    pub camera: Camera,
    pub background: Color32,
}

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
    let mut segments = Vec::new();
    let finite = |p: &P3| p.iter().all(|v| v.is_finite());
    let flown = |f: &Flight| -> Vec<P3> {
        f.rows
            .iter()
            .map(|r| [r.x_m as f32, r.y_m as f32, r.z_m as f32])
            .filter(finite)
            .collect()
    };
    // All flights of a page share one reference; the longest flight has all of it.
    let reference: Vec<P3> = paths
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
        .unwrap_or_default();

    let mut all: Vec<P3> = reference.clone();
    for p in paths {
        all.extend(flown(p.flight));
    }
    all.push([0.0; 3]);
    let (lo, hi) = bounds(&all);
    let extent = (0..3).map(|i| hi[i] - lo[i]).fold(0.5_f32, f32::max);
    let step = nice_step(f64::from(extent) / 6.0) as f32;
    let gx = [(lo[0] / step).floor() * step, (hi[0] / step).ceil() * step];
    let gy = [(lo[1] / step).floor() * step, (hi[1] / step).ceil() * step];
    let z_top = ((hi[2] / step).ceil() * step).max(step);

    // Ground: a light plane just below the grid lines, so the lines win the depth test.
    let g = -1e-3 * extent;
    let corners = [
        [gx[0], gy[0], g],
        [gx[1], gy[0], g],
        [gx[1], gy[1], g],
        [gx[0], gy[1], g],
    ];
    let triangles = vec![
        Triangle {
            p: [corners[0], corners[1], corners[2]],
            color: GROUND_COLOR,
        },
        Triangle {
            p: [corners[0], corners[2], corners[3]],
            color: GROUND_COLOR,
        },
    ];
    let mut labels = Vec::new();
    for x in ticks(gx, step) {
        segments.push(Segment {
            a: [x, gy[0], 0.0],
            b: [x, gy[1], 0.0],
            color: GRID_COLOR,
            width: 1.0,
            layer: 0.0,
        });
        labels.push(Label {
            at: [x, gy[0] - 0.15 * step, 0.0],
            text: fmt_tick(x),
            anchor: Align2::CENTER_TOP,
        });
    }
    for y in ticks(gy, step) {
        segments.push(Segment {
            a: [gx[0], y, 0.0],
            b: [gx[1], y, 0.0],
            color: GRID_COLOR,
            width: 1.0,
            layer: 0.0,
        });
        labels.push(Label {
            at: [gx[1] + 0.15 * step, y, 0.0],
            text: fmt_tick(y),
            anchor: Align2::LEFT_TOP,
        });
    }
    // The z axis stands at the left corner of the grid as seen from the camera.
    let z_base = [gx[0], gy[0]];
    segments.push(Segment {
        a: [z_base[0], z_base[1], 0.0],
        b: [z_base[0], z_base[1], z_top],
        color: AXIS_COLOR,
        width: 1.5,
        layer: 0.0,
    });
    for z in ticks([0.0, z_top], step) {
        let tick = 0.12 * step;
        segments.push(Segment {
            a: [z_base[0], z_base[1], z],
            b: [z_base[0] - tick, z_base[1], z],
            color: AXIS_COLOR,
            width: 1.5,
            layer: 0.0,
        });
        labels.push(Label {
            at: [z_base[0] - 1.5 * tick, z_base[1], z],
            text: fmt_tick(z),
            anchor: Align2::RIGHT_CENTER,
        });
    }
    let mid = |r: [f32; 2]| (r[0] + r[1]) / 2.0;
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
        at: [z_base[0], z_base[1], z_top + 0.3 * step],
        text: "z [m]".into(),
        anchor: Align2::CENTER_BOTTOM,
    });

    // The thin reference on top of the flown paths, as in the time plots.
    polyline(
        &mut segments,
        &reference,
        REFERENCE_COLOR,
        1.5,
        (paths.len() + 1) as f32,
    );
    let arm = 0.07 * extent;
    for (i, p) in paths.iter().enumerate() {
        let width = crate::view::nested_width(i, paths.len(), 2.0, 1.5);
        let layer = (i + 1) as f32;
        polyline(&mut segments, &flown(p.flight), p.color, width, layer);
        let rows = &p.flight.rows;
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

    let mut fit: Vec<P3> = all;
    fit.extend(corners);
    fit.push([z_base[0], z_base[1], z_top + 0.6 * step]);
    fit.push([mid(gx), gy[0] - 1.0 * step, 0.0]);
    fit.push([gx[1] + 1.2 * step, mid(gy), 0.0]);
    fit.push([z_base[0] - 0.8 * step, z_base[1], 0.0]);
    Scene {
        segments,
        triangles,
        labels,
        camera: Camera::framing(&fit, AZIMUTH_DEG, ELEVATION_DEG, aspect, 1.04),
        background: Color32::WHITE,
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

fn dot(a: P3, b: P3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: P3, b: P3) -> P3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn scale(a: P3, k: f32) -> P3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn add(a: P3, b: P3) -> P3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn normalise(a: P3) -> P3 {
    scale(a, 1.0 / dot(a, a).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_frames_every_point_with_equal_scale() {
        let pts = [
            [-2.0, 0.0, 0.0],
            [2.0, 4.0, 3.0],
            [0.0, 2.0, 1.5],
            [1.0, -1.0, 0.2],
        ];
        for aspect in [0.5, 1.0, 2.0] {
            let cam = Camera::framing(&pts, -60.0, 30.0, aspect, 1.0);
            for p in pts {
                let [x, y, z] = cam.ndc(p);
                assert!(
                    (-1.0001..=1.0001).contains(&x) && (-1.0001..=1.0001).contains(&y),
                    "{p:?} → {x} {y}"
                );
                assert!((0.0..=1.0).contains(&z), "depth {z}");
            }
            // Equal scale: a metre across the view (horizontal, perpendicular to
            // it) and a vertical metre (foreshortened by cos(elevation)) compare
            // as the geometry says.
            let screen_len = |v: P3| {
                let (o, e) = (cam.ndc([0.0; 3]), cam.ndc(v));
                ((e[0] - o[0]) * aspect).hypot(e[1] - o[1])
            };
            let az = (-60f32).to_radians();
            let across = screen_len([-az.sin(), az.cos(), 0.0]);
            let vertical = screen_len([0.0, 0.0, 1.0]);
            assert!(
                (vertical - across * 30f32.to_radians().cos()).abs() < 1e-5,
                "{vertical} {across}"
            );
        }
    }

    #[test]
    fn nearer_points_get_smaller_depth() {
        let cam = Camera::framing(&[[-1.0; 3], [1.0; 3]], -60.0, 30.0, 1.0, 1.0);
        // The eye is towards +x, −y, +z.
        assert!(cam.ndc([1.0, -1.0, 1.0])[2] < cam.ndc([-1.0, 1.0, -1.0])[2]);
    }

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(1.2), 2.0);
        assert_eq!(nice_step(3.0), 5.0);
        assert!((nice_step(0.03) - 0.05).abs() < 1e-12);
        assert!((nice_step(2e-7) - 2e-7).abs() < 1e-18);
    }
}
