//! An experiment's own start state, step size and rotor limits.

use super::super::*;
use super::{MINIMAL, refused};

fn with(extra: &str) -> String {
    format!("{MINIMAL}{extra}\n")
}

#[test]
fn impossible_starts_and_steps_are_refused_by_key_and_line() {
    for (extra, key) in [
        (
            "start = { attitude_rad = [1.6, 0.0, 0.0], position_m = [0.0, 0.0, 3.0] }",
            "experiments[0].start.attitude_rad",
        ),
        (
            "start = { position_m = [0.0, 0.0, -1.0] }",
            "experiments[0].start.position_m",
        ),
        (
            "start = { position_m = [900.0, 0.0, 3.0] }",
            "experiments[0].start.position_m",
        ),
        (
            "start = { velocity_m_s = [nan, 0.0, 0.0] }",
            "experiments[0].start.velocity_m_s",
        ),
        ("step_rad = 1.6", "experiments[0].step_rad"),
        ("step_rad = inf", "experiments[0].step_rad"),
        ("rotor_limits = \"loose\"", "experiments.rotor_limits"),
    ] {
        let e = refused(&with(extra));
        assert_eq!(e.key, key, "{extra}: {e}");
        assert_eq!(e.line, Some(9), "{extra}: {e}");
    }
}

#[test]
fn overrides_reach_the_flights_of_their_experiment_only() {
    let src = format!(
        "{}\n[[experiments]]\nname = \"steps\"\nkind = \"attitude\"\ntests = [\"step\"]\n\
         controllers = [\"lmpc\", \"nmpc\"]\nstep_rad = 0.5\nrotor_limits = \"coupled\"\n\
         start = {{ position_m = [0.0, 0.0, 2.0], attitude_rad = [0.3, 0.0, 0.0] }}\n",
        MINIMAL
    );
    let flights = Scenario::parse(&src).unwrap().flights();
    let (track, steps): (Vec<_>, Vec<_>) = flights.iter().partition(|f| f.experiment == "track");
    for f in &track {
        assert_eq!(
            f.attitude_tests.step_rad,
            AttitudeTestSettings::default().step_rad
        );
        assert!(f.mpc.values().all(|s| s.rotor_limits == RotorLimits::Boxes));
        assert!(f.start.is_none());
    }
    for f in &steps {
        assert_eq!(f.attitude_tests.step_rad, 0.5);
        assert!(
            f.mpc
                .values()
                .all(|s| s.rotor_limits == RotorLimits::Coupled)
        );
        assert_eq!(f.start.as_ref().unwrap().attitude_rad, [0.3, 0.0, 0.0]);
        assert!(f.beyond_thesis());
    }
    assert!(track.iter().all(|f| !f.beyond_thesis()));
}
