//! Reference trajectories: the thesis's paths (circle, helix, figure-eight),
//! timed waypoint lists, and the attitude step / sine test signals.
//!
//! A [`Reference`] is built once per flight from its [`FlightPlan`] and the
//! [`Scenario`], and answers the [`Setpoint`] at any time. Tracking references
//! follow the thesis's path script (thesis appendix `path.m`; docs/thesis.md, 'Experiment matrix'):
//!
//! - before `takeoff_at_s` the vehicle is asked to stay on the ground (z = 0),
//!   unless the flight starts in the air (`start`): then there is no
//!   take-off and the hold below begins at once;
//! - from take-off until `path_start_s` it holds the path's first point's
//!   height over the origin (x = y = 0);
//! - from `path_start_s` it follows the path at path time τ = t − path_start_s;
//! - the result is sampled every `sample_s` (0 = continuous) and, between
//!   samples, interpolated linearly (as Simulink's From Workspace block does
//!   with the script's `timeseries`) or held (`interpolation = "hold"`).
//!
//! The velocity and acceleration feed-forward are the analytic derivatives of
//! what is followed at the samples, interpolated the same way, so they are
//! zero while the reference holds before the path starts.

mod path;

pub use path::{Kinematics, Path};

use shared_types::scenario::{
    AttitudeTest, AttitudeTestSettings, FlightPlan, FlightReference, ReferenceTiming,
    SampleInterpolation,
};
use shared_types::{Setpoint, Stamp};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    #[error("trajectory '{name}': {message}")]
    Invalid { name: String, message: String },
    #[error("reference timing: {0}")]
    Timing(String),
}

/// What a flight follows, answerable at any time.
#[derive(Debug, Clone)]
pub struct Reference {
    source: Source,
    duration_s: f64,
}

#[derive(Debug, Clone)]
enum Source {
    Tracking {
        path: Path,
        timing: ReferenceTiming,
    },
    Attitude {
        test: AttitudeTest,
        settings: AttitudeTestSettings,
    },
}

impl Reference {
    /// The reference of one flight.
    pub fn new(plan: &FlightPlan) -> Result<Self, TrajectoryError> {
        let source = match &plan.reference {
            FlightReference::Path { name, spec } => {
                let mut timing = plan.reference_timing.clone();
                if plan.start.is_some() {
                    timing.takeoff_at_s = 0.0;
                }
                check_timing(&timing)?;
                let path = Path::new(spec, timing.yaw_rad).map_err(|message| {
                    TrajectoryError::Invalid {
                        name: name.clone(),
                        message,
                    }
                })?;
                Source::Tracking { path, timing }
            }
            FlightReference::Attitude(test) => Source::Attitude {
                test: *test,
                settings: plan.attitude_tests.clone(),
            },
        };
        Ok(Self {
            source,
            duration_s: plan.duration_s,
        })
    }

    /// A tracking reference for `path` with the given timing.
    pub fn tracking(path: Path, timing: ReferenceTiming) -> Result<Self, TrajectoryError> {
        check_timing(&timing)?;
        Ok(Self {
            duration_s: timing.duration_s,
            source: Source::Tracking { path, timing },
        })
    }

    /// An attitude-only test reference.
    pub fn attitude(test: AttitudeTest, settings: AttitudeTestSettings) -> Self {
        Self {
            duration_s: settings.duration_s,
            source: Source::Attitude { test, settings },
        }
    }

    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    pub fn is_attitude_only(&self) -> bool {
        matches!(self.source, Source::Attitude { .. })
    }

    /// The setpoint of control tick `tick` at sim time `t_s`.
    pub fn setpoint(&self, tick: u64, t_s: f64) -> Setpoint {
        let stamp = Stamp::new(tick, t_s);
        match &self.source {
            Source::Tracking { path, timing } => {
                let k = sampled(path, timing, t_s);
                Setpoint {
                    stamp,
                    position: k.position,
                    velocity: k.velocity,
                    acceleration: k.acceleration,
                    yaw: k.yaw,
                    ..Default::default()
                }
            }
            Source::Attitude { test, settings } => {
                let angles = attitude_signal(*test, settings, t_s);
                Setpoint {
                    stamp,
                    yaw: angles[2],
                    attitude: angles,
                    attitude_only: 1,
                    ..Default::default()
                }
            }
        }
    }
}

