//! The plant's dynamics, signs and disturbances.

use super::*;

fn hover_state(p: &VehicleParams, z: f64) -> VehicleState {
    VehicleState {
        position: [0.0, 0.0, z],
        rotor_rpm: [p.hover_rpm(); 4],
        ..Default::default()
    }
}

#[test]
fn hover_is_an_equilibrium_at_3093_rpm() {
    let p = VehicleParams::default();
    for model in [PlantModel::Thesis, PlantModel::Full] {
        let mut plant = Plant::new(model, &p, 0.001, false).with_state(&hover_state(&p, 2.0));
        for _ in 0..100 {
            plant.advance([p.weight_n(), 0.0, 0.0, 0.0], 0.01);
        }
        let s = plant.state();
        assert!(
            (s.position[2] - 2.0).abs() < 1e-9,
            "{model:?} drifted to {:?}",
            s.position
        );
        assert!(s.velocity.iter().all(|v| v.abs() < 1e-9));
        assert!(s.rotor_rpm.iter().all(|r| (r - 3093.0).abs() < 1.0));
    }
}

#[test]
fn free_fall_with_zero_thrust() {
    let p = VehicleParams::default();
    for model in [PlantModel::Thesis, PlantModel::Full] {
        let mut plant = Plant::new(model, &p, 0.001, false).with_state(&hover_state(&p, 100.0));
        plant.advance([0.0; 4], 2.0);
        let s = plant.state();
        let expected = 100.0 - 0.5 * p.gravity_m_s2 * 4.0;
        assert!(
            (s.position[2] - expected).abs() < 1e-9,
            "{model:?}: z = {}",
            s.position[2]
        );
        assert!((s.velocity[2] + 2.0 * p.gravity_m_s2).abs() < 1e-9);
    }
}

#[test]
fn the_ground_carries_the_vehicle() {
    let p = VehicleParams::default();
    let mut plant = Plant::new(PlantModel::Thesis, &p, 0.001, false);
    plant.advance([0.5 * p.weight_n(), 0.0, 0.0, 0.0], 1.0);
    assert_eq!(plant.state().position[2], 0.0);
}

/// Positive pitch accelerates towards +x, positive roll towards −y
/// (docs/conventions.md, 'Frames').
#[test]
fn tilt_signs() {
    let p = VehicleParams::default();
    for model in [PlantModel::Thesis, PlantModel::Full] {
        for (attitude, axis, sign) in [([0.0, 0.1, 0.0], 0, 1.0), ([0.1, 0.0, 0.0], 1, -1.0)] {
            let start = VehicleState {
                attitude,
                ..hover_state(&p, 5.0)
            };
            let mut plant = Plant::new(model, &p, 0.001, false).with_state(&start);
            plant.advance([p.weight_n() * 1.2, 0.0, 0.0, 0.0], 0.2);
            let v = plant.state().velocity[axis];
            assert!(v * sign > 0.01, "{model:?} {attitude:?}: velocity {v}");
        }
    }
}

/// Positive torques turn the vehicle positively about each body axis.
#[test]
fn torque_signs() {
    let p = VehicleParams::default();
    for model in [PlantModel::Thesis, PlantModel::Full] {
        for axis in 0..3 {
            let mut u = [p.weight_n(), 0.0, 0.0, 0.0];
            u[axis + 1] = 0.1;
            let mut plant = Plant::new(model, &p, 0.001, false).with_state(&hover_state(&p, 5.0));
            plant.advance(u, 0.1);
            let s = plant.state();
            assert!(
                s.attitude[axis] > 0.0,
                "{model:?} axis {axis}: {:?}",
                s.attitude
            );
            for other in (0..3).filter(|o| *o != axis) {
                assert!(s.attitude[other].abs() < 1e-12);
            }
        }
    }
}

