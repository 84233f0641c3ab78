//! Every service binary refuses bad arguments with a clear message and a
//! non-zero exit, before it touches shared memory.

use shared_types::scenario::Scenario;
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

/// The scenario's first flight, resolved, as the launcher writes it.
fn plan_file(dir: &Path) -> String {
    let plan = &Scenario::parse(SCENARIO).unwrap().flights()[0];
    let path = dir.join("plan.json");
    std::fs::write(&path, serde_json::to_string(plan).unwrap()).unwrap();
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
fn an_unreadable_plan_and_a_file_that_is_no_plan_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("scenario.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    let scenario = scenario.display().to_string();
    for bin in BINS {
        for (plan, expected) in [
            (
                "/nonexistent/p.json",
                "cannot read flight plan /nonexistent/p.json".to_string(),
            ),
            (
                scenario.as_str(),
                format!("{scenario} is not a flight plan"),
            ),
        ] {
            let mut args = vec!["--namespace", "cli-test", "--plan", plan];
            args.extend(mpc_args(bin));
            let (ok, err) = run(bin, &args);
            assert!(!ok && err.contains(&expected), "{bin}: {err}");
        }
    }
}

#[test]
fn bad_namespace_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = plan_file(dir.path());
    let (ok, err) = run(BINS[0], &["--namespace", "a/b", "--plan", &file]);
    assert!(!ok && err.contains("namespace 'a/b' contains '/'"), "{err}");
}

#[test]
fn attitude_mpc_refuses_the_fallback_and_id_zero() {
    let dir = tempfile::tempdir().unwrap();
    let file = plan_file(dir.path());
    let base = ["--namespace", "cli-test", "--plan", file.as_str()];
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
