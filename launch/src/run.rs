//! `quadmpc run [SCENARIO] [--out DIR]` (docs/interfaces.md): validate the scenario,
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
use crate::placement::{self, Placer};
use crate::scenario_file;
use anyhow::{Context, Result, bail};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use shared_types::ServiceKind;
use shared_types::outputs::{RunMetrics, rfc3339_utc};
use shared_types::scenario::{FlightPlan, Scenario};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};
use std::time::{Instant, SystemTime};

/// Runs started by this process, for unique namespaces.
static RUNS: AtomicU32 = AtomicU32::new(0);

/// What `quadmpc run` was asked.
pub struct RunArgs<'a> {
    /// No file: the embedded default job.
    pub scenario: Option<&'a Path>,
    /// `--set key=value` overrides of the scenario.
    pub set: &'a [String],
    pub out: Option<&'a Path>,
    /// Fly only the flights whose name contains this.
    pub only: Option<&'a str>,
    /// Leave every process to the kernel's placement.
    pub no_pin: bool,
}

/// `quadmpc run`.
pub fn main(args: &RunArgs) -> Result<()> {
    hang_up_is_terminate();
    let default_job = args.scenario.is_none();
    let (scenario, src) = scenario_file::load_with(args.scenario, args.set)?;
    let flights = scenario_file::select(&scenario, args.only)?;
    // Found before anything is written: a missing binary leaves no run directory.
    let bins = Binaries::locate()?;
    let dir = create_run_dir(args.out)?;
    crate::say!("run directory: {}", dir.display());
    let swept = graph::sweep_dead_runs();
    if !swept.is_empty() {
        crate::say!(
            "removed {} of runs whose launcher was killed",
            crate::count(swept.len(), "shared-memory file")
        );
    }
    let metrics = fly_all(&scenario, flights, &src, &dir, &bins, args.no_pin)?;
    print_summary(&metrics);
    // `--only` asks for those flights alone, not the default job's sweeps.
    if default_job && args.only.is_none() {
        crate::sweep::default_job::run(&dir)?;
    }
    render_reports(&dir)?;
    Ok(())
}

/// Flies `flights` into a new run directory `dir` (empty or new), as
/// `quadmpc run` does, without the reports.
pub fn fly_into(
    scenario: &Scenario,
    flights: Vec<FlightPlan>,
    src: &str,
    dir: &Path,
    bins: &Binaries,
) -> Result<RunMetrics> {
    let dir = create_run_dir(Some(dir))?;
    fly_all(scenario, flights, src, &dir, bins, false)
}

/// A hang-up (the terminal closed, `kill -HUP`) stops the run as SIGTERM
/// does: the graph stopped in order, what was recorded kept. Its default
/// would end the launcher on the spot.
fn hang_up_is_terminate() {
    extern "C" fn on_hang_up(_: libc::c_int) {
        // SAFETY: getpid and kill are async-signal-safe.
        unsafe { libc::kill(libc::getpid(), libc::SIGTERM) };
    }
    // SAFETY: installs a handler that only sends a signal.
    unsafe { libc::signal(libc::SIGHUP, on_hang_up as *const () as libc::sighandler_t) };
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
    scenario_file::refuse_non_empty(&dir, "run directory")?;
    for sub in ["telemetry", "logs"] {
        std::fs::create_dir_all(dir.join(sub))
            .with_context(|| format!("cannot create {}", dir.join(sub).display()))?;
    }
    dir.canonicalize()
        .with_context(|| format!("cannot resolve {}", dir.display()))
}