/// The trace of an interval holds its fine steps: the last is the state at
/// its end, and a swing out and back (a torque, then the opposite one) that
/// ends near where it began keeps its peak.
#[test]
fn the_trace_of_an_interval_keeps_what_its_end_state_does_not() {
    let p = VehicleParams::default();
    for model in [PlantModel::Thesis, PlantModel::Full] {
        let mut plant = Plant::new(model, &p, 0.001, true).with_state(&hover_state(&p, 5.0));
        plant.advance([p.weight_n(), 0.05, 0.0, 0.0], 0.05);
        let peak_before = plant.state().attitude[0];
        plant.advance([p.weight_n(), -0.05, 0.0, 0.0], 0.1);
        let (t, end) = (plant.trace(), plant.state().attitude);
        assert_eq!((t.samples, t.step_s), (100, 0.001), "{model:?}");
        assert!(
            t.max[0] > peak_before && t.max[0] > end[0] + 1e-4,
            "{model:?} {t:?}"
        );
        assert!(t.min[0] <= end[0] && end[0] <= t.max[0]);
        assert!(t.mean_sq[0] >= t.mean[0] * t.mean[0], "{t:?}");
        assert!(
            t.min[2].abs().max(t.max[2].abs()) < 1e-12,
            "yaw barely moves"
        );
    }
}

#[test]
fn attitude_only_freezes_translation() {
    let p = VehicleParams::default();
    let mut plant = Plant::new(PlantModel::Thesis, &p, 0.001, true);
    // Torques need spinning rotors: the mixer cannot make them at zero thrust.
    plant.advance([p.weight_n(), 0.2, 0.2, 0.05], 1.0);
    let s = plant.state();
    assert_eq!(s.position, [0.0; 3]);
    assert!(s.attitude.iter().all(|a| *a > 0.0));
}

#[test]
fn rotor_lag_delays_the_thrust() {
    let p = VehicleParams {
        rotor_time_constant_s: 0.05,
        ..Default::default()
    };
    let mut plant =
        Plant::new(PlantModel::Full, &p, 0.001, false).with_state(&hover_state(&p, 5.0));
    let u = plant.advance([1.3 * p.weight_n(), 0.0, 0.0, 0.0], 0.05);
    // After one time constant the rotors have covered ~63 % of the step in speed.
    let target = Mixer::new(&p).rotor_speeds([1.3 * p.weight_n(), 0.0, 0.0, 0.0])[0];
    let frac = (plant.state().rotor_rpm[0] - p.hover_rpm()) / (target - p.hover_rpm());
    assert!((frac - 0.632).abs() < 0.01, "{frac}");
    assert!(u[0] < 1.3 * p.weight_n());
}

#[test]
fn thesis_and_full_plants_agree_for_small_motions() {
    let p = VehicleParams::default();
    let start = hover_state(&p, 3.0);
    let mut a = Plant::new(PlantModel::Thesis, &p, 0.001, false).with_state(&start);
    let mut b = Plant::new(PlantModel::Full, &p, 0.001, false).with_state(&start);
    let u = [p.weight_n(), 0.01, -0.01, 0.002];
    a.advance(u, 0.2);
    b.advance(u, 0.2);
    let (sa, sb) = (a.state(), b.state());
    for i in 0..3 {
        assert!(
            (sa.attitude[i] - sb.attitude[i]).abs() < 1e-4,
            "{sa:?} {sb:?}"
        );
    }
}

/// The plan of a one-flight scenario with `extra` sections.
fn plan(model: &str, extra: &str) -> FlightPlan {
    let src = format!(
        "name = \"t\"\n[plant]\nmodel = \"{model}\"\n{extra}\n\
         [[experiments]]\nname = \"e\"\nkind = \"tracking\"\ntrajectories = [\"circle\"]\ncontrollers = [\"lmpc\"]\n"
    );
    shared_types::scenario::Scenario::parse(&src)
        .unwrap()
        .flights()
        .remove(0)
}

/// The plant of `plan`, hovering level at 5 m.
fn hovering(plan: &FlightPlan) -> Plant {
    Plant::for_flight(plan).with_state(&hover_state(&plan.plant_vehicle(), 5.0))
}

