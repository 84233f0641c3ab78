//! Paths in path time τ with analytic first and second derivatives.

use shared_types::scenario::{TrajectorySpec, Waypoint};

/// Position, velocity, acceleration (world frame, z up) and yaw at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    pub acceleration: [f64; 3],
    pub yaw: f64,
}

impl Kinematics {
    /// At rest at `position`.
    pub fn hold(position: [f64; 3], yaw: f64) -> Self {
        Self {
            position,
            yaw,
            ..Default::default()
        }
    }
}

/// A path of a [`TrajectorySpec`], evaluated at path time τ ≥ 0.
#[derive(Debug, Clone, PartialEq)]
pub enum Path {
    Circle {
        radius: f64,
        rate: f64,
        height: f64,
        centre: [f64; 2],
        yaw: f64,
    },
    Helix {
        radius: f64,
        rate: f64,
        climb: f64,
        start_height: f64,
        centre: [f64; 2],
        yaw: f64,
    },
    FigureEight {
        amplitude: f64,
        rate: f64,
        height: f64,
        yaw: f64,
    },
    Waypoints(Hermite),
}

impl Path {
    /// `yaw` is the constant heading of the analytic paths; waypoints carry their own.
    pub fn new(spec: &TrajectorySpec, yaw: f64) -> Result<Self, String> {
        Ok(match spec {
            &TrajectorySpec::Circle {
                radius_m,
                rate_rad_s,
                height_m,
                centre_m,
            } => Self::Circle {
                radius: radius_m,
                rate: rate_rad_s,
                height: height_m,
                centre: centre_m,
                yaw,
            },
            &TrajectorySpec::Helix {
                radius_m,
                rate_rad_s,
                climb_m_s,
                start_height_m,
                centre_m,
            } => Self::Helix {
                radius: radius_m,
                rate: rate_rad_s,
                climb: climb_m_s,
                start_height: start_height_m,
                centre: centre_m,
                yaw,
            },
            &TrajectorySpec::FigureEight {
                amplitude_m,
                rate_rad_s,
                height_m,
            } => Self::FigureEight {
                amplitude: amplitude_m,
                rate: rate_rad_s,
                height: height_m,
                yaw,
            },
            TrajectorySpec::Waypoints { points } => Self::Waypoints(Hermite::new(points)?),
        })
    }

    pub fn at(&self, tau: f64) -> Kinematics {
        match *self {
            Self::Circle {
                radius: r,
                rate: w,
                height,
                centre: [cx, cy],
                yaw,
            } => {
                // x = cx + r sin ωτ, y = cy − r cos ωτ.
                let (s, c) = (w * tau).sin_cos();
                Kinematics {
                    position: [cx + r * s, cy - r * c, height],
                    velocity: [r * w * c, r * w * s, 0.0],
                    acceleration: [-r * w * w * s, r * w * w * c, 0.0],
                    yaw,
                }
            }
            Self::Helix {
                radius: r,
                rate: w,
                climb,
                start_height,
                centre: [cx, cy],
                yaw,
            } => {
                // x = cx + r cos ωτ, y = cy + r sin ωτ, z = z0 + climb·τ.
                let (s, c) = (w * tau).sin_cos();
                Kinematics {
                    position: [cx + r * c, cy + r * s, start_height + climb * tau],
                    velocity: [-r * w * s, r * w * c, climb],
                    acceleration: [-r * w * w * c, -r * w * w * s, 0.0],
                    yaw,
                }
            }
            Self::FigureEight {
                amplitude: a,
                rate: w,
                height,
                yaw,
            } => {
                // x = a cos ωτ, y = a sin 2ωτ / 2.
                let (s, c) = (w * tau).sin_cos();
                let (s2, c2) = (2.0 * w * tau).sin_cos();
                Kinematics {
                    position: [a * c, a * s2 / 2.0, height],
                    velocity: [-a * w * s, a * w * c2, 0.0],
                    acceleration: [-a * w * w * c, -2.0 * a * w * w * s2, 0.0],
                    yaw,
                }
            }
            Self::Waypoints(ref h) => h.at(tau),
        }
    }
}

/// Piecewise cubic Hermite through timed waypoints (position and yaw). The
/// speed is zero at the first and last point; interior tangents are the
/// three-point finite difference (exact for a quadratic), so the path is C1
/// and passes every point at its time. Before the first and after the last
/// time it holds that point.
#[derive(Debug, Clone, PartialEq)]
pub struct Hermite {
    times: Vec<f64>,
    /// `[x, y, z, yaw]` at each knot.
    values: Vec<[f64; 4]>,
    slopes: Vec<[f64; 4]>,
}

