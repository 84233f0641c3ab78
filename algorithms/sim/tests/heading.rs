//! A heading is an angle: a turn through ±π is like any other turn. The
//! vehicle follows a waypoint heading from 0 to 6.28 rad (a whole turn) with
//! every MPC, and to ±4 rad (through ±π), inside the flight envelope.

use quadmpc_sim::fly;
use shared_types::ControllerKind;
use shared_types::scenario::Scenario;
use std::f64::consts::{PI, TAU};

fn turn(final_yaw: f64, controller: ControllerKind) -> String {
    format!(
        r#"
name = "heading"
[reference]
duration_s = 14.0
[trajectories.turn]
kind = "waypoints"
points = [
  {{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }},
  {{ t_s = 10.0, position_m = [0.0, 0.0, 1.0], yaw_rad = {final_yaw} }},
]
[[experiments]]
name = "turn"
kind = "tracking"
trajectories = ["turn"]
controllers = ["{}"]
"#,
        controller.name()
    )
}

/// The shortest angle from `b` to `a`.
fn angle_between(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(TAU) - PI
}

#[test]
#[allow(
    clippy::approx_constant,
    reason = "6.28 is the heading a scenario gives, not 2π"
)]
fn a_heading_that_turns_through_pi_is_followed_by_every_mpc() {
    for final_yaw in [6.28, 4.0, -4.0] {
        for controller in ControllerKind::MPC {
            let src = turn(final_yaw, controller);
            let s = Scenario::parse(&src).unwrap();
            let plan = s.flights().remove(0);
            let r = fly(&plan, None).unwrap();
            let what = format!("{} to {final_yaw} rad", controller.name());
            assert!(r.divergence.is_none(), "{what}: {:?}", r.divergence);
            assert_eq!(r.telemetry.len() as u64, plan.ticks(), "{what}");
            // Through the turn the heading stays close to its reference.
            let worst = r
                .telemetry
                .iter()
                .map(|row| angle_between(row.ref_yaw_rad, row.yaw_rad).abs())
                .fold(0.0, f64::max);
            assert!(worst < 0.2, "{what}: heading {worst} rad off its reference");
            let last = r.telemetry.last().unwrap();
            assert!(
                angle_between(final_yaw, last.yaw_rad).abs() < 0.02,
                "{what}: ends at {} rad",
                last.yaw_rad
            );
            // Turning does not move it: the position loop rotates with the heading.
            assert!(
                last.x_m.hypot(last.y_m) < 0.05 && (last.z_m - 1.0).abs() < 0.05,
                "{what}: drifted to {:?}",
                (last.x_m, last.y_m, last.z_m)
            );
        }
    }
}