const MODELS: [&str; 2] = ["thesis", "full"];

#[test]
fn a_steady_wind_pulls_a_hovering_vehicle_by_the_drag_on_its_airspeed() {
    let w: Vector3<f64> = Vector3::new(3.0, -2.0, 0.0);
    let (kt, kq) = (Vector3::new(0.25, 0.3, 0.1), Vector3::new(0.05, 0.04, 0.0));
    let extra = "[vehicle]\ndrag_force_n_s_m = [0.25, 0.3, 0.1]\n\
                 drag_quadratic_n_s2_m2 = [0.05, 0.04, 0.0]\n[wind]\nmean_m_s = [3.0, -2.0, 0.0]\n";
    for model in MODELS {
        let plan = plan(model, extra);
        let m = plan.vehicle.mass_kg;
        let mut plant = hovering(&plan);
        // One plant step.
        let h = 0.001;
        plant.advance([plan.vehicle.weight_n(), 0.0, 0.0, 0.0], h);
        // At rest in the air: v_a = −w, so F = K_t·w + K_q·|w|·w.
        let force = kt.component_mul(&w) + kq.component_mul(&w) * w.norm();
        let v: Vector3<f64> = Vector3::from(plant.state().velocity);
        assert!(
            (v / h * m - force).norm() < 1e-3 * force.norm(),
            "{model}: {v} vs {force}"
        );
        assert_eq!(plant.wind_m_s(), [3.0, -2.0, 0.0]);
    }
}

#[test]
fn a_linear_drag_carries_the_vehicle_towards_the_wind_speed_exponentially() {
    let extra =
        "[vehicle]\ndrag_force_n_s_m = [0.25, 0.25, 0.1]\n[wind]\nmean_m_s = [4.0, 0.0, 0.0]\n";
    for model in MODELS {
        let plan = plan(model, extra);
        let mut plant = hovering(&plan);
        plant.advance([plan.vehicle.weight_n(), 0.0, 0.0, 0.0], 2.0);
        let want = 4.0 * (1.0 - (-0.25 * 2.0 / plan.vehicle.mass_kg).exp());
        let v = plant.state().velocity;
        assert!((v[0] - want).abs() < 1e-9, "{model}: {v:?} vs {want}");
        assert!(v[1].abs() < 1e-12 && v[2].abs() < 1e-12, "{model}: {v:?}");
    }
}

#[test]
fn a_push_changes_the_momentum_by_its_impulse_whatever_the_step() {
    // Starts and ends inside plant steps of 1 ms.
    let (at, d) = (0.0105, 0.0333);
    let push = |what: &str| format!("[[pushes]]\nat_s = {at}\nduration_s = {d}\n{what}\n");
    for model in MODELS {
        let flight = plan(model, &push("force_n = [5.0, 0.0, -2.0]"));
        let v = &flight.vehicle;
        let mut plant = hovering(&flight);
        plant.advance([v.weight_n(), 0.0, 0.0, 0.0], 0.1);
        let s = plant.state();
        assert!(
            (s.velocity[0] - 5.0 * d / v.mass_kg).abs() < 1e-9,
            "{model}: {s:?}"
        );
        assert!(
            (s.velocity[2] + 2.0 * d / v.mass_kg).abs() < 1e-9,
            "{model}: {s:?}"
        );
        assert_eq!(s.attitude, [0.0; 3]);
        // A torque's angular impulse, read as soon as it ends.
        let turned = plan(model, &push("torque_nm = [0.02, 0.0, 0.0]"));
        let mut plant = hovering(&turned);
        plant.advance([v.weight_n(), 0.0, 0.0, 0.0], 0.044);
        let roll_rate = plant.state().body_rates[0];
        let want = 0.02 * d / v.inertia_kg_m2[0];
        assert!(
            (roll_rate - want).abs() < 1e-9 * want.max(1.0),
            "{model}: {roll_rate} vs {want}"
        );
    }
}

