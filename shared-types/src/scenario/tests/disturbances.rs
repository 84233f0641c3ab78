//! `[wind]`, `[[pushes]]` and `[mismatch]`: the shape the scenarios are
//! written in, and what is refused, key and line.

use super::super::*;
use super::MINIMAL;
use super::refused;

/// Every key of the three sections, as docs/scenarios.md shows them.
const ALL: &str = r#"
[wind]
mean_m_s = [1.0, 0.0, 0.0]
steps = [{ at_s = 5.0, change_m_s = [3.0, 0.0, 0.0] }]
sinusoid = { amplitude_m_s = [1.0, 0.0, 0.0], period_s = 4.0, phase_rad = 0.0 }
gusts = [{ at_s = 6.0, peak_m_s = [0.0, 4.0, 0.0], rise_s = 0.5, hold_s = 1.0 }]
[wind.turbulence]
intensity = "light"
altitude_m = 3.0
seed = 1

[[pushes]]
at_s = 8.0
duration_s = 0.1
force_n = [5.0, 0.0, 0.0]
torque_nm = [0.0, 0.0, 0.0]

[mismatch]
mass_scale = 1.2
inertia_scale = [1.1, 1.1, 1.1]
arm_length_scale = 1.0
kf_scale = 1.0
km_scale = 1.0
[[mismatch.payloads]]
at_s = 5.0
mass_kg = 0.3
inertia_kg_m2 = [0.0, 0.0, 0.0]
"#;

fn with(extra: &str) -> String {
    format!("{MINIMAL}\n{extra}")
}

#[test]
fn every_key_is_read_and_reaches_the_flights() {
    let s = Scenario::parse(&with(ALL)).unwrap();
    let plan = s.flights().remove(0);
    assert_eq!(plan.wind.steps[0].change_m_s, [3.0, 0.0, 0.0]);
    assert_eq!(plan.wind.gusts[0].hold_s, 1.0);
    let t = plan.wind.turbulence.as_ref().unwrap();
    assert!((t.resolved_w20_m_s() - 15.0 * 1852.0 / 3600.0).abs() < 1e-12);
    assert_eq!(plan.pushes[0].force_n, [5.0, 0.0, 0.0]);
    // The controllers keep [vehicle]; the plant flies 1.2 times its mass,
    // and 0.3 kg more from 5 s on.
    let nominal = &plan.vehicle;
    assert_eq!(nominal, &VehicleParams::default());
    let plant = plan.plant_vehicle();
    assert!((plant.mass_kg - 1.2 * nominal.mass_kg).abs() < 1e-12);
    assert!((plant.inertia_kg_m2[2] - 1.1 * nominal.inertia_kg_m2[2]).abs() < 1e-12);
    let later = plan.mismatch.vehicle_at(nominal, 5.0);
    assert!((later.mass_kg - plant.mass_kg - 0.3).abs() < 1e-12);
}

#[test]
fn without_the_sections_a_flight_is_as_before() {
    let plan = Scenario::parse(MINIMAL).unwrap().flights().remove(0);
    assert!(!plan.wind.is_set());
    assert!(plan.pushes.is_empty());
    assert_eq!(plan.plant_vehicle(), plan.vehicle);
    // A plan written before these fields existed still reads.
    let mut json: serde_json::Value = serde_json::to_value(&plan).unwrap();
    for key in ["wind", "pushes", "mismatch"] {
        json.as_object_mut().unwrap().remove(key);
    }
    assert_eq!(serde_json::from_value::<FlightPlan>(json).unwrap(), plan);
}

#[test]
fn absolute_values_replace_the_nominal_ones() {
    let src = with(
        "[mismatch]\nmass_kg = 2.0\nkf_n_per_rpm2 = 5e-7\ninertia_kg_m2 = [0.03, 0.03, 0.04]\n",
    );
    let plant = Scenario::parse(&src).unwrap().flights()[0].plant_vehicle();
    assert_eq!(
        (plant.mass_kg, plant.kf_n_per_rpm2, plant.inertia_kg_m2),
        (2.0, 5e-7, [0.03, 0.03, 0.04])
    );
}

