//! `[trajectories]`: the paths a tracking experiment can fly, checked for
//! what would break a flight (refused) and for what the vehicle will not
//! follow (warned about).

use super::error::{Invalid, invalid, short};
use super::limits::{ENVELOPE_RADIUS_M, MAX_PATH_EXTENT_M, MAX_RATE_RAD_S};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    pub t_s: f64,
    pub position_m: [f64; 3],
    #[serde(default)]
    pub yaw_rad: f64,
}

/// A path in the world frame (z up). Path time τ starts at
/// `reference.path_start_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TrajectorySpec {
    /// x = cx + r·sin ωτ, y = cy − r·cos ωτ, z = h (starts at (cx, cy − r)).
    Circle {
        radius_m: f64,
        rate_rad_s: f64,
        height_m: f64,
        centre_m: [f64; 2],
    },
    /// x = cx + r·cos ωτ, y = cy + r·sin ωτ, z = z0 + climb·τ.
    Helix {
        radius_m: f64,
        rate_rad_s: f64,
        climb_m_s: f64,
        start_height_m: f64,
        centre_m: [f64; 2],
    },
    /// x = a·cos ωτ, y = a·sin 2ωτ / 2, z = h.
    FigureEight {
        amplitude_m: f64,
        rate_rad_s: f64,
        height_m: f64,
    },
    /// Positions at times, joined smoothly (zero speed at the ends).
    Waypoints { points: Vec<Waypoint> },
}

impl TrajectorySpec {
    /// The thesis's paths (docs/thesis.md, 'Experiment matrix'), available
    /// under their names.
    pub fn builtin(name: &str) -> Option<Self> {
        match name {
            "circle" => Some(Self::Circle {
                radius_m: 2.0,
                rate_rad_s: 0.3,
                height_m: 3.0,
                centre_m: [0.0, 2.0],
            }),
            "helix" => Some(Self::Helix {
                radius_m: 2.0,
                rate_rad_s: 1.0,
                climb_m_s: 0.3,
                start_height_m: 0.0,
                centre_m: [0.0, 0.0],
            }),
            "figure-eight" => Some(Self::FigureEight {
                amplitude_m: 1.0,
                rate_rad_s: 1.0,
                height_m: 1.0,
            }),
            _ => None,
        }
    }

    /// What would make a flight fail, or record an error too large to
    /// square; keys relative to the trajectory.
    pub fn validate(&self) -> Result<(), Invalid> {
        match self {
            Self::Circle {
                radius_m,
                rate_rad_s,
                height_m,
                centre_m,
            } => {
                bounded(&[
                    ("radius_m", *radius_m),
                    ("rate_rad_s", *rate_rad_s),
                    ("height_m", *height_m),
                    ("centre_m", centre_m[0]),
                    ("centre_m", centre_m[1]),
                ])?;
                positive_above_ground(("radius_m", *radius_m), ("height_m", *height_m))
            }
            Self::Helix {
                radius_m,
                rate_rad_s,
                climb_m_s,
                start_height_m,
                centre_m,
            } => {
                bounded(&[
                    ("radius_m", *radius_m),
                    ("rate_rad_s", *rate_rad_s),
                    ("climb_m_s", *climb_m_s),
                    ("start_height_m", *start_height_m),
                    ("centre_m", centre_m[0]),
                    ("centre_m", centre_m[1]),
                ])?;
                positive_above_ground(("radius_m", *radius_m), ("start_height_m", *start_height_m))
            }
            Self::FigureEight {
                amplitude_m,
                rate_rad_s,
                height_m,
            } => {
                bounded(&[
                    ("amplitude_m", *amplitude_m),
                    ("rate_rad_s", *rate_rad_s),
                    ("height_m", *height_m),
                ])?;
                positive_above_ground(("amplitude_m", *amplitude_m), ("height_m", *height_m))
            }
            Self::Waypoints { points } => validate_waypoints(points),
        }
    }