impl Hermite {
    pub fn new(points: &[Waypoint]) -> Result<Self, String> {
        if points.is_empty() {
            return Err("give at least one waypoint".into());
        }
        if let Some(i) = points.iter().position(|p| !p.t_s.is_finite()) {
            return Err(format!("points[{i}].t_s must be finite"));
        }
        for (i, w) in points.windows(2).enumerate() {
            if w[1].t_s <= w[0].t_s {
                return Err(format!(
                    "waypoint times must increase: points[{}].t_s = {} after {}",
                    i + 1,
                    w[1].t_s,
                    w[0].t_s
                ));
            }
        }
        let times: Vec<f64> = points.iter().map(|p| p.t_s).collect();
        let values: Vec<[f64; 4]> = points
            .iter()
            .map(|p| [p.position_m[0], p.position_m[1], p.position_m[2], p.yaw_rad])
            .collect();
        let n = points.len();
        let mut slopes = vec![[0.0; 4]; n];
        for i in 1..n.saturating_sub(1) {
            let (h0, h1) = (times[i] - times[i - 1], times[i + 1] - times[i]);
            for j in 0..4 {
                let d0 = (values[i][j] - values[i - 1][j]) / h0;
                let d1 = (values[i + 1][j] - values[i][j]) / h1;
                slopes[i][j] = (h1 * d0 + h0 * d1) / (h0 + h1);
            }
        }
        Ok(Self {
            times,
            values,
            slopes,
        })
    }

