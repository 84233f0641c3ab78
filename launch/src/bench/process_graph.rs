//! The process graph: one IPC hop between two processes, and the circle flown
//! in lock-step through the five service processes, recorded or not.

use crate::flight::{self, FlightContext, FlightOutcome};
use crate::graph::Binaries;
use anyhow::{Context, Result, bail};
use quadmpc_metrics::percentiles;
use shared_types::outputs::{BenchFlight, BenchService, rfc3339_utc};
use shared_types::scenario::{FlightPlan, Record, ReferenceTiming, Scenario};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::SystemTime;

/// The circle of `scenarios/circle.toml`, flown by the bench: its first
/// experiment, LMPC only, for the thesis's full reference length (43 s,
/// docs/thesis.md), in lock-step.
const CIRCLE_TOML: &str = include_str!("../../../scenarios/circle.toml");

/// The bench's flight: `scenarios/circle.toml` cut to LMPC and the full
/// reference length, in lock-step, recorded as `record` says.
struct Circle {
    text: String,
    scenario: Scenario,
    plan: FlightPlan,
    source: String,
}

impl Circle {
    fn new(record: Record) -> Result<Self> {
        let mut doc: toml_edit::DocumentMut = CIRCLE_TOML
            .parse()
            .context("scenarios/circle.toml is not TOML")?;
        let duration = ReferenceTiming::default().duration_s;
        // As the scenario file spells it.
        let record = serde_json::to_value(record)?
            .as_str()
            .context("graph.record is a name")?
            .to_string();
        doc["reference"]["duration_s"] = toml_edit::value(duration);
        doc["graph"]["mode"] = toml_edit::value("lock-step");
        doc["graph"]["parallel_flights"] = toml_edit::value(1);
        doc["graph"]["record"] = toml_edit::value(&record);
        let experiments = doc["experiments"]
            .as_array_of_tables_mut()
            .context("scenarios/circle.toml has no [[experiments]]")?;
        experiments.retain(|e| e.get("kind").and_then(|k| k.as_str()) == Some("tracking"));
        while experiments.len() > 1 {
            experiments.remove(1);
        }
        let first = experiments
            .get_mut(0)
            .context("scenarios/circle.toml has no tracking experiment")?;
        first["controllers"] = toml_edit::value(toml_edit::Array::from_iter(["lmpc"]));
        let text = doc.to_string();
        let scenario = Scenario::parse(&text)
            .map_err(|e| anyhow::anyhow!("bench flight from scenarios/circle.toml: {e}"))?;
        let source = format!(
            "scenarios/circle.toml, first tracking experiment, lmpc only, reference.duration_s = {duration}, lock-step, graph.record = {record}"
        );
        let flights = scenario.flights();
        let [plan] = flights.as_slice() else {
            bail!(
                "the bench flight should be one flight, got {}",
                flights.len()
            );
        };
        let plan = plan.clone();
        Ok(Self {
            text,
            scenario,
            plan,
            source,
        })
    }

