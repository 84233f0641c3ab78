//! Offset-free control against the disturbances of docs/robustness.md: a
//! push, a wind step through drag and a payload taken on, each struck at
//! 3 s while the vehicle holds (0, 0, 3) m, flown with and without
//! offset-free control (`offset_free = [false, true]`), recovery measured by
//! `quadmpc_metrics::recovery`. The thesis's position gains (scenarios/thesis.toml).

use quadmpc_metrics::recovery;
use quadmpc_sim::fly;
use shared_types::outputs::Recovery;
use shared_types::scenario::Scenario;

/// When each disturbance strikes, s.
const T0_S: f64 = 3.0;

/// A hold at 3 m from 0 to 10 s, started there, with `disturbance` (TOML
/// sections) and `estimator` (lines of `[estimator]`).
fn scenario(controller: &str, estimator: &str, disturbance: &str) -> String {
    format!(
        r#"
name = "offset-free"
{disturbance}

[estimator]
accel_disturbance_state = true
{estimator}

[position]
tilt_limit_rad = 0.5
speed_limit_m_s = 5.0
integral_limit = 2.0

[position.gains]
x = {{ outer = {{ kp = 2.0, ki = 0.0, kd = 0.0 }}, inner = {{ kp = 0.6, ki = 0.05, kd = 0.0 }} }}
y = {{ outer = {{ kp = 2.0, ki = 0.0, kd = 0.0 }}, inner = {{ kp = 0.6, ki = 0.05, kd = 0.0 }} }}
z = {{ outer = {{ kp = 3.0, ki = 0.0, kd = 0.0 }}, inner = {{ kp = 15.0, ki = 0.0, kd = 0.0 }} }}

[reference]
duration_s = 10.0
takeoff_at_s = 0.0
path_start_s = 0.0

[trajectories.hold]
kind = "waypoints"
points = [
  {{ t_s = 0.0, position_m = [0.0, 0.0, 3.0] }},
  {{ t_s = 10.0, position_m = [0.0, 0.0, 3.0] }},
]

[[experiments]]
name = "hold"
kind = "tracking"
trajectories = ["hold"]
controllers = ["{controller}"]
offset_free = [false, true]
start = {{ position_m = [0.0, 0.0, 3.0] }}
"#
    )
}

const PUSH: &str = r#"
[[pushes]]
at_s = 3.0
duration_s = 0.2
force_n = [8.0, 0.0, -8.0]
"#;

/// 8 m/s along x from 3 s on, through 0.25 N·s/m of drag: 2 N.
const WIND_STEP: &str = r#"
[vehicle]
drag_force_n_s_m = [0.25, 0.25, 0.1]

[wind]
steps = [{ at_s = 3.0, change_m_s = [8.0, 0.0, 0.0] }]
"#;

/// 0.3 kg on a 1.6 kg vehicle the controllers still think weighs 1.6 kg.
const PAYLOAD: &str = r#"
[mismatch]
payloads = [{ at_s = 3.0, mass_kg = 0.3 }]
"#;

/// Recovery after T0 without and with offset-free control, and the mean z
/// error over the last 3 s (from T0 + 4 s).
fn both(controller: &str, estimator: &str, disturbance: &str) -> [(Recovery, f64); 2] {
    let src = scenario(controller, estimator, disturbance);
    let flights = Scenario::parse(&src).unwrap().flights();
    assert_eq!(flights.len(), 2);
    let [off, on] = [&flights[0], &flights[1]].map(|plan| {
        let r = fly(plan, None).unwrap();
        assert!(r.divergence.is_none(), "{}: {:?}", plan.name, r.divergence);
        let rec = recovery(&r.telemetry, T0_S, 2.0).unwrap();
        let late = recovery(&r.telemetry, T0_S + 4.0, 3.0).unwrap();
        eprintln!(
            "{:<34} peak {:.3} m (z {:.3}), back within 5 cm after {}, mean z error {:+.4} m over 2 s, {:+.4} m late",
            plan.name,
            rec.peak_err_m,
            rec.peak_err_z_m,
            rec.back_within_s.map_or("never".into(), |s| format!("{s:.2} s")),
            rec.mean_err_z_m.unwrap(),
            late.mean_err_z_m.unwrap(),
        );
        (rec, late.mean_err_z_m.unwrap())
    });
    assert!(on.0.peak_err_m > 0.0 && off.0.peak_err_m > 0.0);
    [off, on]
}

/// Every attitude controller in both estimator modes.
fn each(disturbance: &str, check: impl Fn(&str, [(Recovery, f64); 2])) {
    for controller in ["lmpc", "fbl-lmpc", "nmpc"] {
        for mode in ["truth", "kalman"] {
            let what = format!("{controller}, {mode}");
            check(
                &what,
                both(controller, &format!("mode = \"{mode}\""), disturbance),
            );
        }
    }
}

#[test]
fn a_payload_leaves_the_loop_its_offset_and_offset_free_control_removes_it() {
    // Without integral action on z the loop holds the extra weight Δm·g
    // with its proportional gains: e_z = Δm·g / (kp_outer · kp_inner).
    let offset = 0.3 * 9.81 / (3.0 * 15.0);
    each(PAYLOAD, |what, [(off, off_late), (on, on_late)]| {
        assert!(
            (off_late - offset).abs() < 0.02 * offset,
            "{what}: {off_late} m below, expected {offset}"
        );
        assert_eq!(off.back_within_s, None, "{what}");
        assert!(
            on_late.abs() < 0.002,
            "{what}: {on_late} m with offset-free"
        );
        assert!(
            on.peak_err_z_m < off.peak_err_z_m,
            "{what}: {on:?} vs {off:?}"
        );
    });
}

#[test]
fn a_wind_step_is_held_closer_and_left_sooner_with_offset_free_control() {
    each(WIND_STEP, |what, [(off, _), (on, _)]| {
        assert!(on.peak_err_m < off.peak_err_m, "{what}: {on:?} vs {off:?}");
        let back = on.back_within_s.expect("offset-free is back within 5 cm");
        assert!(
            off.back_within_s.is_none_or(|t| back < t),
            "{what}: {on:?} vs {off:?}"
        );
    });
}

#[test]
fn a_push_throws_the_vehicle_less_far_with_offset_free_control() {
    // The estimate rises while the push lasts and the loop leans against
    // it; after the push it decays, and the loop leans against a force that
    // is gone: offset-free comes back later. Both come back.
    each(PUSH, |what, [(off, _), (on, _)]| {
        assert!(on.peak_err_m < off.peak_err_m, "{what}: {on:?} vs {off:?}");
        for r in [off, on] {
            assert!(r.back_within_s.is_some_and(|t| t < 2.0), "{what}: {r:?}");
        }
    });
}
