//! `quadmpc run [SCENARIO] [--out DIR]` (SPEC §7): validate the scenario,
//! create the run directory, fly every flight through the process graph
//! (each in a fresh iceoryx2 namespace, see [`crate::flight`]), and write
//! `scenario.toml`, `telemetry/*.csv`, `metrics.json`, `logs/` and
//! `report.md`.
//!
//! `metrics.json` is rewritten after every flight, so a run that is
//! interrupted (Ctrl-C) or ends on an error keeps what was recorded, with
//! `complete = false`. While a flight is in the air, `live.json` names its
//! namespace for a live viewer (`shared_types::api::LiveRun`).

use crate::flight::{self, FlightContext, FlightOutcome};
use crate::graph::{self, Binaries};
use crate::scenario_file;
use anyhow::{Context, Result, bail};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use shared_types::outputs::{RunMetrics, rfc3339_utc};
use shared_types::scenario::{FlightPlan, LoopMode, Scenario};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};
use std::time::{Instant, SystemTime};

/// Runs started by this process, for unique namespaces.
static RUNS: AtomicU32 = AtomicU32::new(0);

/// `quadmpc run`.
pub fn main(scenario: Option<&Path>, out: Option<&Path>) -> Result<()> {
    let (scenario, src) = scenario_file::load(scenario)?;
    // Found before anything is written: a missing binary leaves no run directory.
    let bins = Binaries::locate()?;
    let dir = create_run_dir(out)?;
    println!("run directory: {}", dir.display());
    let swept = graph::sweep_dead_runs();
    if !swept.is_empty() {
        println!(
            "removed {} shared-memory files of runs whose launcher was killed",
            swept.len()
        );
    }
    let metrics = fly_all(&scenario, &src, &dir, &bins)?;
    print_summary(&metrics);
    render_reports(&dir)?;
    Ok(())
}

/// Creates `out` (or `runs/<UTC time>`); refuses a directory that holds files.
fn create_run_dir(out: Option<&Path>) -> Result<PathBuf> {
    let dir = match out {
        Some(d) => d.to_path_buf(),
        None => {
            let stamp: String = rfc3339_utc(SystemTime::now())
                .chars()
                .filter(char::is_ascii_alphanumeric)
                .collect();
            let base = PathBuf::from("runs").join(stamp);
            let mut dir = base.clone();
            let mut n = 1;
            while dir.exists() {
                n += 1;
                dir = PathBuf::from(format!("{}-{n}", base.display()));
            }
            dir
        }
    };
    if dir.read_dir().is_ok_and(|mut d| d.next().is_some()) {
        bail!(
            "run directory {} is not empty: choose another --out",
            dir.display()
        );
    }
    for sub in ["telemetry", "logs"] {
        std::fs::create_dir_all(dir.join(sub))
            .with_context(|| format!("cannot create {}", dir.join(sub).display()))?;
    }
    dir.canonicalize()
        .with_context(|| format!("cannot resolve {}", dir.display()))
}