    /// What the vehicle will not do on this path: a waypoint beyond the
    /// flight envelope, or a pace above the position loop's speed limit
    /// `speed_limit_m_s`. Keys relative to the trajectory.
    pub fn warnings(&self, speed_limit_m_s: f64) -> Vec<Invalid> {
        let too_fast = || {
            format!(
                "faster than the position loop's speed limit ({} m/s, position.speed_limit_m_s): the vehicle will fall behind",
                short(speed_limit_m_s)
            )
        };
        let (speed, runs) = match self {
            Self::Waypoints { points } => {
                return waypoint_warnings(points, speed_limit_m_s, &too_fast());
            }
            Self::Circle {
                radius_m,
                rate_rad_s,
                ..
            }
            | Self::Helix {
                radius_m,
                rate_rad_s,
                ..
            } => (radius_m * rate_rad_s.abs(), "at"),
            Self::FigureEight {
                amplitude_m,
                rate_rad_s,
                ..
            } => (
                std::f64::consts::SQRT_2 * amplitude_m * rate_rad_s.abs(),
                "at up to",
            ),
        };
        (speed > speed_limit_m_s)
            .then(|| {
                Invalid::new(
                    "rate_rad_s",
                    format!("the path runs {runs} {} m/s, {}", short(speed), too_fast()),
                )
            })
            .into_iter()
            .collect()
    }
}

/// Each value finite, and lengths (`_m`, `_m_s`) and rates (`_rad_s`) within
/// bounds.
fn bounded(vals: &[(&str, f64)]) -> Result<(), Invalid> {
    for &(k, v) in vals {
        if !v.is_finite() {
            return invalid(k, format!("must be finite, got {v}"));
        }
        let (limit, unit) = if k.ends_with("_rad_s") {
            (MAX_RATE_RAD_S, "rad/s")
        } else {
            (MAX_PATH_EXTENT_M, "m (m/s)")
        };
        if v.abs() > limit {
            return invalid(
                k,
                format!("must be within ±{limit} {unit}, got {}", short(v)),
            );
        }
    }
    Ok(())
}

/// A size `(key, m)` > 0 and a height `(key, m)` >= 0.
fn positive_above_ground(size: (&str, f64), height: (&str, f64)) -> Result<(), Invalid> {
    if size.1 <= 0.0 {
        return invalid(size.0, "must be > 0");
    }
    if height.1 < 0.0 {
        return invalid(height.0, "must be >= 0 (z is up)");
    }
    Ok(())
}

fn validate_waypoints(points: &[Waypoint]) -> Result<(), Invalid> {
    if points.is_empty() {
        return invalid("points", "give at least one waypoint");
    }
    let mut last = f64::NEG_INFINITY;
    for (i, p) in points.iter().enumerate() {
        let key = format!("points[{i}]");
        if !(p.t_s.is_finite()
            && p.position_m.iter().all(|v| v.is_finite())
            && p.yaw_rad.is_finite())
        {
            return invalid(&key, "must be finite");
        }
        if p.position_m.iter().any(|v| v.abs() > MAX_PATH_EXTENT_M) {
            return invalid(
                &key,
                format!(
                    "coordinates must be within ±{MAX_PATH_EXTENT_M} m, got {:?}",
                    p.position_m
                ),
            );
        }
        if p.t_s <= last {
            return invalid(
                &format!("{key}.t_s"),
                format!("times must increase, got {} after {last}", p.t_s),
            );
        }
        if p.position_m[2] < 0.0 {
            return invalid(&format!("{key}.position_m"), "z must be >= 0 (z is up)");
        }
        last = p.t_s;
    }
    Ok(())
}

/// A waypoint beyond the envelope, and a leg flown faster than the limit
/// (`too_fast` says why that matters).
fn waypoint_warnings(points: &[Waypoint], speed_limit_m_s: f64, too_fast: &str) -> Vec<Invalid> {
    let mut out = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let key = format!("points[{i}]");
        let d = p.position_m.iter().map(|v| v * v).sum::<f64>().sqrt();
        if d > ENVELOPE_RADIUS_M {
            out.push(Invalid::new(
                &key,
                format!(
                    "this waypoint is {} m from the origin, outside the flight envelope ({ENVELOPE_RADIUS_M} m): the flight will end as diverged on its way",
                    short(d)
                ),
            ));
        }
        if i == 0 {
            continue;
        }
        let q = &points[i - 1];
        let dist = (0..3)
            .map(|k| (p.position_m[k] - q.position_m[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        let speed = dist / (p.t_s - q.t_s);
        if speed > speed_limit_m_s {
            out.push(Invalid::new(
                &key,
                format!(
                    "reaching this waypoint from points[{}] takes {} m/s on average, {too_fast}",
                    i - 1,
                    short(speed)
                ),
            ));
        }
    }
    out
}
