//! The expansion into flights: their names, how many, how long, their events.

use super::super::*;
use super::MINIMAL;
use super::refused;

#[test]
fn minimal_scenario_expands_to_flights() {
    let s = Scenario::parse(MINIMAL).unwrap();
    let flights = s.flights();
    assert_eq!(flights.len(), 2);
    assert_eq!(flights[0].name, "track/circle/lmpc");
    assert_eq!(flights[1].flying().np, 20);
    assert_eq!(flights[0].ticks(), 4300);
    assert_eq!(flights[0].substeps(0.001), 10);
}

#[test]
fn a_controller_listed_twice_is_refused_naming_both_entries() {
    let src = MINIMAL.replace(r#"["lmpc", "nmpc"]"#, r#"["lmpc", "nmpc", "lmpc"]"#);
    let e = refused(&src);
    assert_eq!(e.key, "experiments[0].controllers[2]", "{e}");
    assert!(
        e.message.contains("track/circle/lmpc") && e.message.contains("controllers[0]"),
        "{e}"
    );
    assert_eq!(e.line, Some(8), "{e}");
}

#[test]
fn a_sigma_listed_twice_is_refused_naming_both_entries() {
    let src = format!("{MINIMAL}disturbance_sigma_rad = [0.02, 0.0, 0.020]\n");
    let e = refused(&src);
    assert_eq!(e.key, "experiments[0].disturbance_sigma_rad[2]", "{e}");
    assert!(e.message.contains("disturbance_sigma_rad[0]"), "{e}");
}

#[test]
fn a_trajectory_listed_twice_is_refused() {
    let src = MINIMAL.replace(r#"["circle"]"#, r#"["circle", "helix", "circle"]"#);
    assert_eq!(refused(&src).key, "experiments[0].trajectories[2]");
}

#[test]
fn names_are_one_plain_segment_of_a_flight_name() {
    let long = "x".repeat(300);
    for (name, why) in [
        ("a\u{0}b", "control character"),
        ("tab\there", "control character"),
        (long.as_str(), "at most"),
        (".hidden", "'.'"),
        ("x/circle", "'/'"),
        ("", "empty"),
    ] {
        let escaped = toml::Value::String(name.to_string()).to_string();
        let src = MINIMAL.replace(r#"name = "track""#, &format!("name = {escaped}"));
        let e = refused(&src);
        assert_eq!(e.key, "experiments[0].name", "{name:?}: {e}");
        assert!(e.message.contains(why), "{name:?}: {e}");
        assert_eq!(e.line, Some(5), "{name:?}: {e}");
    }
    let src = format!(
        "{MINIMAL}\n[trajectories.\"fast\\u0000\"]\nkind = \"waypoints\"\npoints = [{{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }}]\n"
    );
    let e = refused(&src);
    assert!(e.key.starts_with("trajectories."), "{e}");
    assert!(e.message.contains("control character"), "{e}");
}

#[test]
fn a_flight_too_long_to_keep_in_memory_is_refused_with_its_cost() {
    let src = format!("{MINIMAL}\n[reference]\nduration_s = 1e9\n");
    let e = refused(&src);
    assert_eq!(e.key, "reference.duration_s", "{e}");
    assert_eq!(e.line, Some(11), "{e}");
    assert!(
        e.message.starts_with("duration_s = 1e9 s is 1e11 ticks"),
        "{e}"
    );
    assert!(e.message.contains("TB of telemetry"), "{e}");
    assert!(e.message.contains("the limit is"), "{e}");
    let src = format!("{MINIMAL}duration_s = 1e9\n");
    assert_eq!(refused(&src).key, "experiments[0].duration_s");
}

#[test]
fn an_experiment_of_too_many_flights_is_refused() {
    let sigmas: Vec<String> = (0..200)
        .map(|i| format!("{}", f64::from(i) * 1e-3))
        .collect();
    let src = format!(
        "{}disturbance_sigma_rad = [{}]\nposition_feedforward = [true, false]\n",
        MINIMAL
            .replace(r#"["lmpc", "nmpc"]"#, r#"["lmpc", "nmpc", "fbl-lmpc"]"#)
            .replace(r#"["circle"]"#, r#"["circle", "helix", "figure-eight"]"#)
            .replace("[[experiments]]", "[[experiments]]\nduration_s = 1.0"),
        sigmas.join(", ")
    );
    let mut text = src.clone();
    for i in 1..3 {
        text.push_str(
            &src[src.find("[[experiments]]").unwrap()..]
                .replace(r#"name = "track""#, &format!(r#"name = "track{i}""#)),
        );
    }
    let e = refused(&text);
    assert!(e.key.starts_with("experiments"), "{e}");
    assert!(
        e.message.contains("flights") && e.message.contains("limit"),
        "{e}"
    );
}

#[test]
fn an_experiment_with_more_events_than_a_flight_can_take_is_refused() {
    let events: Vec<String> = (0..=MAX_EVENTS)
        .map(|i| {
            format!(
                "{{ at = {}, kill = \"plant\" }}",
                f64::from(i as u32) * 0.001
            )
        })
        .collect();
    let src = format!("{MINIMAL}events = [{}]\n", events.join(", "));
    let e = refused(&src);
    assert_eq!(e.key, "experiments[0].events", "{e}");
    assert!(e.message.contains("at most 100"), "{e}");
}

#[test]
fn events_need_exactly_one_action() {
    let src = MINIMAL.replace(
        "controllers = [\"lmpc\", \"nmpc\"]",
        "controllers = [\"lmpc\"]\nevents = [{ at = 5.0 }]",
    );
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "experiments[0].events[0]", "{e}");
}
