//! What `Scenario::parse` refuses and warns about, key and line.
use super::*;

const MINIMAL: &str = r#"
name = "minimal"

[[experiments]]
name = "track"
kind = "tracking"
trajectories = ["circle"]
controllers = ["lmpc", "nmpc"]
"#;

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
fn unknown_key_names_key_and_line() {
    let src = MINIMAL.replace(
        "kind = \"tracking\"",
        "kind = \"tracking\"\ncolour = \"red\"",
    );
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.line, Some(7), "{e}");
    assert!(e.message.contains("colour"), "{e}");
}

#[test]
fn impossible_values_name_key_and_line() {
    let src = format!("{MINIMAL}\n[vehicle]\nmass_kg = -1.0\n");
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "vehicle.mass_kg");
    assert_eq!(e.line, Some(11), "{e}");

    let src = format!("{MINIMAL}\n[controllers.lmpc]\nnp = 3\nnc = 5\n");
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "controllers.lmpc.nc");
    assert_eq!(e.line, Some(12), "{e}");

    let src = format!("{MINIMAL}\n[controllers.nmpc]\nts_s = 0.0125\n");
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "controllers.nmpc.ts_s");
    assert!(e.message.contains("multiple"), "{e}");
}

#[test]
fn wrong_type_is_reported_with_line() {
    let src = format!("{MINIMAL}\n[plant]\nstep_s = \"fast\"\n");
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.line, Some(11), "{e}");
    assert!(e.key.contains("step_s"), "{e}");
}

#[test]
fn a_missing_field_names_its_table_and_the_field() {
    let src = MINIMAL.replace("kind = \"tracking\"\n", "");
    assert_ne!(src, MINIMAL);
    let e = Scenario::parse(&src).unwrap_err();
    assert_eq!(e.key, "experiments.kind", "{e}");
    let header = src
        .lines()
        .position(|l| l.trim() == "[[experiments]]")
        .unwrap()
        + 1;
    assert_eq!(e.line, Some(header), "{e}");
}