/// Flies `flights` (of `scenario`) and writes the run directory. Returns the metrics of
/// a complete run; an interrupted or failed run is an error (its metrics
/// are on disk, marked incomplete). `graph.parallel_flights` flights fly at
/// once, each in its own namespace; the first failure stops the others.
pub fn fly_all(
    scenario: &Scenario,
    flights: Vec<FlightPlan>,
    src: &str,
    dir: &Path,
    bins: &Binaries,
    no_pin: bool,
) -> Result<RunMetrics> {
    let scenario_file = dir.join("scenario.toml");
    std::fs::write(&scenario_file, src)
        .with_context(|| format!("cannot write {}", scenario_file.display()))?;
    let mode = scenario.graph.mode.name();
    let mut base = RunMetrics::new(&scenario.name, mode);
    base.started = rfc3339_utc(SystemTime::now());
    write_metrics(dir, &base)?;
    let started = Instant::now();
    let run = RUNS.fetch_add(1, Ordering::Relaxed);
    let placement = placement::decide(&scenario.graph, no_pin);
    crate::say!("placement: {}", placement.why);
    let state = Flights {
        dir,
        bins,
        mode,
        started,
        run,
        parts: Mutex::new(flights.iter().map(|_| None).collect()),
        flights,
        base,
        bars: MultiProgress::new(),
        failure: Mutex::new(None),
        next: AtomicUsize::new(0),
        cancel: AtomicBool::new(false),
        placer: Placer::new(placement.policy)?,
    };
    let workers = (scenario.graph.parallel_flights.max(1) as usize).min(state.flights.len());
    std::thread::scope(|threads| {
        for _ in 0..workers {
            threads.spawn(|| state.work());
        }
    });
    state.finish()
}

/// The flights of one run and what their workers share.
struct Flights<'a> {
    dir: &'a Path,
    bins: &'a Binaries,
    mode: &'static str,
    started: Instant,
    /// This process's run number, for the namespaces.
    run: u32,
    flights: Vec<FlightPlan>,
    base: RunMetrics,
    bars: MultiProgress,
    /// Each flight's part of metrics.json as last known (in the air or
    /// finished), in the order of `flights` whatever order they finish in: the file
    /// is rewritten from these whenever one changes, so a killed launcher
    /// leaves every flight it started listed.
    parts: Mutex<Vec<Option<RunMetrics>>>,
    /// The first failure; it stops the other flights.
    failure: Mutex<Option<String>>,
    next: AtomicUsize,
    cancel: AtomicBool,
    placer: Placer,
}

