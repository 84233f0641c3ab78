//! The `quadmpc` command line as a user meets it: `--only` and `--set` on
//! every command that loads a scenario, refused output directories, help
//! text for every option, counts in the singular, plain progress lines
//! when the output is a file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Two short tracking flights (1 s each).
const SCENARIO: &str = r#"
name = "short"
[[experiments]]
name = "t"
kind = "tracking"
trajectories = ["circle", "helix"]
controllers = ["lmpc"]
duration_s = 1.0
"#;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("quadmpc-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("s.toml");
    std::fs::write(&scenario, SCENARIO).unwrap();
    dir
}

fn quadmpc(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadmpc"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn run_only_matching_nothing_names_scenario_and_text_and_writes_nothing() {
    let dir = scratch("only");
    let o = quadmpc(
        &["run", "s.toml", "--only", "nowhere", "--out", "run"],
        &dir,
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("no flight of 'short' matches --only 'nowhere'"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("run").exists());
    assert!(!dir.join("runs").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn set_overrides_the_scenario_of_check() {
    let dir = scratch("set-check");
    let o = quadmpc(&["check", "s.toml"], &dir);
    assert!(stdout(&o).contains("ok — 2 flights"), "{}", stdout(&o));
    let o = quadmpc(
        &[
            "check",
            "s.toml",
            "--set",
            "experiments[0].trajectories=[\"helix\"]",
            "--set",
            "sweep.samples=1",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("ok — 1 flight\n"), "{out}");
    assert!(
        out.contains("t/helix/lmpc") && !out.contains("circle"),
        "{out}"
    );
    assert!(out.contains("sweep: 1 sample,"), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn set_errors_name_the_argument_or_the_key_and_line() {
    let dir = scratch("set-errors");
    for (arg, why) in [
        ("np20", "--set 'np20': expected key=value"),
        ("=1", "--set '=1': the key before '=' is empty"),
        (
            "experiments[1].name=x",
            "experiments[1] is past the end (experiments has 1 entry)",
        ),
    ] {
        let o = quadmpc(&["check", "s.toml", "--set", arg], &dir);
        assert!(!o.status.success(), "{arg}");
        assert!(stderr(&o).contains(why), "{arg}: {}", stderr(&o));
    }
    // A value the scenario refuses: its key and its line in the edited text.
    let arg = "plant.model=fancy".to_string();
    let edited = quadmpc::overrides::apply(SCENARIO, std::slice::from_ref(&arg)).unwrap();
    let line = 1 + edited.lines().position(|l| l.contains("fancy")).unwrap();
    let o = quadmpc(&["check", "s.toml", "--set", &arg], &dir);
    let want =
        format!("s.toml with --set: line {line}, column 9: plant.model: unknown variant `fancy`");
    assert!(stderr(&o).contains(&want), "{want}\n{}", stderr(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn set_edits_the_embedded_default_job() {
    let dir = scratch("set-default");
    let o = quadmpc(&["run", "--set", "name=renamed", "--only", "nowhere"], &dir);
    assert!(
        stderr(&o).contains("no flight of 'renamed' matches"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sim_records_the_edited_scenario_and_refuses_a_non_empty_out() {
    let dir = scratch("sim");
    let o = quadmpc(
        &[
            "sim",
            "s.toml",
            "--only",
            "helix",
            "--set",
            "reference.duration_s=0.5",
            "--set",
            "experiments[0].duration_s=0.5",
            "--out",
            "run",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let recorded = std::fs::read_to_string(dir.join("run/scenario.toml")).unwrap();
    assert!(recorded.contains("duration_s = 0.5"), "{recorded}");
    let o = quadmpc(&["check", "run/scenario.toml"], &dir);
    assert!(stdout(&o).contains("(0.5 s,"), "{}", stdout(&o));

    let o = quadmpc(&["sim", "s.toml", "--out", "run"], &dir);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("run/ is not empty: choose another --out")
            || stderr(&o).contains("run is not empty: choose another --out"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("run/scenario.toml")).unwrap(),
        recorded,
        "a refused --out is left as it was"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sweep_takes_set() {
    let dir = scratch("sweep");
    let o = quadmpc(
        &[
            "sweep",
            "s.toml",
            "--set",
            "sweep.samples=1",
            "--set",
            "experiments[0].trajectories=[\"circle\"]",
            "--telemetry",
            "none",
            "--out",
            "sweep",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("1 of 1 sample,"), "{}", stdout(&o));
    let summary = std::fs::read_to_string(dir.join("sweep/summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(summary["samples"], 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The option and argument lines of clap's help ("  -x, --name <V>  text",
/// "      --name <V>", "  <ARG>  text") that carry no description, on the
/// line itself or (long help) on the more indented line below it.
fn undescribed(help: &str) -> Vec<String> {
    let lines: Vec<&str> = help.lines().collect();
    let indent = |l: &str| l.len() - l.trim_start().len();
    let is_name =
        |l: &str| (2..=6).contains(&indent(l)) && l.trim_start().starts_with(['-', '<', '[']);
    let described = |i: usize| {
        let name = lines[i].trim_start();
        let inline = name
            .find("  ")
            .is_some_and(|j| !name[j..].trim().is_empty());
        let below = lines.get(i + 1).is_some_and(|next| {
            indent(next) > indent(lines[i]) && !is_name(next) && !next.trim().is_empty()
        });
        inline || below
    };
    (0..lines.len())
        .filter(|&i| is_name(lines[i]) && !described(i))
        .map(|i| lines[i].to_string())
        .collect()
}

#[test]
fn every_option_of_every_command_has_help() {
    let dir = std::env::temp_dir();
    let commands: &[&[&str]] = &[
        &[],
        &["run"],
        &["sim"],
        &["sweep"],
        &["sweep", "merge"],
        &["check"],
        &["report"],
        &["serve"],
        &["bench"],
    ];
    for cmd in commands {
        let mut args = cmd.to_vec();
        args.push("--help");
        let o = quadmpc(&args, &dir);
        let help = stdout(&o);
        assert!(o.status.success() && help.contains("Usage:"), "{args:?}");
        assert_eq!(
            undescribed(&help),
            Vec::<String>::new(),
            "{args:?}:\n{help}"
        );
    }
    assert!(stdout(&quadmpc(&["run", "--help"], &dir)).contains("--set <KEY=VALUE>"));
}

#[test]
fn the_help_check_finds_an_undescribed_option() {
    let help = "Arguments:\n  <SCENARIO>\n  [DIR]\n          The runs\n\nOptions:\n      --out <OUT>\n      --only <ONLY>  Fly only these\n  -h, --help\n";
    assert_eq!(
        undescribed(help),
        ["  <SCENARIO>", "      --out <OUT>", "  -h, --help"]
    );
}

/// Through the process graph (needs `cargo build -p quadmpc-services`).
#[test]
fn run_into_files_prints_one_plain_line_per_flight() {
    let dir = scratch("run-lines");
    let o = quadmpc(&["run", "s.toml", "--only", "t/", "--out", "run"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    // In the order they land, which parallel flights may swap.
    let mut lines: Vec<&str> = out.lines().filter(|l| l.starts_with("flight ")).collect();
    lines.sort();
    assert_eq!(lines.len(), 2, "{out}");
    assert!(
        lines[0].starts_with("flight 1/2 t/circle/lmpc: 100/100 ticks, "),
        "{out}"
    );
    assert!(
        lines[1].starts_with("flight 2/2 t/helix/lmpc: 100/100 ticks, "),
        "{out}"
    );
    assert!(
        lines
            .iter()
            .all(|l| l.contains(" s wall") && l.contains(", ok"))
    );
    assert!(
        !stderr(&o).contains("ticks"),
        "no bars in a file: {}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The embedded default job with `--set` and `--only`: the edited thesis
/// matrix recorded, one flight flown, and not the default job's sweeps.
#[test]
fn run_default_job_only_flies_the_edited_flights_alone() {
    let dir = scratch("run-default");
    let o = quadmpc(
        &[
            "run",
            "--set",
            "name=thesis-edited",
            "--only",
            "attitude-thesis/step/lmpc",
            "--out",
            "run",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().filter(|l| l.starts_with("flight ")).collect();
    assert_eq!(lines.len(), 1, "{out}");
    assert!(
        lines[0].starts_with("flight 1/1 attitude-thesis/step/lmpc: "),
        "{out}"
    );
    let recorded = std::fs::read_to_string(dir.join("run/scenario.toml")).unwrap();
    assert!(recorded.contains("name = \"thesis-edited\""));
    assert!(!dir.join("run/sweep-noise").exists(), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn check_into_a_closed_pipe_is_not_an_error() {
    let dir = scratch("pipe");
    let mut child = Command::new(env!("CARGO_BIN_EXE_quadmpc"))
        .args(["check", "s.toml"])
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
    std::fs::remove_dir_all(&dir).unwrap();
}
