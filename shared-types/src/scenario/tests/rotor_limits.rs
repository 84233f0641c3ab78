//! `rotor_limits` and the FBL+LMPC keys it needs.

use super::super::*;
use super::{MINIMAL, refused};

fn with_controllers(section: &str) -> String {
    format!("{MINIMAL}\n{section}\n")
}

#[test]
fn coupled_rotor_limits_on_an_fbl_lmpc_that_clips_are_refused() {
    for kind in ["fbl-lmpc", "adaptive-fbl-lmpc"] {
        let e = refused(&with_controllers(&format!(
            "[controllers.{kind}]\nrotor_limits = \"coupled\""
        )));
        assert_eq!(e.key, format!("controllers.{kind}.rotor_limits"), "{e}");
        assert!(e.message.contains("state-dependent"), "{e}");
        assert!(e.line.is_some(), "{e}");
    }
}

#[test]
fn coupled_rotor_limits_are_accepted_where_they_can_be_held() {
    let src = with_controllers(
        "[controllers.lmpc]\nrotor_limits = \"coupled\"\n\
         [controllers.nmpc]\nrotor_limits = \"coupled\"\n\
         [controllers.fbl-lmpc]\nrotor_limits = \"coupled\"\ninput_limits = \"state-dependent\"",
    );
    let s = Scenario::parse(&src).expect("accepted");
    assert_eq!(s.controllers.lmpc.rotor_limits, RotorLimits::Coupled);
    assert_eq!(s.controllers.fbl_lmpc.rotor_limits, RotorLimits::Coupled);
    // The default stays the thesis's boxes.
    assert_eq!(
        Scenario::parse(MINIMAL)
            .unwrap()
            .controllers
            .nmpc
            .rotor_limits,
        RotorLimits::Boxes
    );
}
