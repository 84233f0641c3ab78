//! The wind of one flight (docs/robustness.md, 'Wind kinds'): the sum of a
//! constant part, steps, a sinusoid, 1 − cos gusts and Dryden turbulence,
//! world frame, m/s. It is a function of time and the seed alone, held over
//! each plant step from the step's start: [`Wind`] yields one value per
//! plant step, and never reads the flown state.

use crate::dryden::Dryden;
use shared_types::scenario::{FlightPlan, FlightReference, Gust, TrajectorySpec, WindSettings};
use std::f64::consts::PI;

#[derive(Debug, Clone)]
pub struct Wind {
    settings: WindSettings,
    turbulence: Option<Dryden>,
    step_s: f64,
    /// Index of the next plant step.
    step: u64,
}

impl Wind {
    /// The wind of `plan`'s flight, on its plant step.
    pub fn for_flight(plan: &FlightPlan) -> Self {
        Self::new(&plan.wind, reference_altitude_m(plan), plan.plant.step_s)
    }

    /// `default_altitude_m` is the turbulence's altitude when its settings
    /// give none.
    pub fn new(settings: &WindSettings, default_altitude_m: f64, step_s: f64) -> Self {
        Self {
            settings: settings.clone(),
            turbulence: settings
                .turbulence
                .as_ref()
                .map(|t| Dryden::new(t, settings.mean_m_s, default_altitude_m, step_s)),
            step_s,
            step: 0,
        }
    }

    pub fn turbulence(&self) -> Option<&Dryden> {
        self.turbulence.as_ref()
    }

    /// The wind at `t` without the turbulence (a series over plant steps,
    /// see [`Iterator::next`]).
    pub fn at(&self, t: f64) -> [f64; 3] {
        let s = &self.settings;
        let mut w = s.mean_m_s;
        for step in s.steps.iter().filter(|st| t >= st.at_s) {
            add(&mut w, step.change_m_s, 1.0);
        }
        if let Some(sin) = &s.sinusoid {
            let k = (2.0 * PI * t / sin.period_s + sin.phase_rad).sin();
            add(&mut w, sin.amplitude_m_s, k);
        }
        for g in &s.gusts {
            add(&mut w, g.peak_m_s, gust_shape(g, t));
        }
        w
    }
}

impl Iterator for Wind {
    type Item = [f64; 3];

    /// The wind over the next plant step, turbulence included.
    fn next(&mut self) -> Option<[f64; 3]> {
        let mut w = self.at(self.step as f64 * self.step_s);
        if let Some(d) = &mut self.turbulence {
            add(&mut w, d.velocity_m_s(), 1.0);
            d.step();
        }
        self.step += 1;
        Some(w)
    }
}

fn add(w: &mut [f64; 3], v: [f64; 3], k: f64) {
    for (a, b) in w.iter_mut().zip(v) {
        *a += k * b;
    }
}

/// Fraction of the peak a gust has at `t`: (1 − cos(π τ/d))/2 rising over
/// d = `rise_s`, 1 over `hold_s`, falling back the same way.
fn gust_shape(g: &Gust, t: f64) -> f64 {
    let tau = t - g.at_s;
    let d = g.rise_s;
    let ramp = |x: f64| 0.5 * (1.0 - (PI * x / d).cos());
    if tau < 0.0 || tau >= 2.0 * d + g.hold_s {
        0.0
    } else if tau < d {
        ramp(tau)
    } else if tau < d + g.hold_s {
        1.0
    } else {
        ramp(2.0 * d + g.hold_s - tau)
    }
}

/// The altitude a flight is flown at, m: its path's height (a helix's
/// start, the highest waypoint); 0 for attitude tests, which the turbulence
/// floors at 10 ft.
fn reference_altitude_m(plan: &FlightPlan) -> f64 {
    match &plan.reference {
        FlightReference::Path { spec, .. } => match spec {
            TrajectorySpec::Circle { height_m, .. } => *height_m,
            TrajectorySpec::Helix { start_height_m, .. } => *start_height_m,
            TrajectorySpec::FigureEight { height_m, .. } => *height_m,
            TrajectorySpec::Waypoints { points } => {
                points.iter().map(|p| p.position_m[2]).fold(0.0, f64::max)
            }
        },
        FlightReference::Attitude(_) => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::scenario::{WindSinusoid, WindStep};

    #[test]
    fn the_parts_add_up_as_written() {
        let settings = WindSettings {
            mean_m_s: [1.0, 0.0, 0.0],
            steps: vec![WindStep {
                at_s: 2.0,
                change_m_s: [0.0, 3.0, 0.0],
            }],
            sinusoid: Some(WindSinusoid {
                amplitude_m_s: [0.0, 0.0, 2.0],
                period_s: 0.5,
                phase_rad: 0.0,
            }),
            gusts: vec![Gust {
                at_s: 5.0,
                peak_m_s: [4.0, 0.0, 0.0],
                rise_s: 0.5,
                hold_s: 1.0,
            }],
            turbulence: None,
        };
        let wind = Wind::new(&settings, 3.0, 0.001);
        let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(wind.at(0.0), [1.0, 0.0, 0.0]));
        // A quarter period of the sinusoid: its full amplitude (and 0 at
        // the whole and half periods below).
        assert!(close(wind.at(0.125), [1.0, 0.0, 2.0]));
        assert!(close(wind.at(2.0), [1.0, 3.0, 0.0]));
        // Half-way up the gust's rise: half its peak; held; half-way down; gone.
        assert!(close(wind.at(5.25), [3.0, 3.0, 0.0]));
        assert!(close(wind.at(6.0), [5.0, 3.0, 0.0]));
        assert!(close(wind.at(6.75), [3.0, 3.0, 0.0]));
        assert!(close(wind.at(7.0), [1.0, 3.0, 0.0]));
        let steps: Vec<[f64; 3]> = wind.take(2001).collect();
        assert_eq!(steps[2000], Wind::new(&settings, 3.0, 0.001).at(2.0));
    }

    #[test]
    fn a_gust_without_hold_is_one_full_pulse() {
        let g = Gust {
            at_s: 1.0,
            peak_m_s: [1.0, 0.0, 0.0],
            rise_s: 0.5,
            hold_s: 0.0,
        };
        for (t, want) in [(0.9, 0.0), (1.25, 0.5), (1.5, 1.0), (1.75, 0.5), (2.0, 0.0)] {
            assert!((gust_shape(&g, t) - want).abs() < 1e-12, "t = {t}");
        }
    }
}