fn check_timing(t: &ReferenceTiming) -> Result<(), TrajectoryError> {
    let ok = |v: f64| v.is_finite() && v >= 0.0;
    if !(ok(t.takeoff_at_s) && ok(t.path_start_s) && ok(t.sample_s) && ok(t.smooth_entry_s)) {
        return Err(TrajectoryError::Timing(format!(
            "times must be finite and >= 0: {t:?}"
        )));
    }
    if t.path_start_s < t.takeoff_at_s {
        return Err(TrajectoryError::Timing(format!(
            "the path cannot start ({} s) before take-off ({} s)",
            t.path_start_s, t.takeoff_at_s
        )));
    }
    if t.smooth_entry && t.smooth_entry_s <= 0.0 {
        return Err(TrajectoryError::Timing(
            "smooth_entry_s must be > 0 when smooth_entry is on".into(),
        ));
    }
    Ok(())
}

/// The sample time whose value is held at `t` (the last multiple of `sample_s`).
fn held_time(t: f64, sample_s: f64) -> f64 {
    if sample_s <= 0.0 {
        return t;
    }
    // Control ticks land on sample boundaries up to rounding (0.3 = 30 · 0.01
    // may come out as 0.29999…); they belong to the new sample.
    (t / sample_s + 1e-9).floor() * sample_s
}

