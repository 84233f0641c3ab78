//! Every service binary refuses bad arguments with a clear message and a
//! non-zero exit, before it touches shared memory.

use std::path::Path;
use std::process::Command;

const BINS: [&str; 5] = [
    env!("CARGO_BIN_EXE_trajectory"),
    env!("CARGO_BIN_EXE_position-pid"),
    env!("CARGO_BIN_EXE_attitude-mpc"),
    env!("CARGO_BIN_EXE_plant"),
    env!("CARGO_BIN_EXE_estimator"),
];

const SCENARIO: &str = r#"
name = "cli"
[[experiments]]
name = "track"
kind = "tracking"
trajectories = ["circle"]
controllers = ["lmpc"]
"#;

fn run(bin: &str, args: &[&str]) -> (bool, String) {
    let out = Command::new(bin).args(args).output().expect("binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn mpc_args(bin: &str) -> Vec<&'static str> {
    if bin.ends_with("attitude-mpc") {
        vec!["--controller", "lmpc", "--id", "1"]
    } else {
        vec![]
    }
}

fn scenario_file(dir: &Path) -> String {
    let path = dir.join("scenario.toml");
    std::fs::write(&path, SCENARIO).unwrap();
    path.display().to_string()
}

#[test]
fn missing_arguments_are_named() {
    for bin in BINS {
        let (ok, err) = run(bin, &[]);
        assert!(!ok, "{bin} accepted no arguments");
        assert!(err.contains("--namespace"), "{bin}: {err}");
    }
}

#[test]
fn unreadable_scenario_and_missing_flight_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let file = scenario_file(dir.path());
    for bin in BINS {
        let mut args = vec![
            "--namespace",
            "cli-test",
            "--scenario",
            "/nonexistent/s.toml",
            "--flight",
            "0",
        ];
        args.extend(mpc_args(bin));
        let (ok, err) = run(bin, &args);
        assert!(
            !ok && err.contains("cannot read scenario /nonexistent/s.toml"),
            "{bin}: {err}"
        );

        let mut args = vec![
            "--namespace",
            "cli-test",
            "--scenario",
            &file,
            "--flight",
            "7",
        ];
        args.extend(mpc_args(bin));
        let (ok, err) = run(bin, &args);
        assert!(
            !ok && err.contains("flight 7 does not exist") && err.contains("has 1 flights"),
            "{bin}: {err}"
        );
    }
}

#[test]
fn bad_namespace_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = scenario_file(dir.path());
    let (ok, err) = run(
        BINS[0],
        &["--namespace", "a/b", "--scenario", &file, "--flight", "0"],
    );
    assert!(!ok && err.contains("namespace 'a/b' contains '/'"), "{err}");
}

#[test]
fn attitude_mpc_refuses_the_fallback_and_id_zero() {
    let dir = tempfile::tempdir().unwrap();
    let file = scenario_file(dir.path());
    let base = [
        "--namespace",
        "cli-test",
        "--scenario",
        file.as_str(),
        "--flight",
        "0",
    ];
    let (ok, err) = run(
        BINS[2],
        &[&base[..], &["--controller", "fallback-pd", "--id", "1"]].concat(),
    );
    assert!(
        !ok && err.contains("the fallback runs inside the plant"),
        "{err}"
    );
    let (ok, err) = run(
        BINS[2],
        &[&base[..], &["--controller", "lmpc", "--id", "0"]].concat(),
    );
    assert!(!ok && err.contains("--id"), "{err}");
    let (ok, err) = run(
        BINS[2],
        &[&base[..], &["--controller", "pid", "--id", "1"]].concat(),
    );
    assert!(!ok && err.contains("unknown controller 'pid'"), "{err}");
}