#[test]
fn a_payload_raises_the_hover_thrust_from_its_time_on() {
    let extra = "[mismatch]\n[[mismatch.payloads]]\nat_s = 0.5\nmass_kg = 0.3\n";
    for model in MODELS {
        let plan = plan(model, extra);
        let v = &plan.vehicle;
        let heavier = (v.mass_kg + 0.3) * v.gravity_m_s2;
        let (mut same, mut more) = (hovering(&plan), hovering(&plan));
        for k in 0..100 {
            same.advance([v.weight_n(), 0.0, 0.0, 0.0], 0.01);
            let thrust = if k < 50 { v.weight_n() } else { heavier };
            more.advance([thrust, 0.0, 0.0, 0.0], 0.01);
        }
        // The nominal hover thrust sinks the loaded vehicle at 0.3 g/(m + 0.3).
        let a = 0.3 * v.gravity_m_s2 / (v.mass_kg + 0.3);
        let z = same.state().position[2];
        assert!(
            (z - (5.0 - 0.5 * a * 0.25)).abs() < 1e-9,
            "{model}: z = {z}"
        );
        let held = more.state();
        assert!((held.position[2] - 5.0).abs() < 1e-9, "{model}: {held:?}");
        assert!((more.params().mass_kg - v.mass_kg - 0.3).abs() < 1e-12);
    }
}

#[test]
fn the_plant_flies_the_mismatched_vehicle_and_reports_what_the_nominal_one_knows() {
    let plan = plan("thesis", "[mismatch]\nkf_scale = 1.1\nmass_scale = 1.05\n");
    let v = &plan.vehicle;
    let mut plant = hovering(&plan);
    let applied = plant.advance([v.weight_n(), 0.0, 0.0, 0.0], 0.5);
    // Nominal rotor speeds on rotors 10 % stronger lift 1.1/1.05 of the weight.
    let a = v.gravity_m_s2 * (1.1 / 1.05 - 1.0);
    let z = plant.state().position[2];
    assert!((z - (5.0 + 0.5 * a * 0.25)).abs() < 1e-9, "z = {z}");
    assert!((applied[0] - v.weight_n()).abs() < 1e-9, "{applied:?}");
}

#[test]
fn without_disturbances_the_flight_plant_is_the_plant_of_its_vehicle() {
    for model in MODELS {
        let plan = plan(model, "");
        let start = hover_state(&plan.vehicle, 5.0);
        let mut a = Plant::for_flight(&plan).with_state(&start);
        let mut b = Plant::new(plan.plant.model, &plan.vehicle, 0.001, false).with_state(&start);
        for k in 0..200 {
            let u = [
                plan.vehicle.weight_n() * 1.01,
                0.01 * (k as f64).sin(),
                -0.005,
                0.002,
            ];
            assert_eq!(a.advance(u, 0.01), b.advance(u, 0.01));
            assert_eq!(a.state(), b.state(), "{model} tick {k}");
        }
        assert_eq!(a.wind_m_s(), [0.0; 3]);
    }
}

#[test]
fn the_turbulence_does_not_depend_on_how_the_vehicle_flies() {
    let plan = plan(
        "full",
        "[wind]\nmean_m_s = [2.0, 1.0, 0.0]\n[wind.turbulence]\nintensity = \"moderate\"\nseed = 3\n",
    );
    let (mut calm, mut busy) = (hovering(&plan), hovering(&plan));
    let w = plan.vehicle.weight_n();
    let mut varied = false;
    for k in 0..300 {
        calm.advance([w, 0.0, 0.0, 0.0], 0.01);
        busy.advance([1.3 * w, 0.05, -0.05, 0.01 * (k % 7) as f64], 0.01);
        assert_eq!(calm.wind_m_s(), busy.wind_m_s(), "tick {k}");
        varied |= calm.wind_m_s() != [2.0, 1.0, 0.0];
    }
    assert!(varied);
    assert_ne!(calm.state().position, busy.state().position);
}
