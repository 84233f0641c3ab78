//! Offset-free control: the estimator's disturbance keys, the experiments'
//! `offset_free` list and the disturbance estimate it needs.

use super::super::*;
use super::{MINIMAL, refused};

/// MINIMAL with `[estimator]` lines before the experiment, and `extra` in it.
fn scenario(estimator: &str, extra: &str) -> String {
    let (head, experiment) = MINIMAL.split_once("[[experiments]]").unwrap();
    format!("{head}[estimator]\n{estimator}\n\n[[experiments]]{experiment}{extra}\n")
}

const OBSERVED: &str = "mode = \"truth\"\naccel_disturbance_state = true";

#[test]
fn disturbance_keys_out_of_range_are_refused_by_name() {
    for (line, key) in [
        (
            "accel_disturbance_walk_sigma_m_s2 = -0.1",
            "estimator.accel_disturbance_walk_sigma_m_s2",
        ),
        (
            "accel_disturbance_filter_s = -1.0",
            "estimator.accel_disturbance_filter_s",
        ),
        (
            "accel_disturbance_filter_s = nan",
            "estimator.accel_disturbance_filter_s",
        ),
    ] {
        let e = refused(&scenario(line, ""));
        assert_eq!(e.key, key, "{line}: {e}");
        assert_eq!(e.line, Some(5), "{line}: {e}");
    }
}

#[test]
fn offset_free_without_a_disturbance_estimate_is_refused() {
    let e = refused(&scenario("", "offset_free = [false, true]"));
    assert_eq!(e.key, "experiments[0].offset_free", "{e}");
    assert!(e.message.contains("accel_disturbance_state"), "{e}");
    // Set for the whole scenario, the position loop's key is named.
    let src = scenario("", "").replace(
        "[[experiments]]",
        "[position]\noffset_free = true\n\n[[experiments]]",
    );
    assert_eq!(refused(&src).key, "position.offset_free");
    // A Kalman state without a random walk never moves from 0.
    let e = refused(&scenario(
        "accel_disturbance_state = true\naccel_disturbance_walk_sigma_m_s2 = 0.0",
        "offset_free = [true]",
    ));
    assert_eq!(e.key, "experiments[0].offset_free", "{e}");
    // With the estimate, both are flown; a list of only `false` needs none.
    for (estimator, list) in [
        (OBSERVED, "offset_free = [true]"),
        ("accel_disturbance_state = true", "offset_free = [true]"),
        ("", "offset_free = [false]"),
    ] {
        Scenario::parse(&scenario(estimator, list)).unwrap();
    }
}

#[test]
fn the_list_flies_both_ways_and_names_the_offset_free_flights() {
    let s = Scenario::parse(&scenario(OBSERVED, "offset_free = [false, true]")).unwrap();
    let flights = s.flights();
    let names: Vec<&str> = flights.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "track/circle/lmpc",
            "track/circle/nmpc",
            "track/circle/lmpc/offset-free",
            "track/circle/nmpc/offset-free",
        ]
    );
    for f in &flights {
        let on = f.name.ends_with("/offset-free");
        assert_eq!(f.position.offset_free, on, "{}", f.name);
        assert!(f.mpc.values().all(|m| m.offset_free == on), "{}", f.name);
        // The estimator is the same either way.
        assert_eq!(f.estimator, s.estimator);
    }
}

#[test]
fn without_the_list_names_and_settings_are_the_scenarios() {
    let src = scenario(OBSERVED, "").replace(
        "[[experiments]]",
        "[position]\noffset_free = true\n\n[controllers.lmpc]\noffset_free = true\n\n[[experiments]]",
    );
    let flights = Scenario::parse(&src).unwrap().flights();
    assert_eq!(flights[0].name, "track/circle/lmpc");
    assert!(flights[0].position.offset_free);
    assert!(flights[0].mpc[&ControllerKind::Lmpc].offset_free);
    assert!(!flights[0].mpc[&ControllerKind::Nmpc].offset_free);
}

#[test]
fn an_offset_free_entry_listed_twice_is_refused() {
    let e = refused(&scenario(OBSERVED, "offset_free = [true, false, true]"));
    assert_eq!(e.key, "experiments[0].offset_free[2]", "{e}");
    assert!(e.message.contains("offset_free[0]"), "{e}");
}