fn refused(src: &str) -> ScenarioError {
    match Scenario::parse(src) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e,
    }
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
fn graph_settings_that_become_waits_or_processes_are_bounded() {
    for (table, key, bad) in [
        ("graph", "tick_timeout_ms", "1e300"),
        ("graph", "tick_timeout_ms", "1e-9"),
        ("graph", "stop_grace_ms", "9223372036854775807"),
        ("graph", "parallel_flights", "100000"),
    ] {
        let src = format!("{MINIMAL}\n[{table}]\n{key} = {bad}\n");
        let e = refused(&src);
        assert_eq!(e.key, format!("{table}.{key}"), "{bad}: {e}");
        assert!(e.message.contains("within"), "{bad}: {e}");
        assert_eq!(e.line, Some(11), "{bad}: {e}");
    }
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
fn a_file_larger_than_the_cap_is_refused_before_parsing() {
    let src = format!("{MINIMAL}#{}\n", "x".repeat(MAX_SCENARIO_BYTES));
    let e = refused(&src);
    assert_eq!(e.key, "(file)", "{e}");
    assert!(e.message.contains("MiB"), "{e}");
}

#[test]
fn what_the_flight_would_fail_on_or_record_as_infinity_is_refused() {
    let circle = |body: &str| {
        format!(
            "{}\n[trajectories.c]\nkind = \"circle\"\n{body}\n",
            MINIMAL.replace(r#"["circle"]"#, r#"["c"]"#)
        )
    };
    let good = "radius_m = 1.0\nrate_rad_s = 0.5\nheight_m = 1.0\ncentre_m = [0.0, 0.0]";
    assert!(Scenario::parse(&circle(good)).is_ok());
    for (src, key) in [
        (
            format!("{MINIMAL}\n[reference]\nsmooth_entry = true\nsmooth_entry_s = 0.0\n"),
            "reference.smooth_entry_s",
        ),
        (
            format!("{MINIMAL}\n[reference]\nsample_s = 1e-300\n"),
            "reference.sample_s",
        ),
        (
            format!("{MINIMAL}\n[attitude_tests]\nstep_rad = 1e300\n"),
            "attitude_tests.step_rad",
        ),
        (
            format!("{MINIMAL}\n[attitude_tests]\nsine_amplitude_rad = -1e300\n"),
            "attitude_tests.sine_amplitude_rad",
        ),
        (
            format!("{MINIMAL}\n[attitude_tests]\nsine_rate_rad_s = 1e300\n"),
            "attitude_tests.sine_rate_rad_s",
        ),
        (
            circle(&good.replace("radius_m = 1.0", "radius_m = 1e300")),
            "trajectories.c.radius_m",
        ),
        (
            circle(&good.replace("rate_rad_s = 0.5", "rate_rad_s = 1e300")),
            "trajectories.c.rate_rad_s",
        ),
        (
            circle(&good.replace("[0.0, 0.0]", "[1e300, 0.0]")),
            "trajectories.c.centre_m",
        ),
        (
            circle(&good.replace("height_m = 1.0", "height_m = 1e300")),
            "trajectories.c.height_m",
        ),
        (
            format!(
                "{}\n[trajectories.w]\nkind = \"waypoints\"\npoints = [{{ t_s = 0.0, position_m = [1e300, 0.0, 1.0] }}]\n",
                MINIMAL.replace(r#"["circle"]"#, r#"["w"]"#)
            ),
            "trajectories.w.points[0]",
        ),
        (
            format!("{MINIMAL}\n[plant]\nstep_s = 1e-9\n"),
            "plant.step_s",
        ),
    ] {
        let e = refused(&src);
        assert_eq!(e.key, key, "{e}");
        assert!(e.line.is_some(), "{e}");
    }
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
fn a_heading_beyond_half_a_turn_is_accepted() {
    let src = format!(
        "{}\n[trajectories.turn]\nkind = \"waypoints\"\npoints = [{{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }}, {{ t_s = 10.0, position_m = [0.0, 0.0, 1.0], yaw_rad = 6.28 }}]\n",
        MINIMAL.replace(r#"["circle"]"#, r#"["turn"]"#)
    );
    let s = Scenario::parse(&src).unwrap();
    assert!(s.warnings(&src).is_empty(), "{:?}", s.warnings(&src));
}

#[test]
fn waypoints_far_outside_the_envelope_or_too_fast_are_warnings() {
    let with = |points: &str| {
        format!(
            "{}\n[trajectories.far]\nkind = \"waypoints\"\npoints = [{points}]\n",
            MINIMAL.replace(r#"["circle"]"#, r#"["far"]"#)
        )
    };
    let src = with(
        "{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }, { t_s = 10.0, position_m = [5000.0, 0.0, 1.0] }",
    );
    let w = Scenario::parse(&src).unwrap().warnings(&src);
    assert!(
        w.iter()
            .any(|w| w.key == "trajectories.far.points[1]" && w.message.contains("envelope")),
        "{w:?}"
    );
    assert!(w.iter().any(|w| w.message.contains("m/s")), "{w:?}");
    assert!(w.iter().all(|w| w.line == Some(12)), "{w:?}");
    let src = with(
        "{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }, { t_s = 1.0, position_m = [20.0, 0.0, 1.0] }",
    );
    let w = Scenario::parse(&src).unwrap().warnings(&src);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].message.contains("20 m/s"), "{w:?}");
    assert!(w[0].to_string().starts_with("line 12, column "), "{}", w[0]);
}

#[test]
fn the_shipped_scenarios_give_no_warnings() {
    for src in [
        include_str!("../../../scenarios/thesis.toml"),
        include_str!("../../../scenarios/circle.toml"),
        include_str!("../../../scenarios/swap-and-kill.toml"),
    ] {
        let s = Scenario::parse(src).unwrap();
        assert!(s.warnings(src).is_empty(), "{:?}", s.warnings(src));
    }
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