impl Flights<'_> {
    /// One worker: flies the next flight until none is left or the run is
    /// cancelled.
    fn work(&self) {
        while !self.cancel.load(Ordering::Relaxed) {
            let slot = self.next.fetch_add(1, Ordering::Relaxed);
            let Some(plan) = self.flights.get(slot) else {
                break;
            };
            if !self.fly(slot, plan) {
                break;
            }
        }
    }

    /// Flies `plan`, the `slot`th of the run's flights; whether this worker goes on.
    fn fly(&self, slot: usize, plan: &FlightPlan) -> bool {
        let namespace = graph::flight_namespace(self.run, plan.index);
        let title = format!("flight {}/{} {}", slot + 1, self.flights.len(), plan.name);
        let progress = self.bars.add(progress_bar(plan, &title));
        let cpu = self.placer.place();
        let update = |o: &FlightOutcome| self.record(slot, plan, o);
        let ctx = FlightContext {
            plan,
            run_dir: self.dir,
            namespace: &namespace,
            bins: self.bins,
            progress: &progress,
            mode: self.mode,
            started: &self.base.started,
            cancel: &self.cancel,
            cpu,
            checkpoint: &update,
        };
        let flown = flight::fly(&ctx);
        self.placer.release(cpu);
        let outcome = match flown {
            Ok(o) => o,
            Err(e) => {
                self.finished(&progress, format!("{title}: failed"));
                self.fail(format!("flight {}: {e:#}", plan.name));
                return false;
            }
        };
        let ticks = format!("{}/{} ticks", outcome.rows.len(), plan.ticks());
        self.finished(
            &progress,
            format!("{title}: {ticks}, {}", summary_line(&outcome)),
        );
        if (outcome.interrupted && !outcome.cancelled) || outcome.fatal {
            self.fail(format!(
                "flight {}: {}",
                plan.name,
                outcome.diagnosis.clone().unwrap_or_default()
            ));
        }
        self.record(slot, plan, &outcome);
        true
    }

    /// A finished flight's bar gives way to its one line: above the other
    /// bars when they are drawn (stderr a terminal), and a plain line on
    /// stdout when that is a log or a pipe (or no bars are drawn).
    fn finished(&self, bar: &ProgressBar, line: String) {
        bar.finish_and_clear();
        self.bars.remove(bar);
        let bars_drawn = std::io::stderr().is_terminal();
        if bars_drawn {
            let _ = self.bars.println(&line);
        }
        if !bars_drawn || !std::io::stdout().is_terminal() {
            crate::say!("{line}");
        }
    }

    /// Keeps what `plan` (the `slot`th flight) has so far and rewrites
    /// metrics.json with it.
    fn record(&self, slot: usize, plan: &FlightPlan, o: &FlightOutcome) {
        let mut all = self.parts.lock().expect("not poisoned");
        all[slot] = Some(part(plan, o));
        let mut metrics = assemble(&self.base, &all);
        metrics.wall_s = self.started.elapsed().as_secs_f64();
        if let Err(e) = write_metrics(self.dir, &metrics) {
            self.fail(format!("{e:#}"));
        }
    }

    /// Notes the run's first failure and stops the other flights.
    fn fail(&self, why: String) {
        self.failure
            .lock()
            .expect("not poisoned")
            .get_or_insert(why);
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The run's metrics, complete if nothing failed.
    fn finish(self) -> Result<RunMetrics> {
        let mut metrics = assemble(&self.base, &self.parts.into_inner().expect("not poisoned"));
        metrics.wall_s = self.started.elapsed().as_secs_f64();
        let failure = self.failure.into_inner().expect("not poisoned");
        metrics.complete = failure.is_none();
        write_metrics(self.dir, &metrics)?;
        match failure {
            None => Ok(metrics),
            Some(why) => bail!(
                "{why}\nwhat was recorded is in {} (metrics.json: complete = false)",
                self.dir.display()
            ),
        }
    }
}

/// The run's metrics from each flight's part, in flight order.
fn assemble(base: &RunMetrics, parts: &[Option<RunMetrics>]) -> RunMetrics {
    let mut metrics = base.clone();
    for p in parts.iter().flatten() {
        metrics.tracking.extend(p.tracking.iter().cloned());
        metrics.attitude.extend(p.attitude.iter().cloned());
        metrics.services.extend(p.services.iter().cloned());
        metrics.events.extend(p.events.iter().cloned());
        metrics.robustness.extend(p.robustness.iter().cloned());
    }
    metrics
}

/// One flight's results (finished or so far) as its part of the run's metrics.
fn part(plan: &FlightPlan, o: &FlightOutcome) -> RunMetrics {
    let mut metrics = RunMetrics::default();
    record(&mut metrics, plan, o);
    metrics
}