/// Flies every flight and writes the run directory. Returns the metrics of
/// a complete run; an interrupted or failed run is an error (its metrics
/// are on disk, marked incomplete). `graph.parallel_flights` flights fly at
/// once, each in its own namespace; the first failure stops the others.
pub fn fly_all(scenario: &Scenario, src: &str, dir: &Path, bins: &Binaries) -> Result<RunMetrics> {
    let scenario_file = dir.join("scenario.toml");
    std::fs::write(&scenario_file, src)
        .with_context(|| format!("cannot write {}", scenario_file.display()))?;
    let mode = match scenario.graph.mode {
        LoopMode::LockStep => "lock-step",
        LoopMode::RealTime => "real-time",
    };
    let mut base = RunMetrics::new(&scenario.name, mode);
    base.started = rfc3339_utc(SystemTime::now());
    write_metrics(dir, &base)?;
    let started = Instant::now();
    let run = RUNS.fetch_add(1, Ordering::Relaxed);
    let flights = scenario.flights();
    let workers = (scenario.graph.parallel_flights.max(1) as usize).min(flights.len());
    let bars = MultiProgress::new();
    // In flight order, whatever order they finish in.
    let outcomes: Mutex<Vec<Option<FlightOutcome>>> =
        Mutex::new(flights.iter().map(|_| None).collect());
    let failure: Mutex<Option<String>> = Mutex::new(None);
    let fail = |why: String| {
        failure.lock().expect("not poisoned").get_or_insert(why);
    };
    let next = AtomicUsize::new(0);
    let cancel = AtomicBool::new(false);
    let cpus = quadmpc_services::cpu::for_flights(&scenario.graph, workers)?;
    let worker = AtomicUsize::new(0);
    std::thread::scope(|threads| {
        for _ in 0..workers {
            threads.spawn(|| {
                let cpu = cpus[worker.fetch_add(1, Ordering::Relaxed)];
                while !cancel.load(Ordering::Relaxed) {
                    let Some(plan) = flights.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    let namespace = graph::flight_namespace(run, plan.index);
                    let progress = bars.add(progress_bar(plan, flights.len()));
                    let ctx = FlightContext {
                        scenario,
                        plan,
                        scenario_file: &scenario_file,
                        run_dir: dir,
                        namespace: &namespace,
                        bins,
                        progress: &progress,
                        mode,
                        started: &base.started,
                        cancel: &cancel,
                        cpu,
                    };
                    let outcome = match flight::fly(&ctx) {
                        Ok(o) => o,
                        Err(e) => {
                            progress.abandon_with_message("failed");
                            fail(format!("flight {}: {e:#}", plan.name));
                            cancel.store(true, Ordering::Relaxed);
                            break;
                        }
                    };
                    progress.finish_with_message(summary_line(&outcome));
                    if (outcome.interrupted && !outcome.cancelled) || outcome.fatal {
                        fail(format!(
                            "flight {}: {}",
                            plan.name,
                            outcome.diagnosis.clone().unwrap_or_default()
                        ));
                        cancel.store(true, Ordering::Relaxed);
                    }
                    let mut all = outcomes.lock().expect("not poisoned");
                    all[plan.index] = Some(outcome);
                    let mut metrics = assemble(&base, scenario, &flights, &all);
                    metrics.wall_s = started.elapsed().as_secs_f64();
                    if let Err(e) = write_metrics(dir, &metrics) {
                        fail(format!("{e:#}"));
                        cancel.store(true, Ordering::Relaxed);
                    }
                }
            });
        }
    });
    let mut metrics = assemble(
        &base,
        scenario,
        &flights,
        &outcomes.into_inner().expect("not poisoned"),
    );
    metrics.wall_s = started.elapsed().as_secs_f64();
    let failure = failure.into_inner().expect("not poisoned");
    metrics.complete = failure.is_none();
    write_metrics(dir, &metrics)?;
    match failure {
        None => Ok(metrics),
        Some(why) => bail!(
            "{why}\nwhat was recorded is in {} (metrics.json: complete = false)",
            dir.display()
        ),
    }
}

/// The run's metrics from the flights flown so far, in flight order.
fn assemble(
    base: &RunMetrics,
    scenario: &Scenario,
    flights: &[FlightPlan],
    outcomes: &[Option<FlightOutcome>],
) -> RunMetrics {
    let mut metrics = base.clone();
    for (plan, o) in flights.iter().zip(outcomes) {
        if let Some(o) = o {
            record(&mut metrics, scenario, plan, o);
        }
    }
    metrics
}

/// Adds one flight's results to the run's metrics.
fn record(metrics: &mut RunMetrics, scenario: &Scenario, plan: &FlightPlan, o: &FlightOutcome) {
    let mut diagnosis = o.diagnosis.clone();
    let mut add = |text: String| {
        diagnosis = Some(match diagnosis.take() {
            Some(d) => format!("{d}; {text}"),
            None => text,
        })
    };
    if !o.gaps.is_empty() {
        add(format!("telemetry gaps: {}", o.gaps));
    }
    if !o.leftovers.is_empty() {
        let list: Vec<String> = o
            .leftovers
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        add(format!("shared memory left behind: {}", list.join(", ")));
    }
    let finished =
        !(o.interrupted || o.fatal) && (o.diverged || o.rows.len() as u64 == plan.ticks());
    if plan.is_attitude_only() {
        let mut m = quadmpc_metrics::attitude(plan, &scenario.attitude_tests, &o.rows);
        m.diverged = o.diverged;
        m.diagnosis = diagnosis;
        m.complete = finished;
        metrics.attitude.push(m);
    } else {
        let mut m = quadmpc_metrics::tracking(plan, &o.rows, scenario.vehicle.torque_limits_nm());
        m.diverged = o.diverged;
        m.diagnosis = diagnosis;
        m.wall_s = o.wall_s;
        m.complete = finished;
        metrics.tracking.push(m);
    }
    metrics.services.push(o.services.clone());
    metrics.events.extend(o.events.iter().cloned());
}

