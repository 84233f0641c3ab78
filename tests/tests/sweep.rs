//! `quadmpc sweep` as a user runs it: shards run as separate processes the
//! way the shipped Slurm script and Kubernetes manifest run them, merged,
//! give the unsharded sweep's rows and summary; merge refuses a missing or
//! repeated shard; Ctrl-C keeps the samples that landed; `--graph` flies
//! the same samples through the five processes.

use quadmpc_tests::{bin_dir, leftovers_of};
use shared_types::sweep::{SweepRow, SweepSummary};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Generous: the machine is shared.
const LIMIT: Duration = Duration::from_secs(600);
const SAMPLES: u32 = 6;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn gust() -> PathBuf {
    repo().join("scenarios/gust.toml")
}

fn quadmpc() -> Command {
    let mut c = Command::new(bin_dir().join("quadmpc"));
    c.env("WGPU_BACKEND", "gl").env("XDG_RUNTIME_DIR", "/tmp");
    c
}

/// Runs `cmd` to its end; its status, stdout and stderr.
fn run(mut cmd: Command) -> (ExitStatus, String, String) {
    let child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    finish(child)
}

fn finish(child: Child) -> (ExitStatus, String, String) {
    let until = Instant::now() + LIMIT;
    let pid = child.id();
    let waiter = std::thread::spawn(move || child.wait_with_output());
    while !waiter.is_finished() {
        assert!(
            Instant::now() < until,
            "pid {pid} did not end within {LIMIT:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = waiter.join().unwrap().expect("waits");
    let text = |b: Vec<u8>| String::from_utf8_lossy(&b).into_owned();
    (out.status, text(out.stdout), text(out.stderr))
}

fn ok(cmd: Command) -> String {
    let (status, out, err) = run(cmd);
    assert!(status.success(), "failed ({status}):\n{out}\n{err}");
    out
}

fn sweep(out: &Path, extra: &[&str]) -> Command {
    let mut c = quadmpc();
    c.arg("sweep")
        .arg(gust())
        .args([
            "--samples",
            &SAMPLES.to_string(),
            "--telemetry",
            "none",
            "--out",
        ])
        .arg(out)
        .args(extra);
    c
}

fn rows(dir: &Path) -> Vec<SweepRow> {
    let mut r = csv::Reader::from_path(dir.join("rows.csv")).expect("rows.csv");
    r.deserialize().map(|row| row.expect("a row")).collect()
}

fn summary(dir: &Path) -> SweepSummary {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("a summary")
}

/// Everything but the machine's timings (and which shard the rows were).
fn deterministic_rows(dir: &Path) -> Vec<SweepRow> {
    rows(dir)
        .into_iter()
        .map(SweepRow::without_timings)
        .collect()
}

fn deterministic_summary(dir: &Path) -> SweepSummary {
    let mut s = summary(dir).without_timings();
    s.shard = None;
    s
}

/// The unsharded sweep, flown once for the tests that compare with it.
fn whole() -> &'static (tempfile::TempDir, PathBuf) {
    static WHOLE: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    WHOLE.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("whole");
        ok(sweep(&out, &[]));
        (tmp, out)
    })
}

fn merge(shards: &[PathBuf], out: &Path) -> Command {
    let mut c = quadmpc();
    c.args(["sweep", "merge"])
        .args(shards)
        .arg("--out")
        .arg(out);
    c
}

#[test]
fn the_slurm_example_as_three_local_tasks_merges_into_the_unsharded_sweep() {
    let (_keep, whole) = whole();
    let tmp = tempfile::tempdir().unwrap();
    let script = repo().join("docs/sweeps/slurm-array.sh");
    let tasks: Vec<Child> = (0..3)
        .map(|id| {
            Command::new("bash")
                .arg(&script)
                .env("QUADMPC", bin_dir().join("quadmpc"))
                .env("SCENARIO", gust())
                .env("SAMPLES", SAMPLES.to_string())
                .env("OUT", tmp.path())
                .env("WGPU_BACKEND", "gl")
                // What `sbatch --array=0-2` sets in each task.
                .env("SLURM_ARRAY_TASK_ID", id.to_string())
                .env("SLURM_ARRAY_TASK_MIN", "0")
                .env("SLURM_ARRAY_TASK_MAX", "2")
                .env("SLURM_ARRAY_TASK_STEP", "1")
                .env("SLURM_ARRAY_TASK_COUNT", "3")
                .env("SLURM_CPUS_PER_TASK", "1")
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("bash runs the script")
        })
        .collect();
    for t in tasks {
        let (status, out, err) = finish(t);
        assert!(status.success(), "a task failed:\n{out}\n{err}");
    }
    let shards: Vec<PathBuf> = (0..3)
        .map(|i| tmp.path().join(format!("shard-{i}")))
        .collect();
    for (i, s) in shards.iter().enumerate() {
        let mine: Vec<u32> = rows(s).iter().map(|r| r.sample).collect();
        assert!(
            mine.iter().all(|&k| k % 3 == i as u32),
            "shard {i}: {mine:?}"
        );
        assert_eq!(
            summary(s).shard.map(|s| (s.index, s.count)),
            Some((i as u32, 3))
        );
    }
    let merged = tmp.path().join("merged");
    ok(merge(&shards, &merged));
    assert_eq!(deterministic_rows(&merged), deterministic_rows(whole));
    assert_eq!(deterministic_summary(&merged), deterministic_summary(whole));
    assert!(summary(&merged).complete);
    // The worst sample is kept as a run directory that `quadmpc run` flies.
    let worst = &summary(&merged).extremes[0];
    assert!(merged.join(&worst.scenario_file).is_file(), "{worst:?}");
    let (status, _, err) = run(merge(&shards[..2], &tmp.path().join("two")));
    assert!(!status.success() && err.contains("missing"), "{err}");
    let twice = [shards.clone(), vec![shards[0].clone()]].concat();
    let (status, _, err) = run(merge(&twice, &tmp.path().join("twice")));
    assert!(!status.success() && err.contains("is in both"), "{err}");
}

