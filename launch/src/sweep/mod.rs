//! `quadmpc sweep SCENARIO --out DIR` (docs/sweeps.md): Monte-Carlo samples
//! of the scenario's `[sweep]` draws, every controller on the same draws,
//! on all cores in this process (or through the process graph with
//! `--graph`); rows.csv, summary.json, the worst and best samples again
//! with telemetry, report.md and report/sweep.png. `quadmpc sweep merge`
//! joins shards.

pub mod default_job;
mod extremes;
mod files;
mod graph;
mod interrupt;
pub mod merge;
mod report_md;
pub mod shard;

use crate::scenario_file;
use anyhow::{Result, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use quadmpc_sweep::{SummaryContext, draw, fly_samples, summarize};
use shared_types::scenario::{FlightPlan, MAX_SAMPLES, NoiseSeed, Scenario, SweepSettings};
use shared_types::sweep::{Shard, SweepRow, SweepSummary};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::Ordering;
use std::time::Instant;

pub use files::{read_rows, read_summary};
pub use report_md::section as report_section;

/// Which flights keep their telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Telemetry {
    /// The worst and best sample of each controller and case.
    Extremes,
    /// Every sample (large: one run directory per sample; through the
    /// graph, with the recording of every message).
    All,
    /// None: rows.csv and summary.json only.
    None,
}

/// What `quadmpc sweep` was asked.
#[derive(Debug, Clone)]
pub struct SweepArgs {
    pub scenario: PathBuf,
    /// `--set key=value` overrides of the scenario.
    pub set: Vec<String>,
    pub samples: Option<u32>,
    pub seed: Option<u64>,
    pub jobs: Option<usize>,
    pub shard: Option<String>,
    pub shards: Option<u32>,
    pub graph: bool,
    pub out: PathBuf,
    pub telemetry: Telemetry,
}

/// A sweep as resolved from the scenario and the command line.
pub(crate) struct Plan {
    pub scenario: Scenario,
    pub src: String,
    pub settings: SweepSettings,
    pub seed: u64,
    pub samples: u32,
    pub shard: Option<Shard>,
}

impl Plan {
    /// The sweep its `[sweep]` declares (samples and seed from there, every
    /// shard).
    fn new(scenario: Scenario, src: String) -> Self {
        let settings = scenario.sweep.clone().unwrap_or_default();
        Self {
            seed: settings.seed,
            samples: settings.samples,
            shard: None,
            src,
            settings,
            scenario,
        }
    }

    /// The sample indices this process flies.
    fn indices(&self) -> Vec<u32> {
        (0..self.samples)
            .filter(|i| self.shard.is_none_or(|s| i % s.count == s.index))
            .collect()
    }

    /// Whether the samples differ: a draw that varies, or noise that each
    /// sample seeds anew.
    pub fn random(&self) -> bool {
        let noisy = |p: &FlightPlan| {
            p.sensors.attitude_sigma_rad > 0.0
                || p.sensors.body_rate_sigma_rad_s > 0.0
                || p.sensors.position_sigma_m > 0.0
                || p.disturbance_sigma_rad > 0.0
                || p.wind.turbulence.is_some()
        };
        draw::varies(&self.settings)
            || (self.settings.noise_seed == NoiseSeed::PerSample
                && (self.settings.turbulence_w20_m_s.is_some()
                    || self.scenario.flights().iter().any(noisy)))
    }

    fn context(&self, mode: &str, complete: bool, wall_s: f64) -> SummaryContext {
        SummaryContext {
            scenario: self.scenario.name.clone(),
            seed: self.seed,
            samples: self.samples,
            shard: self.shard,
            complete,
            mode: mode.to_string(),
            random: self.random(),
            draws: self.settings.describe(),
            wall_s,
        }
    }
}

/// How a resolved sweep is flown and kept.
struct Options<'a> {
    out: &'a Path,
    jobs: Option<usize>,
    graph: bool,
    telemetry: Telemetry,
}

pub fn main(args: &SweepArgs) -> Result<()> {
    let plan = resolve(args)?;
    let options = Options {
        out: &args.out,
        jobs: args.jobs,
        graph: args.graph,
        telemetry: args.telemetry,
    };
    execute(&plan, &options).map(drop)
}

fn execute(plan: &Plan, o: &Options) -> Result<SweepSummary> {
    let indices = plan.indices();
    files::create_dir(o.out)?;
    std::fs::write(o.out.join("scenario.toml"), &plan.src)?;
    interrupt::install();
    let jobs = o
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let mode = if o.graph { "graph" } else { "in-process" };
    crate::say!(
        "sweep of '{}': {} of {}{}, seed {}, {}, {mode}",
        plan.scenario.name,
        indices.len(),
        crate::count(plan.samples as usize, "sample"),
        plan.shard.map_or(String::new(), |s| format!(
            " (shard {}/{})",
            s.index, s.count
        )),
        plan.seed,
        crate::count(jobs, "worker")
    );
    let started = Instant::now();
    let (mut rows, flown) = fly(plan, &indices, jobs, o)?;
    let complete = flown.is_ok() && !interrupt::requested();
    rows.sort_by_key(|r| r.sample);
    files::write_rows(o.out, &rows)?;
    let summary = summarize(
        &rows,
        plan.context(mode, complete, started.elapsed().as_secs_f64()),
    );
    files::write_summary(o.out, &summary)?;
    print_summary(&summary);
    if o.telemetry == Telemetry::Extremes {
        extremes::write(o.out, plan, &summary)?;
    }
    report_md::write(o.out, &summary)?;
    render_page(o.out);
    flown?;
    if !complete {
        bail!(
            "interrupted: {} of {} flown; rows.csv and summary.json in {} hold them",
            summary.samples_flown,
            crate::count(indices.len(), "sample"),
            o.out.display()
        );
    }
    Ok(summary)
}

