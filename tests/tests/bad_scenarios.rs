//! Wrong scenario files through the real command line (issue #9): each class
//! of mistake gives one message naming the key and its line, a non-zero exit
//! from both `quadmpc check` and `quadmpc run`, and no run directory.

use quadmpc_tests::bin_dir;
use std::process::Command;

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
