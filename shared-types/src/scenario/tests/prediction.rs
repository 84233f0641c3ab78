//! `prediction`: the NMPC's prediction model, the thesis's by default.

use super::super::*;
use super::MINIMAL;

#[test]
fn the_rigid_body_prediction_is_accepted_and_the_thesis_model_is_the_default() {
    let src = format!("{MINIMAL}\n[controllers.nmpc]\nprediction = \"rigid-body\"\n");
    let s = Scenario::parse(&src).expect("accepted");
    assert_eq!(s.controllers.nmpc.prediction, NmpcPrediction::RigidBody);
    let default = Scenario::parse(MINIMAL).unwrap();
    for kind in ControllerKind::MPC {
        let mpc = default.controllers.get(kind).unwrap();
        assert_eq!(mpc.prediction, NmpcPrediction::Thesis, "{kind}");
    }
}

#[test]
fn an_unknown_prediction_model_is_refused_by_key_and_line() {
    let src = format!("{MINIMAL}\n[controllers.nmpc]\nprediction = \"quaternion\"\n");
    let e = super::refused(&src);
    assert!(
        e.key.contains("prediction") || e.message.contains("prediction"),
        "{e}"
    );
    assert!(e.line.is_some(), "{e}");
}