/// Adds one flight's results to the run's metrics.
fn record(metrics: &mut RunMetrics, plan: &FlightPlan, o: &FlightOutcome) {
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
    let divergence = o.diagnosis.as_deref().filter(|_| o.diverged);
    metrics
        .robustness
        .extend(quadmpc_metrics::robustness(plan, &o.rows, divergence));
    if plan.is_attitude_only() {
        let mut m = quadmpc_metrics::attitude(plan, &o.rows);
        m.diverged = o.diverged;
        m.diagnosis = diagnosis;
        m.complete = finished;
        metrics.attitude.push(m);
    } else {
        let mut m = quadmpc_metrics::tracking(plan, &o.rows);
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

fn progress_bar(plan: &FlightPlan, title: &str) -> ProgressBar {
    let bar = ProgressBar::new(plan.ticks());
    let style =
        ProgressStyle::with_template("{prefix:.bold} [{bar:30}] {pos}/{len} ticks {elapsed} {msg}")
            .expect("valid template")
            .progress_chars("=> ");
    bar.set_style(style);
    bar.set_prefix(title.to_string());
    bar
}

fn summary_line(o: &FlightOutcome) -> String {
    let missed = o.rows.last().map_or(0, |r| r.missed_ticks);
    let mut s = format!(
        "{:.1} s wall, {:.0} ticks/s, {missed} missed",
        o.wall_s, o.services.ticks_per_s
    );
    s.push_str(if o.diverged {
        ", DIVERGED"
    } else if o.interrupted {
        ", interrupted"
    } else if o.fatal {
        ", failed"
    } else {
        ", ok"
    });
    if let Some(d) = &o.diagnosis {
        s.push_str(&format!(" — {d}"));
    }
    s
}

/// The tables of the run on the terminal.
fn print_summary(m: &RunMetrics) {
    print_tracking(m);
    print_attitude(m);
    print_graph(m);
    for e in &m.events {
        crate::say!(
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

fn print_tracking(m: &RunMetrics) {
    if !m.tracking.is_empty() {
        crate::say!(
            "\n{:<44} {:<9} {:>8} {:>8} {:>8} {:>8} {:>6}",
            "tracking flight",
            "ctrl",
            "rmse x",
            "rmse y",
            "rmse z",
            "max err",
            "missed"
        );
        for t in &m.tracking {
            let max = t.max_err_m.x.max(t.max_err_m.y).max(t.max_err_m.z);
            crate::say!(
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
}

fn print_attitude(m: &RunMetrics) {
    if !m.attitude.is_empty() {
        crate::say!(
            "\n{:<44} {:<9} {:>22} {:>24}",
            "attitude flight",
            "ctrl",
            "overshoot r/p/y %",
            "settling r/p/y s"
        );
        let settle = |s: Option<f64>| s.map_or("-".to_string(), |v| format!("{v:.2}"));
        for a in &m.attitude {
            crate::say!(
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
}

/// Per flight the loop's rate, its IPC share and the MPC's compute, then
/// each flight's margin and late ticks.
fn print_graph(m: &RunMetrics) {
    if !m.services.is_empty() {
        crate::say!(
            "\n{:<44} {:>9} {:>10} {:>22}",
            "graph",
            "ticks/s",
            "IPC share",
            "attitude-mpc µs p50/p99"
        );
        for s in &m.services {
            let mpc = s
                .services
                .get(ServiceKind::AttitudeMpc.name())
                .map_or("-".to_string(), |m| {
                    format!("{:.0}/{:.0}", m.compute_us.median, m.compute_us.p99)
                });
            crate::say!(
                "{:<44} {:>9.0} {:>9.1}% {:>22}",
                s.flight,
                s.ticks_per_s,
                100.0 * s.ipc_share,
                mpc
            );
        }
    }
    for s in &m.services {
        print_lateness(s, m.mode == "real-time");
    }
}

/// A flight's margin and its late ticks, where they went.
fn print_lateness(s: &shared_types::outputs::FlightServices, real_time: bool) {
    let l = &s.answer_latency_us;
    if real_time && l.max > 0.0 {
        crate::say!(
            "{}: the MPC's answer came {:.2} ms (median) / {:.2} ms (p99) / {:.2} ms (max) after the plant's tick",
            s.flight,
            l.median / 1000.0,
            l.p99 / 1000.0,
            l.max / 1000.0
        );
    }
    for t in s.late_ticks.iter().take(5) {
        let hops: Vec<String> = shared_types::graph::chain()
            .map(|n| n.service.name())
            .zip(&t.hops_ms)
            .map(|(name, h)| match h {
                Some(ms) => format!("{name} {ms:.2} ms"),
                None => format!("{name} no answer"),
            })
            .collect();
        crate::say!(
            "{}: tick {} ({:.2} s) missed: late {} ({})",
            s.flight,
            t.tick,
            t.t_s,
            t.service,
            hops.join(", ")
        );
    }
    if s.late_ticks.len() > 5 {
        crate::say!(
            "{}: … {} in metrics.json",
            s.flight,
            crate::count(s.late_ticks.len() - 5, "more late tick")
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
