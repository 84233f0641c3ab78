//! Settings that become timers, processes, or numbers a flight cannot record.

use super::super::*;
use super::MINIMAL;
use super::refused;

#[test]
fn graph_settings_that_become_waits_or_processes_are_bounded() {
    for (table, key, bad) in [
        ("graph", "tick_timeout_ms", "1e300"),
        ("graph", "tick_timeout_ms", "1e-9"),
        ("graph", "stop_grace_ms", "9223372036854775807"),
        ("graph", "parallel_flights", "100000"),
    ] {
        let src = format!("{MINIMAL}\n[{table}]\n{key} = {bad}\n");
        let e = refused(&src);
        assert_eq!(e.key, format!("{table}.{key}"), "{bad}: {e}");
        assert!(e.message.contains("within"), "{bad}: {e}");
        assert_eq!(e.line, Some(11), "{bad}: {e}");
    }
}

#[test]
fn what_the_flight_would_fail_on_or_record_as_infinity_is_refused() {
    let circle = |body: &str| {
        format!(
            "{}\n[trajectories.c]\nkind = \"circle\"\n{body}\n",
            MINIMAL.replace(r#"["circle"]"#, r#"["c"]"#)
        )
    };
    let good = "radius_m = 1.0\nrate_rad_s = 0.5\nheight_m = 1.0\ncentre_m = [0.0, 0.0]";
    assert!(Scenario::parse(&circle(good)).is_ok());
    for (src, key) in [
        (
            format!("{MINIMAL}\n[reference]\nsmooth_entry = true\nsmooth_entry_s = 0.0\n"),
            "reference.smooth_entry_s",
        ),
        (
            format!("{MINIMAL}\n[reference]\nsample_s = 1e-300\n"),
            "reference.sample_s",
        ),
        (
            format!("{MINIMAL}\n[attitude_tests]\nstep_rad = 1e300\n"),
            "attitude_tests.step_rad",
        ),
        (
            format!("{MINIMAL}\n[attitude_tests]\nsine_amplitude_rad = -1e300\n"),
            "attitude_tests.sine_amplitude_rad",
        ),
        (
            format!("{MINIMAL}\n[attitude_tests]\nsine_rate_rad_s = 1e300\n"),
            "attitude_tests.sine_rate_rad_s",
        ),
        (
            circle(&good.replace("radius_m = 1.0", "radius_m = 1e300")),
            "trajectories.c.radius_m",
        ),
        (
            circle(&good.replace("rate_rad_s = 0.5", "rate_rad_s = 1e300")),
            "trajectories.c.rate_rad_s",
        ),
        (
            circle(&good.replace("[0.0, 0.0]", "[1e300, 0.0]")),
            "trajectories.c.centre_m",
        ),
        (
            circle(&good.replace("height_m = 1.0", "height_m = 1e300")),
            "trajectories.c.height_m",
        ),
        (
            format!(
                "{}\n[trajectories.w]\nkind = \"waypoints\"\npoints = [{{ t_s = 0.0, position_m = [1e300, 0.0, 1.0] }}]\n",
                MINIMAL.replace(r#"["circle"]"#, r#"["w"]"#)
            ),
            "trajectories.w.points[0]",
        ),
        (
            format!("{MINIMAL}\n[plant]\nstep_s = 1e-9\n"),
            "plant.step_s",
        ),
    ] {
        let e = refused(&src);
        assert_eq!(e.key, key, "{e}");
        assert!(e.line.is_some(), "{e}");
    }
}
