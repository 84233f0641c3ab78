//! `rotor_limits`: accepted on every MPC, whatever else its section says,
//! and the thesis's boxes by default.

use super::super::*;
use super::MINIMAL;

#[test]
fn coupled_rotor_limits_are_accepted_on_every_mpc_with_any_fbl_input_limits() {
    let src = format!(
        "{MINIMAL}\n[controllers.lmpc]\nrotor_limits = \"coupled\"\n\
         [controllers.nmpc]\nrotor_limits = \"coupled\"\n\
         [controllers.fbl-lmpc]\nrotor_limits = \"coupled\"\ninput_limits = \"clip\"\n\
         [controllers.adaptive-fbl-lmpc]\nrotor_limits = \"coupled\"\n\
         input_limits = \"state-dependent\"\n"
    );
    let s = Scenario::parse(&src).expect("accepted");
    for kind in ControllerKind::MPC {
        let mpc = s.controllers.get(kind).unwrap();
        assert_eq!(mpc.rotor_limits, RotorLimits::Coupled, "{kind}");
    }
    let default = Scenario::parse(MINIMAL).unwrap();
    for kind in ControllerKind::MPC {
        let mpc = default.controllers.get(kind).unwrap();
        assert_eq!(mpc.rotor_limits, RotorLimits::Boxes, "{kind}");
    }
}

#[test]
fn an_unknown_kind_of_rotor_limits_is_refused_by_key() {
    let src = format!("{MINIMAL}\n[controllers.lmpc]\nrotor_limits = \"per-rotor\"\n");
    let e = super::refused(&src);
    assert!(
        e.key.contains("rotor_limits") || e.message.contains("rotor_limits"),
        "{e}"
    );
    assert!(e.line.is_some(), "{e}");
}
