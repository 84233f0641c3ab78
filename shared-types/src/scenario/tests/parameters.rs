//! `[estimator.parameters]` and `[controllers.adaptive-fbl-lmpc]` from the
//! file: what is refused names its key, and the defaults are accepted.

use super::super::*;
use super::{MINIMAL, refused};

fn with_parameters(keys: &str) -> String {
    format!("{MINIMAL}\n[estimator.parameters]\n{keys}\n")
}

#[test]
fn the_parameter_estimator_settings_are_refused_by_key() {
    for (keys, key) in [
        ("memory_s = 0.0", "memory_s"),
        ("initial_sigma = -0.1", "initial_sigma"),
        ("sigma_floor = 0.5", "sigma_floor"),
        ("bounds = [1.2, 2.0]", "bounds"),
        ("bounds = [0.5, 0.9]", "bounds"),
        ("accel_noise_m_s2 = 0.0", "accel_noise_m_s2"),
        (
            "angular_accel_noise_rad_s2 = nan",
            "angular_accel_noise_rad_s2",
        ),
        ("excitation_rad_s2 = -1.0", "excitation_rad_s2"),
    ] {
        let e = refused(&with_parameters(keys));
        assert_eq!(e.key, format!("estimator.parameters.{key}"), "{keys}: {e}");
        assert!(e.line.is_some(), "{keys}: {e}");
    }
    let e = refused(&with_parameters("forgetting = 0.99"));
    assert!(e.message.contains("forgetting"), "{e}");
}

#[test]
fn the_adaptive_controller_has_settings_of_its_own_checked_like_the_others() {
    let s = Scenario::parse(&with_parameters("memory_s = 5.0")).unwrap();
    assert_eq!(s.estimator.parameters.memory_s, 5.0);
    assert_eq!(
        s.controllers.get(ControllerKind::AdaptiveFblLmpc),
        s.controllers.get(ControllerKind::FblLmpc),
        "the defaults are fbl-lmpc's"
    );
    let src = format!("{MINIMAL}\n[controllers.adaptive-fbl-lmpc]\nnc = 40\n");
    assert_eq!(refused(&src).key, "controllers.adaptive-fbl-lmpc.nc");
    let src = MINIMAL.replace(r#"["lmpc", "nmpc"]"#, r#"["adaptive-fbl-lmpc"]"#);
    let plan = &Scenario::parse(&src).unwrap().flights()[0];
    assert_eq!(plan.controller, ControllerKind::AdaptiveFblLmpc);
    assert!(plan.settings_for(ControllerKind::AdaptiveFblLmpc).is_some());
}