#[test]
fn impossible_disturbances_are_refused_with_key_and_line() {
    let cases = [
        // A plant vehicle, or one with its payload, that cannot hover.
        (
            "[mismatch]\nmass_scale = 3.0\n",
            "mismatch.mass_scale",
            "cannot lift",
        ),
        (
            "[mismatch]\nkf_scale = 0.3\n",
            "mismatch.kf_scale",
            "cannot lift",
        ),
        (
            "[mismatch]\n[[mismatch.payloads]]\nat_s = 1.0\nmass_kg = 2.5\n",
            "mismatch.payloads[0].mass_kg",
            "cannot lift",
        ),
        (
            "[mismatch]\nmass_scale = 1.1\nmass_kg = 1.7\n",
            "mismatch.mass_kg",
            "not both",
        ),
        (
            "[mismatch]\ninertia_scale = [1.0, 0.0, 1.0]\n",
            "mismatch.inertia_scale",
            "> 0",
        ),
        (
            "[mismatch]\narm_length_m = -0.2\n",
            "mismatch.arm_length_m",
            "> 0",
        ),
        ("[mismatch]\nkm_scale = nan\n", "mismatch.km_scale", "> 0"),
        (
            "[mismatch]\n[[mismatch.payloads]]\nat_s = 1.0\nmass_kg = -0.1\n",
            "mismatch.payloads[0].mass_kg",
            ">= 0",
        ),
        // Times outside the flight (43 s by default), negative durations.
        (
            "[[pushes]]\nat_s = 50.0\nduration_s = 0.1\n",
            "pushes[0].at_s",
            "not within",
        ),
        (
            "[[pushes]]\nat_s = -1.0\nduration_s = 0.1\n",
            "pushes[0].at_s",
            ">= 0",
        ),
        (
            "[[pushes]]\nat_s = 1.0\nduration_s = -0.1\n",
            "pushes[0].duration_s",
            "> 0",
        ),
        (
            "[[pushes]]\nat_s = 1.0\nduration_s = 0.1\nforce_n = [inf, 0.0, 0.0]\n",
            "pushes[0].force_n",
            "finite",
        ),
        (
            "[wind]\nsteps = [{ at_s = 43.0, change_m_s = [1.0, 0.0, 0.0] }]\n",
            "wind.steps[0].at_s",
            "not within",
        ),
        (
            "[wind]\ngusts = [{ at_s = 1.0, peak_m_s = [1.0, 0.0, 0.0], rise_s = 0.5, hold_s = -1.0 }]\n",
            "wind.gusts[0].hold_s",
            ">= 0",
        ),
        (
            "[wind]\ngusts = [{ at_s = 1.0, peak_m_s = [1.0, 0.0, 0.0], rise_s = 0.0 }]\n",
            "wind.gusts[0].rise_s",
            "> 0",
        ),
        (
            "[wind]\nsinusoid = { amplitude_m_s = [1.0, 0.0, 0.0], period_s = 0.0 }\n",
            "wind.sinusoid.period_s",
            "> 0",
        ),
        (
            "[wind]\nmean_m_s = [nan, 0.0, 0.0]\n",
            "wind.mean_m_s",
            "finite",
        ),
        (
            "[wind]\nmean_m_s = [1e6, 0.0, 0.0]\n",
            "wind.mean_m_s",
            "within",
        ),
        (
            "[mismatch]\n[[mismatch.payloads]]\nat_s = 60.0\nmass_kg = 0.1\n",
            "mismatch.payloads[0].at_s",
            "not within",
        ),
        // Turbulence: one intensity, known, at a low altitude.
        (
            "[wind.turbulence]\nseed = 2\n",
            "wind.turbulence",
            "intensity",
        ),
        (
            "[wind.turbulence]\nintensity = \"light\"\nw20_m_s = 7.7\n",
            "wind.turbulence.w20_m_s",
            "not both",
        ),
        (
            "[wind.turbulence]\nw20_m_s = -1.0\n",
            "wind.turbulence.w20_m_s",
            "within",
        ),
        (
            "[wind.turbulence]\nintensity = \"gale\"\n",
            "wind.turbulence.intensity",
            "unknown variant",
        ),
        (
            "[wind.turbulence]\nintensity = \"severe\"\naltitude_m = 500.0\n",
            "wind.turbulence.altitude_m",
            "1000 ft",
        ),
        (
            "[vehicle]\ndrag_quadratic_n_s2_m2 = [-0.1, 0.0, 0.0]\n",
            "vehicle.drag_quadratic_n_s2_m2",
            ">= 0",
        ),
    ];
    for (extra, key, says) in cases {
        let src = with(extra);
        let e = refused(&src);
        assert_eq!(e.key, key, "{extra}: {e}");
        assert!(e.message.contains(says), "{extra}: {e}");
        assert!(e.line.is_some(), "{extra}: {e}");
    }
}

#[test]
fn a_time_must_fall_within_every_experiment() {
    let src = format!(
        "{MINIMAL}\n[[experiments]]\nname = \"short\"\nkind = \"tracking\"\ntrajectories = [\"circle\"]\ncontrollers = [\"lmpc\"]\nduration_s = 5.0\n\n[[pushes]]\nat_s = 8.0\nduration_s = 0.1\n"
    );
    let e = refused(&src);
    assert_eq!(e.key, "pushes[0].at_s");
    assert!(e.message.contains("experiments[1] 'short' (5 s)"), "{e}");
    assert_eq!(
        e.line,
        Some(src.lines().position(|l| l == "at_s = 8.0").unwrap() + 1)
    );
}