/// The reference at `t` as the sampled signal gives it.
fn sampled(path: &Path, timing: &ReferenceTiming, t: f64) -> Kinematics {
    let t0 = held_time(t, timing.sample_s);
    let before = tracking(path, timing, t0);
    if timing.sample_s <= 0.0 || timing.interpolation == SampleInterpolation::Hold {
        return before;
    }
    let after = tracking(path, timing, t0 + timing.sample_s);
    let a = ((t - t0) / timing.sample_s).clamp(0.0, 1.0);
    let lerp = |p: [f64; 3], q: [f64; 3]| std::array::from_fn(|i| p[i] + a * (q[i] - p[i]));
    let dyaw = (after.yaw - before.yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    Kinematics {
        position: lerp(before.position, after.position),
        velocity: lerp(before.velocity, after.velocity),
        acceleration: lerp(before.acceleration, after.acceleration),
        yaw: before.yaw + a * dyaw,
    }
}

/// The take-off profile and the path, unsampled.
fn tracking(path: &Path, timing: &ReferenceTiming, t: f64) -> Kinematics {
    let start = path.at(0.0);
    let hover = Kinematics::hold([0.0, 0.0, start.position[2]], start.yaw);
    if t < timing.takeoff_at_s {
        return Kinematics::hold([0.0; 3], start.yaw);
    }
    if t < timing.path_start_s {
        return hover;
    }
    let tau = t - timing.path_start_s;
    let on_path = path.at(tau);
    if timing.smooth_entry && tau < timing.smooth_entry_s {
        blend(&hover, &on_path, tau, timing.smooth_entry_s)
    } else {
        on_path
    }
}

/// r(τ) = h + s(τ/T)·(p(τ) − h) with the quintic smoothstep s: at τ = 0 the
/// reference is the hover point at rest, at τ = T it is the path with its own
/// velocity and acceleration, and it is C2 in between.
fn blend(hover: &Kinematics, path: &Kinematics, tau: f64, duration: f64) -> Kinematics {
    let u = (tau / duration).clamp(0.0, 1.0);
    let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / duration;
    let dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (duration * duration);
    let mut out = *path;
    for i in 0..3 {
        let d = path.position[i] - hover.position[i];
        out.position[i] = hover.position[i] + s * d;
        out.velocity[i] = ds * d + s * path.velocity[i];
        out.acceleration[i] = dds * d + 2.0 * ds * path.velocity[i] + s * path.acceleration[i];
    }
    out.yaw = hover.yaw + s * (path.yaw - hover.yaw);
    out
}

/// The simultaneous roll, pitch and yaw test signal.
fn attitude_signal(test: AttitudeTest, s: &AttitudeTestSettings, t: f64) -> [f64; 3] {
    let v = match test {
        AttitudeTest::Step => {
            if t >= s.step_at_s {
                s.step_rad
            } else {
                0.0
            }
        }
        AttitudeTest::Sine => s.sine_amplitude_rad * (s.sine_rate_rad_s * t).sin(),
    };
    [v; 3]
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::scenario::Scenario;
    use shared_types::scenario::TrajectorySpec;

    fn timing() -> ReferenceTiming {
        ReferenceTiming::default()
    }

    fn circle() -> Path {
        Path::new(&TrajectorySpec::builtin("circle").unwrap(), 0.0).unwrap()
    }

    fn near(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn takeoff_profile_follows_the_path_script() {
        let r = Reference::tracking(circle(), timing()).unwrap();
        // On the ground before take-off (the last sample before it is at
        // 0.9 s; from there the reference ramps up over one sample).
        for t in [0.0, 0.5, 0.9] {
            let s = r.setpoint(0, t);
            assert_eq!(s.position, [0.0; 3], "t = {t}");
        }
        // At the first path height over the origin until the path starts.
        for t in [1.0, 1.5, 1.9] {
            let s = r.setpoint(0, t);
            assert_eq!(s.position, [0.0, 0.0, 3.0], "t = {t}");
            assert_eq!(s.velocity, [0.0; 3]);
            assert_eq!(s.acceleration, [0.0; 3]);
        }
        // On the path at τ = t − 2: x = 2 sin 0.3τ, y = 2 − 2 cos 0.3τ.
        let s = r.setpoint(0, 7.0);
        assert!(near(s.position[0], 2.0 * (1.5f64).sin(), 1e-12));
        assert!(near(s.position[1], 2.0 - 2.0 * (1.5f64).cos(), 1e-12));
        assert!(near(s.position[2], 3.0, 1e-12));
        assert!(near(s.velocity[0], 0.6 * (1.5f64).cos(), 1e-12));
        assert!(near(s.acceleration[1], 0.18 * (1.5f64).cos(), 1e-12));
    }

    #[test]
    fn helix_takes_off_to_its_first_height_and_jumps_onto_the_path() {
        let helix = Path::new(&TrajectorySpec::builtin("helix").unwrap(), 0.0).unwrap();
        let r = Reference::tracking(helix, timing()).unwrap();
        assert_eq!(r.setpoint(0, 1.5).position, [0.0, 0.0, 0.0]);
        // The thesis's script jumps to the path's first point (2, 0, 0).
        let s = r.setpoint(0, 2.0);
        assert!(near(s.position[0], 2.0, 1e-12) && near(s.position[1], 0.0, 1e-12));
        let s = r.setpoint(0, 12.0);
        assert!(
            near(s.position[2], 3.0, 1e-12),
            "z = 0.3 τ: {:?}",
            s.position
        );
    }

    #[test]
    fn reference_is_sampled_and_held() {
        let held = ReferenceTiming {
            interpolation: SampleInterpolation::Hold,
            ..timing()
        };
        let r = Reference::tracking(circle(), held).unwrap();
        // Every tick of a 0.01 s loop inside one 0.1 s sample sees the same value,
        // including ticks whose time is computed as k · 0.01 with rounding.
        let first = r.setpoint(500, 500.0 * 0.01);
        for k in 501..510 {
            assert_eq!(
                r.setpoint(k, k as f64 * 0.01).position,
                first.position,
                "tick {k}"
            );
        }
        let next = r.setpoint(510, 510.0 * 0.01);
        assert_ne!(next.position, first.position);
        // The held value is the path at the sample time (τ = 3.0 at t = 5.0).
        let exact = circle().at(3.0);
        assert_eq!(first.position, exact.position);
        assert_eq!(first.velocity, exact.velocity);
        // Rounding must not drop a tick into the previous sample.
        assert_eq!(held_time(30.0 * 0.01, 0.1), 3.0 * 0.1);
        assert_eq!(held_time(0.7, 0.1), 7.0 * 0.1);
    }

    #[test]
    fn reference_is_interpolated_linearly_between_samples() {
        let r = Reference::tracking(circle(), timing()).unwrap();
        let (a, b) = (circle().at(3.0), circle().at(3.1));
        // On the samples it is the path; 30 % of the way through a sample,
        // 30 % of the way along the chord (t = 5.03 s is τ = 3.03 s).
        let on = r.setpoint(500, 5.0);
        assert_eq!(on.position, a.position);
        let mid = r.setpoint(503, 503.0 * 0.01);
        for i in 0..3 {
            let chord = a.position[i] + 0.3 * (b.position[i] - a.position[i]);
            assert!((mid.position[i] - chord).abs() < 1e-9, "axis {i}");
            let v = a.velocity[i] + 0.3 * (b.velocity[i] - a.velocity[i]);
            assert!((mid.velocity[i] - v).abs() < 1e-9, "axis {i}");
        }
        // No staircase: the reference moves every tick, by at most a chord's tenth.
        let step = |k: u64| {
            let p = r.setpoint(k, k as f64 * 0.01).position;
            let q = r.setpoint(k + 1, (k + 1) as f64 * 0.01).position;
            (p[0] - q[0]).hypot(p[1] - q[1])
        };
        let chord = (a.position[0] - b.position[0]).hypot(a.position[1] - b.position[1]);
        for k in 500..520 {
            assert!(step(k) > 0.0 && step(k) < 0.11 * chord, "tick {k}");
        }
        // The take-off step becomes a ramp over one sample, as in Simulink.
        let z = |t: f64| r.setpoint(0, t).position[2];
        assert_eq!(z(0.9), 0.0);
        assert!((z(0.95) - 0.5 * circle().at(0.0).position[2]).abs() < 1e-9);
    }

    #[test]
    fn continuous_reference_when_sampling_is_off() {
        let t = ReferenceTiming {
            sample_s: 0.0,
            ..timing()
        };
        let r = Reference::tracking(circle(), t).unwrap();
        let a = r.setpoint(0, 5.01);
        let b = r.setpoint(0, 5.02);
        assert_ne!(a.position, b.position);
        assert!(near(a.position[0], circle().at(3.01).position[0], 1e-12));
    }

    #[test]
    fn smooth_entry_starts_at_rest_and_ends_on_the_path() {
        let t = ReferenceTiming {
            sample_s: 0.0,
            smooth_entry: true,
            smooth_entry_s: 2.0,
            ..timing()
        };
        let fig8 = Path::new(&TrajectorySpec::builtin("figure-eight").unwrap(), 0.0).unwrap();
        let r = Reference::tracking(fig8.clone(), t).unwrap();
        // At path start: the hover point, at rest (no jump to x = 1).
        let s = r.setpoint(0, 2.0);
        assert_eq!(s.position, [0.0, 0.0, 1.0]);
        assert_eq!(s.velocity, [0.0; 3]);
        assert_eq!(s.acceleration, [0.0; 3]);
        // After the blend: exactly the path.
        let s = r.setpoint(0, 4.5);
        let p = fig8.at(2.5);
        assert_eq!(s.position, p.position);
        // Continuous through the blend, with derivatives that match finite differences.
        let h = 1e-5;
        for t in [2.3, 3.0, 3.7, 3.99] {
            let (m, c, p) = (r.setpoint(0, t - h), r.setpoint(0, t), r.setpoint(0, t + h));
            for i in 0..3 {
                let v = (p.position[i] - m.position[i]) / (2.0 * h);
                let a = (p.position[i] - 2.0 * c.position[i] + m.position[i]) / (h * h);
                assert!(
                    near(v, c.velocity[i], 1e-6),
                    "v[{i}] at {t}: fd {v} vs {}",
                    c.velocity[i]
                );
                assert!(
                    near(a, c.acceleration[i], 1e-3),
                    "a[{i}] at {t}: fd {a} vs {}",
                    c.acceleration[i]
                );
            }
        }
        // C2 at the end of the blend: left and right values agree.
        let (l, rr) = (r.setpoint(0, 4.0 - 1e-9), r.setpoint(0, 4.0 + 1e-9));
        for i in 0..3 {
            assert!(near(l.velocity[i], rr.velocity[i], 1e-6));
            assert!(near(l.acceleration[i], rr.acceleration[i], 1e-6));
        }
    }

    #[test]
    fn attitude_step_and_sine_on_all_three_axes() {
        let settings = AttitudeTestSettings {
            step_at_s: 0.5,
            ..Default::default()
        };
        let step = Reference::attitude(AttitudeTest::Step, settings.clone());
        assert!(step.is_attitude_only());
        assert_eq!(step.setpoint(0, 0.4).attitude, [0.0; 3]);
        let s = step.setpoint(0, 0.5);
        assert_eq!(s.attitude, [1.0; 3]);
        assert_eq!(s.attitude_only, 1);
        assert_eq!(s.yaw, 1.0);
        let sine = Reference::attitude(AttitudeTest::Sine, settings);
        let s = sine.setpoint(0, 1.2);
        assert!(near(s.attitude[0], (1.2f64).sin(), 1e-15));
        assert_eq!(s.attitude[0], s.attitude[1]);
        assert_eq!(s.attitude[1], s.attitude[2]);
    }

    #[test]
    fn reference_from_the_scenario_flight_plan() {
        let src = r#"
name = "t"
[reference]
takeoff_at_s = 0.5
path_start_s = 3.0
[[experiments]]
name = "e"
kind = "tracking"
trajectories = ["figure-eight"]
controllers = ["lmpc"]
"#;
        let scenario = Scenario::parse(src).unwrap();
        let plan = &scenario.flights()[0];
        let r = Reference::new(plan).unwrap();
        assert_eq!(r.setpoint(0, 0.6).position, [0.0, 0.0, 1.0]);
        assert_eq!(r.setpoint(0, 2.9).position, [0.0, 0.0, 1.0]);
        assert!(near(r.setpoint(0, 3.0).position[0], 1.0, 1e-12));
        assert_eq!(r.duration_s(), 43.0);
    }

    #[test]
    fn bad_timing_is_rejected() {
        let t = ReferenceTiming {
            takeoff_at_s: 3.0,
            path_start_s: 2.0,
            ..timing()
        };
        let e = Reference::tracking(circle(), t).unwrap_err();
        assert!(e.to_string().contains("before take-off"), "{e}");
    }
}