    pub fn at(&self, tau: f64) -> Kinematics {
        let n = self.times.len();
        let held = |i: usize| {
            let v = self.values[i];
            Kinematics::hold([v[0], v[1], v[2]], v[3])
        };
        if tau <= self.times[0] {
            return held(0);
        }
        if tau >= self.times[n - 1] {
            return held(n - 1);
        }
        // Segment i spans [t_i, t_{i+1}).
        let i = self.times.partition_point(|&t| t <= tau) - 1;
        let h = self.times[i + 1] - self.times[i];
        let u = (tau - self.times[i]) / h;
        let (u2, u3) = (u * u, u * u * u);
        // Hermite basis and its derivatives with respect to u.
        let b = [
            2.0 * u3 - 3.0 * u2 + 1.0,
            u3 - 2.0 * u2 + u,
            -2.0 * u3 + 3.0 * u2,
            u3 - u2,
        ];
        let db = [
            6.0 * u2 - 6.0 * u,
            3.0 * u2 - 4.0 * u + 1.0,
            -6.0 * u2 + 6.0 * u,
            3.0 * u2 - 2.0 * u,
        ];
        let ddb = [
            12.0 * u - 6.0,
            6.0 * u - 4.0,
            -12.0 * u + 6.0,
            6.0 * u - 2.0,
        ];
        // out[d] = d-th derivative of [x, y, z, yaw] with respect to τ.
        let mut out = [[0.0; 4]; 3];
        for (d, (basis, row)) in [b, db, ddb].iter().zip(out.iter_mut()).enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                let c = [
                    self.values[i][j],
                    h * self.slopes[i][j],
                    self.values[i + 1][j],
                    h * self.slopes[i + 1][j],
                ];
                *v = basis.iter().zip(c).map(|(b, c)| b * c).sum::<f64>() / h.powi(d as i32);
            }
        }
        Kinematics {
            position: [out[0][0], out[0][1], out[0][2]],
            velocity: [out[1][0], out[1][1], out[1][2]],
            acceleration: [out[2][0], out[2][1], out[2][2]],
            yaw: out[0][3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(t_s: f64, p: [f64; 3]) -> Waypoint {
        Waypoint {
            t_s,
            position_m: p,
            yaw_rad: 0.0,
        }
    }

    /// Central differences of position agree with the analytic derivatives.
    fn check_derivatives(path: &Path, taus: &[f64]) {
        let h = 1e-4;
        for &tau in taus {
            let (m, c, p) = (path.at(tau - h), path.at(tau), path.at(tau + h));
            for i in 0..3 {
                let v = (p.position[i] - m.position[i]) / (2.0 * h);
                let a = (p.velocity[i] - m.velocity[i]) / (2.0 * h);
                let a2 = (p.position[i] - 2.0 * c.position[i] + m.position[i]) / (h * h);
                assert!(
                    (v - c.velocity[i]).abs() < 1e-6,
                    "{path:?} τ={tau} v[{i}]: fd {v} vs {}",
                    c.velocity[i]
                );
                assert!(
                    (a - c.acceleration[i]).abs() < 1e-6,
                    "{path:?} τ={tau} a[{i}]: fd {a} vs {}",
                    c.acceleration[i]
                );
                assert!(
                    (a2 - c.acceleration[i]).abs() < 1e-4,
                    "{path:?} τ={tau} a[{i}] (2nd diff)"
                );
            }
        }
    }

    fn builtin(name: &str) -> Path {
        Path::new(&TrajectorySpec::builtin(name).unwrap(), 0.0).unwrap()
    }

    #[test]
    fn thesis_paths_at_known_points() {
        let pi = std::f64::consts::PI;
        // Circle: x = 2 sin 0.3τ, y = 2 − 2 cos 0.3τ, z = 3; a quarter turn at τ = (π/2)/0.3.
        let c = builtin("circle").at(pi / 2.0 / 0.3);
        assert!((c.position[0] - 2.0).abs() < 1e-12 && (c.position[1] - 2.0).abs() < 1e-12);
        assert_eq!(c.position[2], 3.0);
        assert_eq!(builtin("circle").at(0.0).position, [0.0, 0.0, 3.0]);
        // Helix: x = 2 cos τ, y = 2 sin τ, z = 0.3 τ.
        let h = builtin("helix").at(pi);
        assert!((h.position[0] + 2.0).abs() < 1e-12 && h.position[1].abs() < 1e-12);
        assert!((h.position[2] - 0.3 * pi).abs() < 1e-12);
        // Figure-eight: x = cos τ, y = sin 2τ / 2, z = 1.
        let f = builtin("figure-eight").at(pi / 4.0);
        assert!((f.position[0] - (pi / 4.0).cos()).abs() < 1e-12);
        assert!((f.position[1] - 0.5).abs() < 1e-12);
        assert_eq!(f.position[2], 1.0);
    }

    #[test]
    fn analytic_derivatives_match_finite_differences() {
        let taus = [0.3, 1.7, 4.2, 11.0, 29.5];
        for name in ["circle", "helix", "figure-eight"] {
            check_derivatives(&builtin(name), &taus);
        }
        let off_centre = Path::new(
            &TrajectorySpec::Circle {
                radius_m: 1.5,
                rate_rad_s: -0.7,
                height_m: 2.0,
                centre_m: [1.0, -3.0],
            },
            0.4,
        )
        .unwrap();
        check_derivatives(&off_centre, &taus);
        assert_eq!(off_centre.at(1.0).yaw, 0.4);
    }

    #[test]
    fn waypoints_pass_every_point_at_its_time_at_rest_at_the_ends() {
        let pts = vec![
            wp(0.0, [0.0, 0.0, 1.0]),
            wp(2.0, [1.0, 0.5, 1.5]),
            wp(3.0, [2.0, 2.0, 1.0]),
            wp(6.0, [0.0, 1.0, 2.0]),
        ];
        let path = Path::new(
            &TrajectorySpec::Waypoints {
                points: pts.clone(),
            },
            0.0,
        )
        .unwrap();
        for p in &pts {
            let k = path.at(p.t_s);
            for i in 0..3 {
                assert!(
                    (k.position[i] - p.position_m[i]).abs() < 1e-12,
                    "at {}: {:?}",
                    p.t_s,
                    k.position
                );
            }
        }
        assert_eq!(path.at(0.0).velocity, [0.0; 3]);
        assert_eq!(path.at(6.0).velocity, [0.0; 3]);
        // Holds outside the span.
        assert_eq!(path.at(-1.0).position, [0.0, 0.0, 1.0]);
        assert_eq!(path.at(9.0).position, [0.0, 1.0, 2.0]);
        // Derivatives inside segments (the acceleration jumps at knots: C1 only).
        check_derivatives(&path, &[0.5, 1.3, 2.5, 4.0, 5.9]);
        // C1 at an interior knot.
        let (l, r) = (path.at(2.0 - 1e-9), path.at(2.0 + 1e-9));
        for i in 0..3 {
            assert!((l.velocity[i] - r.velocity[i]).abs() < 1e-6);
        }
    }

    #[test]
    fn waypoints_reproduce_a_quadratic_at_interior_knots() {
        // Knots on x = τ²: the three-point slope is exact (2τ) at interior knots.
        let pts: Vec<Waypoint> = [0.0, 1.0, 2.5, 4.0]
            .iter()
            .map(|&t| wp(t, [t * t, 0.0, 0.0]))
            .collect();
        let path = Hermite::new(&pts).unwrap();
        assert!((path.at(1.0).velocity[0] - 2.0).abs() < 1e-12);
        assert!((path.at(2.5).velocity[0] - 5.0).abs() < 1e-12);
    }

    #[test]
    fn waypoint_yaw_is_interpolated() {
        let pts = vec![
            Waypoint {
                t_s: 0.0,
                position_m: [0.0; 3],
                yaw_rad: 0.0,
            },
            Waypoint {
                t_s: 2.0,
                position_m: [0.0; 3],
                yaw_rad: 1.0,
            },
        ];
        let path = Hermite::new(&pts).unwrap();
        assert!((path.at(1.0).yaw - 0.5).abs() < 1e-12);
    }

    #[test]
    fn bad_waypoints_are_rejected() {
        assert!(Hermite::new(&[]).is_err());
        let e = Hermite::new(&[wp(1.0, [0.0; 3]), wp(1.0, [1.0; 3])]).unwrap_err();
        assert!(e.contains("points[1]"), "{e}");
        let single = Hermite::new(&[wp(1.0, [1.0, 2.0, 3.0])]).unwrap();
        assert_eq!(single.at(5.0).position, [1.0, 2.0, 3.0]);
    }
}
