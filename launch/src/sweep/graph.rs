//! `quadmpc sweep --graph`: every flight of every sample through the five
//! processes, `jobs` flights at once, each in its own iceoryx2 namespace and
//! run directory (`graph/sample-NNNNNN/`, with its telemetry and logs).

use super::{Plan, interrupt};
use crate::flight::{self, FlightContext};
use crate::graph::{self as process_graph, Binaries};
use crate::placement::{self, Placer};
use anyhow::{Context, Result, bail};
use indicatif::ProgressBar;
use quadmpc_sweep::summary::sample_dir;
use quadmpc_sweep::{Flown, Sample};
use shared_types::outputs::rfc3339_utc;
use shared_types::scenario::{FlightPlan, Record};
use shared_types::sweep::SweepRow;
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};
use std::time::SystemTime;

/// Sweeps started by this process, for unique namespaces.
static SWEEPS: AtomicU32 = AtomicU32::new(0);

/// Flies the samples; each sample's rows go to `done` once all its flights
/// landed. Their messages are recorded (MCAP) only if `record`: a sweep's
/// thousands of flights would fill the disk.
pub fn fly(
    plan: &Plan,
    indices: &[u32],
    jobs: usize,
    out: &Path,
    record: bool,
    done: &(dyn Fn(Vec<SweepRow>) + Sync),
) -> Result<()> {
    let bins = Binaries::locate()?;
    let placement = placement::decide(&plan.scenario.graph, false);
    let ctx = Shared {
        plan,
        out,
        record,
        bins: &bins,
        run: SWEEPS.fetch_add(1, Ordering::Relaxed),
        started: rfc3339_utc(SystemTime::now()),
        placer: Placer::new(placement.policy)?,
        next: AtomicUsize::new(0),
        failure: Mutex::new(None),
    };
    std::thread::scope(|threads| {
        for _ in 0..jobs.min(indices.len()).max(1) {
            threads.spawn(|| ctx.work(indices, done));
        }
    });
    match ctx.failure.into_inner().expect("not poisoned") {
        Some(why) => bail!(why),
        None => Ok(()),
    }
}

struct Shared<'a> {
    plan: &'a Plan,
    out: &'a Path,
    record: bool,
    bins: &'a Binaries,
    run: u32,
    started: String,
    placer: Placer,
    next: AtomicUsize,
    failure: Mutex<Option<String>>,
}

impl Shared<'_> {
    /// One worker: the next sample's flights, one after another, until
    /// none is left or the sweep stops.
    fn work(&self, indices: &[u32], done: &(dyn Fn(Vec<SweepRow>) + Sync)) {
        while !interrupt::STOP.load(Ordering::Relaxed) {
            let Some(&i) = indices.get(self.next.fetch_add(1, Ordering::Relaxed)) else {
                break;
            };
            match self.sample(i) {
                Ok(Some(rows)) => done(rows),
                Ok(None) => break,
                Err(e) => {
                    self.failure
                        .lock()
                        .expect("not poisoned")
                        .get_or_insert(format!("{e:#}"));
                    interrupt::STOP.store(true, Ordering::Relaxed);
                }
            }
        }
    }

    /// The rows of sample `i`; `None` when the sweep stopped mid-sample.
    fn sample(&self, i: u32) -> Result<Option<Vec<SweepRow>>> {
        let p = self.plan;
        let mut sample = Sample::new(&p.scenario, &p.settings, p.seed, i)?;
        if !self.record {
            sample.scenario.graph.record = Record::None;
        }
        let dir = self.out.join(sample_dir("graph", i));
        for sub in ["telemetry", "logs"] {
            std::fs::create_dir_all(dir.join(sub))
                .with_context(|| format!("cannot create {}", dir.join(sub).display()))?;
        }
        let src = super::extremes::resolved(&sample.scenario, i, p)?;
        std::fs::write(dir.join("scenario.toml"), src)?;
        let mut rows = Vec::new();
        let flights = sample.scenario.flights();
        for plan in &flights {
            match self.flight(&sample, plan, &dir, i as usize * flights.len())? {
                Some(row) => rows.push(row),
                None => return Ok(None),
            }
        }
        Ok(Some(rows))
    }

    fn flight(
        &self,
        sample: &Sample,
        plan: &FlightPlan,
        dir: &Path,
        first: usize,
    ) -> Result<Option<SweepRow>> {
        let namespace = process_graph::flight_namespace(self.run, first + plan.index);
        let cpu = self.placer.place();
        let progress = ProgressBar::hidden();
        let mode = plan.graph.mode.name();
        let ctx = FlightContext {
            plan,
            run_dir: dir,
            namespace: &namespace,
            bins: self.bins,
            progress: &progress,
            mode,
            started: &self.started,
            cancel: &interrupt::STOP,
            cpu,
            checkpoint: &|_| {},
        };
        let flown = flight::fly(&ctx);
        self.placer.release(cpu);
        let o = flown.with_context(|| format!("sample {}: flight {}", sample.index, plan.name))?;
        if o.interrupted {
            return Ok(None);
        }
        if o.fatal {
            bail!(
                "sample {}: flight {}: {}",
                sample.index,
                plan.name,
                o.diagnosis.unwrap_or_default()
            );
        }
        let flown = Flown {
            telemetry: &o.rows,
            controller: plan.controller,
            diagnosis: o.diagnosis.clone().filter(|_| o.diverged),
            missed_ticks: o.rows.last().map_or(0, |r| r.missed_ticks),
            wall_s: o.wall_s,
        };
        Ok(Some(sample.row(plan, &flown)))
    }
}
