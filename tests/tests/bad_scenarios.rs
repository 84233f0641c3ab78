//! Wrong scenario files through the real command line: each class of
//! mistake gives one message naming the key and its line, a non-zero exit
//! from both `quadmpc check` and `quadmpc run`, and no run directory. What
//! only might go wrong (a path the vehicle cannot follow) is a warning that
//! `check`, `run` and the report all show. See docs/scenarios.md.

use quadmpc_tests::{Run, bin_dir};
use std::process::Command;
use std::time::{Duration, Instant};

const BASE: &str = r#"name = "bad-input"

[reference]
duration_s = 3.0

[[experiments]]
name = "circle"
kind = "tracking"
trajectories = ["circle"]
controllers = ["lmpc"]
"#;

struct Case {
    what: &'static str,
    text: String,
    key: &'static str,
    /// A piece of the line the error must point at.
    at: &'static str,
}

fn appended(table: &str) -> String {
    format!("{BASE}\n{table}\n")
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            what: "unknown key",
            text: appended("[vehicle]\nmass_kgg = 1.0"),
            key: "vehicle.mass_kgg",
            at: "mass_kgg",
        },
        Case {
            what: "wrong type",
            text: BASE.replace("duration_s = 3.0", "duration_s = \"long\""),
            key: "reference.duration_s",
            at: "duration_s",
        },
        Case {
            what: "missing value",
            text: BASE.replace("kind = \"tracking\"\n", ""),
            key: "experiments.kind",
            at: "[[experiments]]",
        },
        Case {
            what: "mass <= 0",
            text: appended("[vehicle]\nmass_kg = 0.0"),
            key: "vehicle.mass_kg",
            at: "mass_kg",
        },
        Case {
            what: "NaN",
            text: appended("[vehicle]\nmass_kg = nan"),
            key: "vehicle.mass_kg",
            at: "mass_kg",
        },
        Case {
            what: "Nc > Np",
            text: appended("[controllers.lmpc]\nnp = 3\nnc = 5"),
            key: "controllers.lmpc.nc",
            at: "nc = 5",
        },
        Case {
            what: "horizon 0",
            text: appended("[controllers.lmpc]\nnp = 0"),
            key: "controllers.lmpc.np",
            at: "np = 0",
        },
        Case {
            what: "Ts <= 0",
            text: appended("[controllers.lmpc]\nts_s = -0.01"),
            key: "controllers.lmpc.ts_s",
            at: "ts_s",
        },
        Case {
            what: "Ts not a multiple of the plant step",
            text: appended("[controllers.lmpc]\nts_s = 0.0125"),
            key: "controllers.lmpc.ts_s",
            at: "ts_s",
        },
        Case {
            what: "tilt limit outside (0, pi/2)",
            text: appended("[position]\ntilt_limit_rad = 2.0"),
            key: "position.tilt_limit_rad",
            at: "tilt_limit_rad",
        },
        Case {
            what: "rotors too weak to lift the vehicle",
            text: appended("[vehicle]\nmax_rotor_rpm = 1000.0"),
            key: "vehicle.max_rotor_rpm",
            at: "max_rotor_rpm",
        },
        Case {
            what: "an event without an action",
            text: BASE.replace(
                "controllers = [\"lmpc\"]",
                "controllers = [\"lmpc\"]\nevents = [{ at = 1.0 }]",
            ),
            key: "experiments[0].events[0]",
            at: "events",
        },
        Case {
            what: "a controller listed twice (both flights would write one file)",
            text: BASE.replace(r#"["lmpc"]"#, r#"["lmpc", "lmpc"]"#),
            key: "experiments[0].controllers[1]",
            at: r#"["lmpc", "lmpc"]"#,
        },
        Case {
            what: "a sigma listed twice",
            text: BASE.replace(
                r#"controllers = ["lmpc"]"#,
                "controllers = [\"lmpc\"]\ndisturbance_sigma_rad = [0.02, 0.020]",
            ),
            key: "experiments[0].disturbance_sigma_rad[1]",
            at: "disturbance_sigma_rad",
        },
        Case {
            what: "an experiment name with a NUL byte",
            text: BASE.replace(r#"name = "circle""#, r#"name = "cir\u0000cle""#),
            key: "experiments[0].name",
            at: "cir\\u0000cle",
        },
        Case {
            what: "an experiment name of 300 characters",
            text: BASE.replace(
                r#"name = "circle""#,
                &format!("name = \"{}\"", "c".repeat(300)),
            ),
            key: "experiments[0].name",
            at: "ccccc",
        },
        Case {
            what: "an experiment name starting with '.'",
            text: BASE.replace(r#"name = "circle""#, r#"name = ".circle""#),
            key: "experiments[0].name",
            at: ".circle",
        },
        Case {
            what: "a trajectory name with '/'",
            text: appended(
                "[trajectories.\"a/b\"]\nkind = \"circle\"\nradius_m = 1.0\nrate_rad_s = 0.3\nheight_m = 1.0\ncentre_m = [0.0, 0.0]",
            ),
            key: "trajectories.a/b",
            at: "[trajectories.",
        },
        Case {
            what: "a tick timeout too long to be a Duration",
            text: appended("[graph]\ntick_timeout_ms = 1e300"),
            key: "graph.tick_timeout_ms",
            at: "tick_timeout_ms",
        },
        Case {
            what: "a stop grace period of centuries",
            text: appended("[graph]\nstop_grace_ms = 9223372036854775807"),
            key: "graph.stop_grace_ms",
            at: "stop_grace_ms",
        },
        Case {
            what: "a flight whose telemetry cannot fit in memory",
            text: BASE.replace("duration_s = 3.0", "duration_s = 1e9"),
            key: "reference.duration_s",
            at: "duration_s",
        },
    ]
}

#[test]
fn each_class_of_wrong_scenario_names_key_and_line_and_writes_nothing() {
    let bin = bin_dir().join("quadmpc");
    for case in cases() {
        let dir = tempfile::tempdir().expect("temp dir");
        let file = dir.path().join("bad.toml");
        std::fs::write(&file, &case.text).unwrap();
        let line = case
            .text
            .lines()
            .position(|l| l.contains(case.at))
            .unwrap_or_else(|| panic!("{}: {:?} not in the text", case.what, case.at))
            + 1;
        let out_dir = dir.path().join("run");
        for args in [
            vec!["check".as_ref(), file.as_os_str()],
            vec![
                "run".as_ref(),
                file.as_os_str(),
                "--out".as_ref(),
                out_dir.as_os_str(),
            ],
        ] {
            let out = Command::new(&bin).args(&args).output().expect("quadmpc");
            let stderr = String::from_utf8_lossy(&out.stderr);
            let cmd = args[0].to_string_lossy();
            assert!(!out.status.success(), "{}: `{cmd}` succeeded", case.what);
            assert!(
                stderr.contains(&format!("line {line},")) && stderr.contains(case.key),
                "{}: `{cmd}` should name {} at line {line}:\n{stderr}",
                case.what,
                case.key
            );
            assert_eq!(
                stderr.trim().lines().count(),
                1,
                "{}: one message:\n{stderr}",
                case.what
            );
            assert!(
                !out_dir.exists(),
                "{}: `{cmd}` wrote a run directory",
                case.what
            );
        }
    }
}

/// `check` and `run` on `file`: both must fail at once with one line naming
/// what is wrong.
fn refused_quickly(file: &std::path::Path, expect: &str) {
    let bin = bin_dir().join("quadmpc");
    let dir = tempfile::tempdir().expect("temp dir");
    let out_dir = dir.path().join("run");
    for args in [
        vec!["check".as_ref(), file.as_os_str()],
        vec![
            "run".as_ref(),
            file.as_os_str(),
            "--out".as_ref(),
            out_dir.as_os_str(),
        ],
    ] {
        let started = Instant::now();
        let out = Command::new(&bin).args(&args).output().expect("quadmpc");
        let took = started.elapsed();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let cmd = args[0].to_string_lossy();
        assert!(!out.status.success(), "`{cmd}` accepted {}", file.display());
        assert!(stderr.contains(expect), "`{cmd}`: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "one message:\n{stderr}");
        assert!(took < Duration::from_secs(3), "`{cmd}` took {took:?}");
        assert!(!out_dir.exists(), "`{cmd}` wrote a run directory");
    }
}

#[test]
fn a_huge_junk_file_is_refused_without_reading_it_all() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("junk.toml");
    let line = "x = \"junk junk junk junk junk junk junk junk junk junk junk junk\"\n";
    std::fs::write(&file, line.repeat(50_000_000 / line.len())).unwrap();
    refused_quickly(&file, "at most 1 MiB");
    // A file that never ends.
    refused_quickly(std::path::Path::new("/dev/zero"), "at most 1 MiB");
}

#[test]
fn flights_whose_names_differ_only_in_slash_and_underscore_keep_their_own_telemetry() {
    // `x/circle_fast/lmpc` and `x_circle/fast/lmpc` were one file name.
    let scenario = r#"name = "one-file"

[trajectories.circle_fast]
kind = "circle"
radius_m = 1.0
rate_rad_s = 0.5
height_m = 1.0
centre_m = [0.0, 1.0]

[trajectories.fast]
kind = "circle"
radius_m = 1.0
rate_rad_s = 0.5
height_m = 1.0
centre_m = [0.0, 1.0]

[[experiments]]
name = "x"
kind = "tracking"
trajectories = ["circle_fast"]
controllers = ["lmpc"]
duration_s = 0.5

[[experiments]]
name = "x_circle"
kind = "tracking"
trajectories = ["fast"]
controllers = ["lmpc"]
duration_s = 0.3
"#;
    let done = Run::start(scenario).wait(Duration::from_secs(120));
    done.expect_success();
    let a = done.telemetry("x/circle_fast/lmpc");
    let b = done.telemetry("x_circle/fast/lmpc");
    assert_eq!((a.len(), b.len()), (50, 30), "each flight has its own rows");
    let files = std::fs::read_dir(done.run.run_dir().join("telemetry"))
        .unwrap()
        .count();
    assert_eq!(files, 2);
}

#[test]
fn a_path_the_vehicle_cannot_follow_is_flown_with_a_warning_in_check_run_and_report() {
    let scenario = format!(
        "{BASE}\n[trajectories.dash]\nkind = \"waypoints\"\npoints = [\n  {{ t_s = 0.0, position_m = [0.0, 0.0, 1.0] }},\n  {{ t_s = 1.0, position_m = [20.0, 0.0, 1.0] }},\n]\n"
    )
    .replace(r#"trajectories = ["circle"]"#, r#"trajectories = ["dash"]"#)
    .replace("duration_s = 3.0", "duration_s = 1.0");
    let line = scenario
        .lines()
        .position(|l| l.contains("20.0"))
        .expect("the fast waypoint")
        + 1;
    let expected = format!("line {line}, column 3: trajectories.dash.points[1]: ");
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("dash.toml");
    std::fs::write(&file, &scenario).unwrap();
    let out = Command::new(bin_dir().join("quadmpc"))
        .arg("check")
        .arg(&file)
        .output()
        .expect("quadmpc check");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "a warning is no error: {stderr}");
    assert!(
        stderr.starts_with("warning: ") && stderr.contains(&expected) && stderr.contains("20 m/s"),
        "{stderr}"
    );

    let done = Run::start(&scenario).wait(Duration::from_secs(120));
    done.expect_success();
    assert!(done.stderr().contains(&expected), "{}", done.stderr());
    let report = std::fs::read_to_string(done.run.run_dir().join("report.md")).unwrap();
    assert!(
        report.contains("trajectories.dash.points[1]") && report.contains("20 m/s"),
        "{report}"
    );
    assert!(
        !report.contains("Every flight finished inside the flight envelope."),
        "{report}"
    );
}
