//! `[sweep]`: the distributions a sweep draws from, what each needs of the
//! scenario, and draws that would make it invalid — refused with key and line.

use super::super::*;
use super::MINIMAL;
use super::refused;

fn with(extra: &str) -> String {
    format!("{MINIMAL}\n{extra}")
}

#[test]
fn every_key_reads() {
    let src = with(
        r#"
[wind]
gusts = [{ at_s = 6.0, peak_m_s = [0.0, 4.0, 0.0], rise_s = 0.5 }]
[[pushes]]
at_s = 8.0
duration_s = 0.1
force_n = [5.0, 0.0, 0.0]
[sweep]
samples = 50
seed = 3
noise_seed = "fixed"
mass_scale = { uniform = [0.8, 1.2] }
inertia_scale = { normal = [1.0, 0.05] }
payload_kg = { uniform = [0.0, 0.3] }
payload_at_s = { uniform = [4.0, 6.0] }
wind_speed_m_s = { uniform = [0.0, 5.0] }
wind_direction_rad = { uniform = [-3.14, 3.14] }
turbulence_w20_m_s = { uniform = [1.0, 10.0] }
gust_at_s = { uniform = [3.0, 9.0] }
push_at_s = { uniform = [2.0, 9.0] }
push_scale = { uniform = [0.5, 2.0] }
"#,
    );
    let s = Scenario::parse(&src).expect("valid");
    let sweep = s.sweep.expect("[sweep]");
    assert_eq!((sweep.samples, sweep.seed), (50, 3));
    assert_eq!(sweep.drawn().count(), 10);
}

#[test]
fn a_draw_replaces_what_the_scenario_says() {
    let s = Scenario::parse(&with(
        "[wind]\nmean_m_s = [3.0, 0.0, 0.5]\ngusts = [{ at_s = 6.0, peak_m_s = [0.0, 4.0, 0.0], rise_s = 0.5 }, { at_s = 8.0, peak_m_s = [1.0, 0.0, 0.0], rise_s = 0.5 }]\n[mismatch]\nmass_kg = 2.0",
    ))
    .unwrap();
    let mut d = Draw::default();
    d.set(Parameter::WindDirection, std::f64::consts::FRAC_PI_2);
    d.set(Parameter::MassScale, 1.1);
    d.set(Parameter::GustAtS, 2.0);
    let drawn = d.apply(&s);
    let w = drawn.wind.mean_m_s;
    assert!(
        w[0].abs() < 1e-12 && (w[1] - 3.0).abs() < 1e-12,
        "speed kept, turned: {w:?}"
    );
    assert_eq!(w[2], 0.5, "vertical wind kept");
    assert_eq!(
        (drawn.mismatch.mass_scale, drawn.mismatch.mass_kg),
        (Some(1.1), None)
    );
    let at: Vec<f64> = drawn.wind.gusts.iter().map(|g| g.at_s).collect();
    assert_eq!(at, [2.0, 4.0], "the gusts move together");
}

#[test]
fn bad_distributions_are_refused_with_key_and_line() {
    let cases = [
        (
            "mass_scale = { uniform = [1.2, 0.8] }",
            "sweep.mass_scale.uniform",
            "low <= high",
        ),
        (
            "mass_scale = { normal = [1.0, -0.1] }",
            "sweep.mass_scale.normal",
            "sd >= 0",
        ),
        (
            "mass_scale = { uniform = [0.0, 1.2] }",
            "sweep.mass_scale",
            "leaves (0",
        ),
        (
            "mass_scale = { normal = [1.0, 0.4] }",
            "sweep.mass_scale",
            "narrow",
        ),
        (
            "wind_speed_m_s = { uniform = [-1.0, 2.0] }",
            "sweep.wind_speed_m_s",
            "leaves [0",
        ),
        (
            "mass_scale = { uniform = [nan, 1.0] }",
            "sweep.mass_scale.uniform",
            "finite",
        ),
        (
            "mass_scale = { beta = [1.0, 1.0] }",
            "sweep.mass_scale",
            "beta",
        ),
        ("samples = 0", "sweep.samples", "1..="),
        (
            "massscale = { uniform = [0.9, 1.1] }",
            "sweep.massscale",
            "unknown",
        ),
        (
            "noise_seed = \"sometimes\"",
            "sweep.noise_seed",
            "sometimes",
        ),
        (
            "start_roll_rad = { uniform = [-2.0, 0.0] }",
            "sweep.start_roll_rad",
            "leaves",
        ),
    ];
    for (line, key, says) in cases {
        let src = with(&format!("[sweep]\n{line}"));
        let e = refused(&src);
        assert_eq!(e.key, key, "{line}: {e}");
        assert!(e.message.contains(says), "{line}: {e}");
        assert!(e.line.is_some(), "{line}: no line in {e}");
    }
}

#[test]
fn what_a_draw_needs_of_the_scenario_is_checked() {
    let cases = [
        (
            "gust_at_s = { uniform = [1.0, 2.0] }",
            "sweep.gust_at_s",
            "gust",
        ),
        (
            "push_scale = { uniform = [1.0, 2.0] }",
            "sweep.push_scale",
            "push",
        ),
        (
            "start_pitch_rad = { uniform = [0.0, 0.5] }",
            "sweep.start_pitch_rad",
            "start",
        ),
        (
            "payload_kg = { uniform = [0.0, 0.5] }",
            "sweep.payload_kg",
            "payload_at_s",
        ),
        // The payload lands after the flights end (the 43 s circle).
        (
            "payload_kg = { uniform = [0.1, 0.2] }\npayload_at_s = { uniform = [5.0, 50.0] }",
            "sweep.payload_at_s",
            "at 50",
        ),
        // Six times the mass cannot hover on these rotors.
        (
            "mass_scale = { uniform = [1.0, 6.0] }",
            "sweep.mass_scale",
            "at 6",
        ),
    ];
    for (lines, key, says) in cases {
        let e = refused(&with(&format!("[sweep]\n{lines}")));
        assert_eq!(e.key, key, "{lines}: {e}");
        assert!(e.message.contains(says), "{lines}: {e}");
    }
}