    /// Flies the circle through the five service processes with the
    /// launcher's flight code, in a directory and namespace of this process
    /// that are removed afterwards (the namespace swept by a later run if
    /// this process is killed). Only a flight flown through counts.
    fn fly(&self, bins: &Binaries) -> Result<FlightOutcome> {
        let dir = std::env::temp_dir().join(format!("quadmpc-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let result = self.fly_in(&dir, bins);
        let _ = std::fs::remove_dir_all(&dir);
        result
    }

    fn fly_in(&self, dir: &Path, bins: &Binaries) -> Result<FlightOutcome> {
        let plan = &self.plan;
        std::fs::create_dir_all(dir.join("telemetry"))?;
        let scenario_file = dir.join("scenario.toml");
        std::fs::write(&scenario_file, &self.text)
            .with_context(|| format!("cannot write {}", scenario_file.display()))?;
        let namespace = format!("q{}rbench", std::process::id());
        let progress = indicatif::ProgressBar::hidden();
        let cancel = AtomicBool::new(false);
        let ctx = FlightContext {
            plan,
            run_dir: dir,
            namespace: &namespace,
            bins,
            progress: &progress,
            mode: "lock-step",
            started: &rfc3339_utc(SystemTime::now()),
            cancel: &cancel,
            cpu: crate::placement::Placer::new(
                crate::placement::decide(&self.scenario.graph, false).policy,
            )?
            .place(),
            checkpoint: &|_| {},
        };
        let o = flight::fly(&ctx)?;
        if o.interrupted || o.fatal || o.diverged || o.rows.len() as u64 != plan.ticks() {
            bail!(
                "the bench flight did not fly through ({} of {} ticks){}",
                o.rows.len(),
                plan.ticks(),
                o.diagnosis
                    .as_deref()
                    .map_or(String::new(), |d| format!(": {d}"))
            );
        }
        if !o.leftovers.is_empty() {
            bail!(
                "the bench flight left shared memory behind: {:?}",
                o.leftovers
            );
        }
        Ok(o)
    }

    /// The plant's clock, first tick to last, s.
    fn loop_wall_s(o: &FlightOutcome) -> f64 {
        o.rows.len() as f64 / o.services.ticks_per_s
    }
}

/// Flies the circle, recorded as by default, and times it.
pub fn graph_flight(bins: &Binaries) -> Result<BenchFlight> {
    let circle = Circle::new(Record::default())?;
    let o = circle.fly(bins)?;
    let plan = &circle.plan;
    let ticks = o.rows.len() as u64;
    let wall_s = Circle::loop_wall_s(&o);
    let tick_us = wall_s * 1e6 / ticks as f64;
    let critical_compute_us = o
        .rows
        .iter()
        .map(shared_types::graph::critical_path_us)
        .sum::<f64>()
        / ticks as f64;
    let services = o
        .services
        .services
        .iter()
        .map(|(label, m)| {
            let mem = o.memory.get(label).copied().unwrap_or_default();
            (
                label.clone(),
                BenchService {
                    compute_us: m.compute_us,
                    peak_rss_kib: mem.peak_kib,
                    rss_kib: mem.now_kib,
                },
            )
        })
        .collect();
    Ok(BenchFlight {
        source: circle.source,
        flight: plan.name.clone(),
        ticks,
        sim_s: plan.duration_s,
        wall_s,
        total_wall_s: o.wall_s,
        ticks_per_s: o.services.ticks_per_s,
        realtime_factor: plan.duration_s / wall_s,
        tick_us,
        critical_compute_us,
        ipc_share: (tick_us - critical_compute_us) / tick_us,
        services,
    })
}

/// The circle flown with and without its recording: medians of each.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingOverhead {
    /// Flights of each kind.
    pub flights: usize,
    /// Spawning the processes to their cleanup (the MCAP finished), s.
    pub with_s: f64,
    pub without_s: f64,
    /// The plant's clock, first tick to last, s.
    pub loop_with_s: f64,
    pub loop_without_s: f64,
    /// Size of one flight's recording, and its ticks.
    pub mcap_bytes: u64,
    pub ticks: u64,
    /// Messages the recordings lost, all flights.
    pub lost_messages: u64,
}

impl RecordingOverhead {
    /// How much longer a recorded flight takes, wall time spawn to cleanup.
    pub fn ratio(&self) -> f64 {
        self.with_s / self.without_s
    }
}

/// Flies the circle `pairs` times with and without recording, alternating
/// which goes first, so a drift of the machine's load weighs on both alike.
pub fn recording_overhead(bins: &Binaries, pairs: usize) -> Result<RecordingOverhead> {
    let with = Circle::new(Record::Mcap)?;
    let without = Circle::new(Record::None)?;
    let (mut walls, mut loops) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
    let (mut bytes, mut lost, mut ticks) = (Vec::new(), 0, 0);
    for pair in 0..pairs {
        let order = if pair % 2 == 0 { [0, 1] } else { [1, 0] };
        for i in order {
            let o = [&with, &without][i].fly(bins)?;
            walls[i].push(o.wall_s);
            loops[i].push(Circle::loop_wall_s(&o));
            ticks = o.rows.len() as u64;
            if let Some(r) = &o.services.recording {
                bytes.push(r.bytes as f64);
                lost += r.lost_messages;
            }
        }
    }
    if bytes.len() != pairs {
        bail!("a recorded bench flight has no recording");
    }
    let median = |v: &[f64]| percentiles(v).median;
    Ok(RecordingOverhead {
        flights: pairs,
        with_s: median(&walls[0]),
        without_s: median(&walls[1]),
        loop_with_s: median(&loops[0]),
        loop_without_s: median(&loops[1]),
        mcap_bytes: median(&bytes) as u64,
        ticks,
        lost_messages: lost,
    })
}

/// The hidden subcommand the bench starts as the echo side of the IPC hop.
pub const ECHO_SUBCOMMAND: &str = "ipc-echo";

/// One IPC hop with this thread on the first allowed CPU and the echo side
/// (this executable's [`ECHO_SUBCOMMAND`]) on the same CPU, or on the second
/// if `across`; `None` when there is no second CPU.
pub fn ipc_hop(round_trips: usize, across: bool) -> Result<Option<Vec<f64>>> {
    let exe = std::env::current_exe().context("cannot find the quadmpc executable")?;
    let cpus = quadmpc_services::cpu::allowed()?;
    let (Some(&here), Some(&there)) = (cpus.first(), cpus.get(usize::from(across))) else {
        return Ok(None);
    };
    let namespace = format!("q{}rhop", std::process::id());
    quadmpc_services::cpu::on_cpu(here, || {
        quadmpc_services::hop::measure(&namespace, round_trips, |ns| {
            let mut cmd = Command::new(&exe);
            cmd.args([ECHO_SUBCOMMAND, "--namespace", ns])
                .stdin(Stdio::null())
                .stdout(Stdio::null());
            quadmpc_services::cpu::pin(&mut cmd, there);
            cmd.spawn()
                .with_context(|| format!("cannot start {} {ECHO_SUBCOMMAND}", exe.display()))
        })
    })?
    .map(Some)
}