#[test]
fn a_kubernetes_indexed_job_shards_by_its_completion_index() {
    let manifest = std::fs::read_to_string(repo().join("docs/sweeps/indexed-job.yaml")).unwrap();
    let value = |key: &str| -> u32 {
        let line = manifest
            .lines()
            .filter(|l| !l.trim_start().starts_with('#'))
            .skip_while(|l| !l.contains(key))
            .nth(usize::from(key == "QUADMPC_SHARDS"));
        let text = line.unwrap_or_else(|| panic!("{key} in the manifest"));
        text.rsplit(':')
            .next()
            .unwrap()
            .trim()
            .trim_matches('"')
            .parse()
            .unwrap()
    };
    assert_eq!(
        value("completions:"),
        value("QUADMPC_SHARDS"),
        "QUADMPC_SHARDS = .spec.completions"
    );
    let (_keep, whole) = whole();
    let tmp = tempfile::tempdir().unwrap();
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| tmp.path().join(format!("shard-{i}")))
        .collect();
    let pods: Vec<Child> = shards
        .iter()
        .enumerate()
        .map(|(i, dir)| {
            let mut c = sweep(dir, &["--jobs", "1"]);
            c.env("JOB_COMPLETION_INDEX", i.to_string())
                .env("QUADMPC_SHARDS", "2")
                .stdout(Stdio::piped())
                .stderr(Stdio::piped());
            c.spawn().unwrap()
        })
        .collect();
    for p in pods {
        let (status, out, err) = finish(p);
        assert!(status.success(), "{out}\n{err}");
    }
    let merged = tmp.path().join("merged");
    ok(merge(&shards, &merged));
    assert_eq!(deterministic_summary(&merged), deterministic_summary(whole));
    // Without the count, an Indexed Job's index alone is refused.
    let mut lone = sweep(&tmp.path().join("lone"), &[]);
    lone.env("JOB_COMPLETION_INDEX", "0")
        .env_remove("QUADMPC_SHARDS");
    let (status, _, err) = run(lone);
    assert!(!status.success() && err.contains("QUADMPC_SHARDS"), "{err}");
}

#[test]
fn ctrl_c_keeps_every_finished_sample_and_their_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("cut");
    let mut c = quadmpc();
    c.arg("sweep")
        .arg(gust())
        .args([
            "--samples",
            "2000",
            "--jobs",
            "1",
            "--telemetry",
            "none",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let child = c.spawn().unwrap();
    let until = Instant::now() + LIMIT;
    // Two samples of eight flights each have landed.
    while std::fs::read_to_string(out.join("rows.csv")).map_or(0, |t| t.lines().count()) < 17 {
        assert!(Instant::now() < until, "no sample landed");
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let (status, _, err) = finish(child);
    assert!(!status.success(), "an interrupted sweep is not a success");
    assert!(err.contains("interrupted"), "{err}");
    let s = summary(&out);
    assert!(!s.complete);
    assert!((2..2000).contains(&s.samples_flown), "{}", s.samples_flown);
    let r = rows(&out);
    assert_eq!(r.len() as u32, 8 * s.samples_flown, "whole samples only");
    assert!(
        r.windows(2).all(|w| w[0].sample <= w[1].sample),
        "in sample order"
    );
    assert!(
        std::fs::read_to_string(out.join("report.md"))
            .unwrap()
            .contains("Incomplete")
    );
}

#[test]
fn a_graph_sweep_flies_the_samples_of_the_in_process_one_through_the_processes() {
    let tmp = tempfile::tempdir().unwrap();
    let recovery = repo().join("scenarios/recovery.toml");
    let fly = |out: &Path, graph: bool| {
        let mut c = quadmpc();
        c.arg("sweep")
            .arg(&recovery)
            .args([
                "--samples",
                "2",
                "--jobs",
                "2",
                "--telemetry",
                "none",
                "--out",
            ])
            .arg(out);
        if graph {
            c.arg("--graph");
        }
        let child = c
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let pid = child.id();
        let (status, so, se) = finish(child);
        assert!(status.success(), "{so}\n{se}");
        assert!(leftovers_of(pid).is_empty(), "{:?}", leftovers_of(pid));
        rows(out)
    };
    let graph = fly(&tmp.path().join("graph"), true);
    let local = fly(&tmp.path().join("local"), false);
    assert_eq!(summary(&tmp.path().join("graph")).mode, "graph");
    assert_eq!(graph.len(), 8, "2 samples × 4 controllers");
    let same = |x: f64, y: f64| (x - y).abs() <= 1e-9 * (1.0 + y.abs());
    for (g, l) in graph.iter().zip(&local) {
        assert_eq!(
            (g.sample, &g.case, &g.controller),
            (l.sample, &l.case, &l.controller)
        );
        assert_eq!(g.start_roll_rad, l.start_roll_rad);
        assert!(
            same(g.rmse, l.rmse) && same(g.max_err, l.max_err),
            "graph {g:?}\nin-process {l:?}"
        );
    }
    let kept = tmp.path().join("graph/graph/sample-000001/telemetry");
    assert_eq!(
        std::fs::read_dir(&kept).unwrap().count(),
        4,
        "{}",
        kept.display()
    );
}
