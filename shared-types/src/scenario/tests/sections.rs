//! Each section checks itself with keys relative to it; the scenario puts
//! the section's path in front.

use super::super::*;
use super::MINIMAL;

#[test]
fn a_section_names_its_own_key_and_the_scenario_puts_the_section_in_front() {
    let plant = PlantSettings {
        step_s: 0.0,
        ..Default::default()
    };
    assert_eq!(plant.validate().unwrap_err().key, "step_s");
    let graph = GraphSettings {
        parallel_flights: 0,
        ..Default::default()
    };
    assert_eq!(graph.validate().unwrap_err().key, "parallel_flights");
    let mut s = Scenario::parse(MINIMAL).unwrap();
    s.graph = graph;
    assert_eq!(s.validate().unwrap_err().key, "graph.parallel_flights");
}

#[test]
fn a_sample_time_is_checked_against_the_plant_step_it_is_given() {
    let lmpc = MpcSettings::default();
    assert!(lmpc.validate(0.001).is_ok());
    let e = lmpc.validate(0.003).unwrap_err();
    assert_eq!(e.key, "ts_s");
    assert!(e.message.contains("whole multiple"), "{e:?}");
}

#[test]
fn an_event_without_an_action_is_refused_as_the_event_itself() {
    let ev = Event {
        at: 1.0,
        swap: None,
        kill: None,
        freeze: None,
    };
    let e = ev.validate(10.0).unwrap_err().within("events[0]");
    assert_eq!(e.key, "events[0]");
    assert_eq!(e.within("experiments[2]").key, "experiments[2].events[0]");
}

#[test]
fn a_finding_about_another_section_keeps_its_full_path() {
    let e = Invalid::at("reference.duration_s", "too long").within("experiments[0]");
    assert_eq!(e.key, "reference.duration_s");
    let src = format!("{MINIMAL}\n[reference]\nduration_s = 1.0\n");
    let located = e.located(&src);
    assert_eq!((located.line, located.column), (Some(11), Some(14)));
    assert_eq!(
        located.to_string(),
        "line 11, column 14: reference.duration_s: too long"
    );
}
