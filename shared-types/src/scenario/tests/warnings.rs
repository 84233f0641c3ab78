//! What is flown with a warning instead of refused.

use super::super::*;
use super::MINIMAL;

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
        include_str!("../../../../scenarios/thesis.toml"),
        include_str!("../../../../scenarios/circle.toml"),
        include_str!("../../../../scenarios/swap-and-kill.toml"),
    ] {
        let s = Scenario::parse(src).unwrap();
        assert!(s.warnings(src).is_empty(), "{:?}", s.warnings(src));
    }
}

#[test]
fn a_rigid_body_prediction_on_the_thesis_plant_is_a_warning() {
    let experiment = format!("{MINIMAL}prediction = \"rigid-body\"\n");
    let w = Scenario::parse(&experiment).unwrap().warnings(&experiment);
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(w[0].key, "experiments[0].prediction");
    assert_eq!(w[0].line, Some(9));
    assert!(w[0].message.contains("plant.model"), "{}", w[0].message);
    let section = format!("{MINIMAL}\n[controllers.nmpc]\nprediction = \"rigid-body\"\n");
    let w = Scenario::parse(&section).unwrap().warnings(&section);
    assert_eq!(w[0].key, "controllers.nmpc.prediction");
    // On the full plant it is the model flown.
    let full = format!("{section}\n[plant]\nmodel = \"full\"\n");
    assert!(Scenario::parse(&full).unwrap().warnings(&full).is_empty());
}