/// The scenario, its `[sweep]`, and the command line's overrides.
pub(crate) fn resolve(args: &SweepArgs) -> Result<Plan> {
    let (scenario, src) = scenario_file::load_with(Some(&args.scenario), &args.set)?;
    let mut plan = Plan::new(scenario, src);
    plan.samples = args.samples.unwrap_or(plan.samples);
    if !(1..=MAX_SAMPLES).contains(&plan.samples) {
        bail!("--samples {}: must be 1..={MAX_SAMPLES}", plan.samples);
    }
    plan.seed = args.seed.unwrap_or(plan.seed);
    plan.shard = shard::resolve(args.shard.as_deref(), args.shards, |k| {
        std::env::var(k).ok()
    })?;
    Ok(plan)
}

/// Flies the samples, appending each to rows.csv as it lands. Returns the
/// rows and how the flying ended.
fn fly(
    plan: &Plan,
    indices: &[u32],
    jobs: usize,
    o: &Options,
) -> Result<(Vec<SweepRow>, Result<()>)> {
    let file = Mutex::new(files::RowsFile::create(o.out)?);
    let rows = Mutex::new(Vec::new());
    let bar = progress(indices.len());
    let write_error = Mutex::new(None);
    let done = |sample: Vec<SweepRow>| {
        if let Err(e) = file.lock().expect("not poisoned").append(&sample) {
            write_error.lock().expect("not poisoned").get_or_insert(e);
            interrupt::STOP.store(true, Ordering::Relaxed);
        }
        rows.lock().expect("not poisoned").extend(sample);
        bar.inc(1);
    };
    let flown = if o.graph {
        let record = o.telemetry == Telemetry::All;
        graph::fly(plan, indices, jobs, o.out, record, &done)
    } else {
        let keep = (o.telemetry == Telemetry::All).then_some(o.out);
        fly_in_process(plan, indices, jobs, keep, &done)
    };
    bar.finish();
    let flown = match write_error.into_inner().expect("not poisoned") {
        Some(e) => Err(e),
        None => flown,
    };
    Ok((rows.into_inner().expect("not poisoned"), flown))
}

fn fly_in_process(
    plan: &Plan,
    indices: &[u32],
    jobs: usize,
    keep: Option<&Path>,
    done: &(dyn Fn(Vec<SweepRow>) + Sync),
) -> Result<()> {
    let landed = |sample: &quadmpc_sweep::Sample, rows: Vec<SweepRow>| {
        if let Some(dir) = keep {
            extremes::write_sample(dir, "samples", sample, plan).map_err(|e| format!("{e:#}"))?;
        }
        done(rows);
        Ok(())
    };
    fly_samples(
        &plan.scenario,
        &plan.settings,
        plan.seed,
        indices,
        jobs,
        &interrupt::STOP,
        landed,
    )?;
    Ok(())
}

fn progress(samples: usize) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(samples as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} samples  {per_sec:.1}  {elapsed_precise} elapsed  ETA {eta}",
        )
        .expect("a valid template"),
    );
    bar
}

fn print_summary(s: &SweepSummary) {
    for case in &s.cases {
        crate::say!("{}", case.case);
        for c in &case.controllers {
            let rmse = c.rmse.map_or("—".to_string(), |r| {
                format!(
                    "{} {} (95 % CI {}–{})",
                    quadmpc_metrics::format::num(r.mean),
                    case.unit,
                    r.ci95
                        .map_or("—".into(), |c| quadmpc_metrics::format::num(c[0])),
                    r.ci95
                        .map_or("—".into(), |c| quadmpc_metrics::format::num(c[1])),
                )
            });
            crate::say!(
                "  {:<18} rmse {rmse}, failures {}/{}",
                c.controller,
                c.failures,
                c.n
            );
        }
    }
    for c in s.comparisons.iter().filter(|c| c.significant) {
        crate::say!(
            "  {}: {} vs {} on {}: {}",
            c.case,
            c.a,
            c.b,
            c.metric,
            c.verdict
        );
    }
}

/// A sweep directory, not a run directory: rows and a summary, no metrics.json.
pub fn is_sweep(dir: &Path) -> bool {
    dir.join(files::SUMMARY).is_file() && dir.join(files::ROWS).is_file()
}

/// `quadmpc report` of a sweep directory: report.md and report/sweep.png
/// again from summary.json and rows.csv.
pub fn report(dir: &Path) -> Result<()> {
    let md = report_md::write(dir, &read_summary(dir)?)?;
    crate::say!("wrote {}", md.display());
    render_page(dir);
    Ok(())
}

/// report/sweep.png; a renderer that fails costs only the picture.
fn render_page(dir: &Path) {
    match quadmpc_dashboard::render_sweep(dir) {
        Ok(page) => crate::say!("wrote {} ({:.1} s)", page.path.display(), page.seconds),
        Err(e) => eprintln!(
            "warning: cannot render {}/report/sweep.png: {e}",
            dir.display()
        ),
    }
}
