//! What the renderer draws, with no UI: thick line segments, triangles, text
//! labels anchored in world space, and a fixed orthographic camera that frames
//! them. [`super::gpu`] draws the geometry; a view paints the labels on top,
//! using the same camera to place them.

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

/// Line width of the i-th of n overlaid flights: the first widest, so that
/// flights that coincide still show every colour.
pub fn nested_width(i: usize, n: usize, thinnest: f32, step: f32) -> f32 {
    thinnest + step * (n.saturating_sub(1 + i)) as f32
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

pub(crate) fn scale(a: P3, k: f32) -> P3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

pub(crate) fn add(a: P3, b: P3) -> P3 {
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
}