fn write_metrics(dir: &Path, metrics: &RunMetrics) -> Result<()> {
    let path = dir.join("metrics.json");
    let tmp = dir.join("metrics.json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(metrics)?)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    // A reader never sees a half-written file.
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))
}

fn progress_bar(plan: &FlightPlan, flights: usize) -> ProgressBar {
    let bar = ProgressBar::new(plan.ticks());
    let style =
        ProgressStyle::with_template("{prefix:.bold} [{bar:30}] {pos}/{len} ticks {elapsed} {msg}")
            .expect("valid template")
            .progress_chars("=> ");
    bar.set_style(style);
    bar.set_prefix(format!("flight {}/{flights} {}", plan.index + 1, plan.name));
    bar
}

fn summary_line(o: &FlightOutcome) -> String {
    let missed = o.rows.last().map_or(0, |r| r.missed_ticks);
    let mut s = format!(
        "{:.1} s wall, {:.0} ticks/s, {missed} missed",
        o.wall_s, o.services.ticks_per_s
    );
    if o.diverged {
        s.push_str(", DIVERGED");
    }
    if let Some(d) = &o.diagnosis {
        s.push_str(&format!(" — {d}"));
    }
    s
}

/// The tables of the run on the terminal.
fn print_summary(m: &RunMetrics) {
    if !m.tracking.is_empty() {
        println!(
            "\n{:<44} {:<9} {:>8} {:>8} {:>8} {:>8} {:>6}",
            "tracking flight", "ctrl", "rmse x", "rmse y", "rmse z", "max err", "missed"
        );
        for t in &m.tracking {
            let max = t.max_err_m.x.max(t.max_err_m.y).max(t.max_err_m.z);
            println!(
                "{:<44} {:<9} {:>7.4}m {:>7.4}m {:>7.4}m {:>7.3}m {:>6}{}",
                t.flight,
                t.controller,
                t.rmse_m.x,
                t.rmse_m.y,
                t.rmse_m.z,
                max,
                t.missed_ticks,
                if t.diverged { "  DIVERGED" } else { "" }
            );
        }
    }
    if !m.attitude.is_empty() {
        println!(
            "\n{:<44} {:<9} {:>22} {:>24}",
            "attitude flight", "ctrl", "overshoot r/p/y %", "settling r/p/y s"
        );
        let settle = |s: Option<f64>| s.map_or("-".to_string(), |v| format!("{v:.2}"));
        for a in &m.attitude {
            println!(
                "{:<44} {:<9} {:>6.1}/{:>6.1}/{:>6.1}    {:>6}/{:>6}/{:>6}{}",
                a.flight,
                a.controller,
                a.overshoot_pct.roll,
                a.overshoot_pct.pitch,
                a.overshoot_pct.yaw,
                settle(a.settling_s.roll),
                settle(a.settling_s.pitch),
                settle(a.settling_s.yaw),
                if a.diverged { "  DIVERGED" } else { "" }
            );
        }
    }
    if !m.services.is_empty() {
        println!(
            "\n{:<44} {:>9} {:>10} {:>22}",
            "graph", "ticks/s", "IPC share", "attitude-mpc µs p50/p99"
        );
        for s in &m.services {
            let mpc = s.services.get("attitude-mpc").map_or("-".to_string(), |m| {
                format!("{:.0}/{:.0}", m.compute_us.median, m.compute_us.p99)
            });
            println!(
                "{:<44} {:>9.0} {:>9.1}% {:>22}",
                s.flight,
                s.ticks_per_s,
                100.0 * s.ipc_share,
                mpc
            );
        }
    }
    for e in &m.events {
        println!(
            "event {} at {:.2} s: {} {} -> {}, missed {}, recovered {}, handover {} — {}",
            e.flight,
            e.at_s,
            e.kind,
            e.from,
            e.to,
            e.missed_ticks,
            e.recovered,
            e.handover_ms
                .map_or("-".to_string(), |h| format!("{h:.1} ms")),
            e.detail
        );
    }
}

/// What is made from a finished run directory: the dashboard's images and
/// `report.md` (as `quadmpc report DIR`). The flights are recorded either
/// way; a renderer that fails here is reported, and `quadmpc report` can
/// make them later.
pub fn render_reports(dir: &Path) -> Result<()> {
    if let Err(e) = crate::report::main(dir) {
        eprintln!(
            "warning: the report was not rendered: {e:#}\n(run `quadmpc report {}` to retry)",
            dir.display()
        );
    }
    Ok(())
}
