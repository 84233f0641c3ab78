//! The flight's life: open the ports and start the services, wait for them
//! to be ready, fly (one pass of the parts every [`SUPERVISION_PERIOD`] or
//! on a message), drain the plant's last messages, land.

use super::events::Schedule;
use super::logbook::Logbook;
use super::outcome::{FlightOutcome, Interruption, Tally, remove_live, write_live};
use super::supervise::Supervision;
use super::swaps::Swaps;
use super::watch::Watch;
use super::{Control, Flight, FlightContext, READY_TIMEOUT};
use crate::graph::Graph;
use crate::recorder::Recorder;
use crate::recording::FlightRecording;
use anyhow::{Context, Result, bail};
use quadmpc_services::event_loop::{self, Ending, Next};
use quadmpc_services::namespace;
use quadmpc_services::topic::Inbox;
use shared_types::outputs::{flight_stem, plan_file, recording_file, telemetry_file};
use shared_types::scenario::{FlightPlan, Record};
use shared_types::services::{LOOP_BUFFER, RECORDER_BUFFER, STATUS, SWAP_REQUEST};
use shared_types::{LoopControl, ServiceKind, ServiceStatus, SwapRequest};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Children are reaped, events applied and telemetry written this often.
const SUPERVISION_PERIOD: Duration = Duration::from_millis(10);
/// After the plant is done, how long to wait for the rest of its messages.
const DRAIN_TIMEOUT: Duration = Duration::from_secs(2);

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Stage {
    Starting {
        since: Instant,
    },
    Flying,
    /// The plant is done at `tick`; waiting for the rest of its messages.
    Draining {
        since: Instant,
        tick: u64,
    },
    Over,
}

/// Flies one flight. Errors are problems of the setup (a binary that does
/// not start, a service that never gets ready); what happens during the
/// flight is in the outcome.
pub fn fly(ctx: &FlightContext) -> Result<FlightOutcome> {
    let started = Instant::now();
    let plan = ctx.plan;
    let graph = new_graph(ctx)?;
    // The launcher creates every service before the children open them.
    let node = namespace::node(ctx.namespace, "launcher")?;
    let status = Inbox::<ServiceStatus>::open(&node, &STATUS, RECORDER_BUFFER)?;
    let requests = Inbox::<SwapRequest>::open(&node, &SWAP_REQUEST, LOOP_BUFFER)?;
    let csv = ctx.run_dir.join(telemetry_file(&plan.name));
    let recording = match plan.graph.record {
        Record::Mcap => Some(FlightRecording::create(
            &ctx.run_dir.join(recording_file(&plan.name)),
            plan,
        )?),
        Record::None => None,
    };
    let mut f = Flight {
        ctx,
        recorder: Recorder::open(&node, &csv, plan.ticks(), recording)?,
        control: Control::open(&node)?,
        swaps: Swaps::open(&node)?,
        _node: node,
        graph,
        stage: Stage::Starting {
            since: Instant::now(),
        },
        schedule: Schedule::new(&plan.events),
        supervision: Supervision::default(),
        watch: Watch::new(ctx.cpu),
        logbook: Logbook::default(),
        tally: Tally::new(started),
    };
    f.spawn_services()?;
    let ending = event_loop::run(&[status.listener(), requests.listener()], || {
        f.wake(&status, &requests)
    });
    drop((status, requests));
    let how = f.interruption(ending)?;
    f.finish(how)
}

/// The flight's processes, not started yet: its plan written, its logs
/// under `logs/<flight stem>/`.
fn new_graph(ctx: &FlightContext) -> Result<Graph> {
    let stem = flight_stem(&ctx.plan.name);
    Graph::new(
        ctx.namespace,
        ctx.bins,
        &write_plan(ctx.run_dir, ctx.plan)?,
        &ctx.run_dir.join("logs").join(&stem),
        ctx.cpu,
    )
}

/// Writes the flight's plan where its services read it.
fn write_plan(run_dir: &Path, plan: &FlightPlan) -> Result<PathBuf> {
    let path = run_dir.join(plan_file(plan.index));
    std::fs::create_dir_all(path.parent().expect("plans/ of the run"))?;
    let json = serde_json::to_string_pretty(plan).expect("a plan serialises");
    std::fs::write(&path, json).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

impl Flight<'_> {
    fn spawn_services(&mut self) -> Result<()> {
        let ctx = self.ctx;
        for kind in ServiceKind::ALL {
            let i = self.graph.spawn(
                kind,
                (kind == ServiceKind::AttitudeMpc).then_some(ctx.plan.controller),
            )?;
            if let Some(controller) = self.graph.procs[i].controller {
                self.swaps.adopt(controller);
            }
        }
        self.watch
            .pin(ctx.cpu, self.graph.procs.iter().map(|p| p.pid));
        ctx.progress.set_length(ctx.plan.ticks());
        ctx.progress.set_position(0);
        (ctx.checkpoint)(&self.snapshot());
        write_live(ctx)
    }

    /// One pass: statuses, children, telemetry, events, handover.
    fn wake(&mut self, status: &Inbox<ServiceStatus>, swaps: &Inbox<SwapRequest>) -> Result<Next> {
        if self.ctx.cancel.load(Ordering::Relaxed) {
            return Ok(Next::Done);
        }
        self.read_statuses(status)?;
        self.read_swap_requests(swaps)?;
        self.recorder.drain()?;
        self.supervise()?;
        self.watch_cpu()?;
        let next_pass = Next::WaitUntil(Instant::now() + SUPERVISION_PERIOD);
        let goes_on = match self.stage {
            Stage::Starting { since } => {
                self.start_when_ready(since)?;
                true
            }
            Stage::Flying => self.fly_pass()?,
            Stage::Draining { since, tick } => !self.drained(since, tick),
            Stage::Over => false,
        };
        if goes_on { Ok(next_pass) } else { self.stop() }
    }

    /// Hands control to the first MPC and starts the clock once every
    /// service is ready.
    fn start_when_ready(&mut self, since: Instant) -> Result<()> {
        if self.graph.procs.iter().all(|p| p.ready) {
            self.send_handover(0)?;
            self.go()?;
            self.stage = Stage::Flying;
            self.watch.flying();
        } else if since.elapsed() > READY_TIMEOUT {
            let waiting: Vec<String> = self
                .graph
                .procs
                .iter()
                .filter(|p| !p.ready)
                .map(|p| p.label())
                .collect();
            bail!(
                "{} did not report ready within {} s",
                waiting.join(", "),
                READY_TIMEOUT.as_secs()
            );
        }
        Ok(())
    }

    /// One pass in the air; whether the flight goes on.
    fn fly_pass(&mut self) -> Result<bool> {
        self.recorder.emit(&self.swaps.names, false)?;
        self.apply_events()?;
        self.start_queued_swap()?;
        self.hand_over()?;
        self.resolve_events();
        self.watch_liveness();
        self.watch_progress();
        self.checkpoint_when_due()?;
        Ok(self.stage != Stage::Over)
    }

    /// Whether the plant's messages up to its last `tick` are in, or the
    /// wait for them is over.
    fn drained(&mut self, since: Instant, tick: u64) -> bool {
        let got_last = self.tick() >= tick;
        if !got_last && since.elapsed() <= DRAIN_TIMEOUT {
            return false;
        }
        if !got_last {
            self.logbook.note(format!(
                "the plant's messages up to tick {tick} did not all arrive"
            ));
        }
        self.resolve_events();
        true
    }

    fn stop(&mut self) -> Result<Next> {
        self.stage = Stage::Over;
        self.command(LoopControl::Stop, 0)?;
        Ok(Next::Done)
    }

    /// Ends a flight that cannot go on, and says why.
    pub(super) fn give_up(&mut self, why: String) {
        self.logbook.fatal = true;
        self.logbook.note(why);
        self.stage = Stage::Over;
    }

    /// How the event loop ended. An error of the loop is the flight's: the
    /// graph is stopped and the error returned.
    fn interruption(&mut self, ending: Result<Ending>) -> Result<Interruption> {
        match ending {
            Ok(Ending::Terminated) => {
                // Flights in parallel: the signal reached only this one's wait.
                self.ctx.cancel.store(true, Ordering::Relaxed);
                self.logbook
                    .note("interrupted (Ctrl-C / SIGTERM): the flight was stopped".to_string());
                Ok(Interruption::Signal)
            }
            Ok(Ending::Done)
                if self.ctx.cancel.load(Ordering::Relaxed) && self.stage != Stage::Over =>
            {
                self.logbook
                    .note("stopped: another flight ended the run".to_string());
                Ok(Interruption::Cancelled)
            }
            Ok(Ending::Done) => Ok(Interruption::None),
            Err(e) => {
                remove_live(self.ctx);
                self.graph
                    .shutdown(Duration::from_millis(self.ctx.plan.graph.stop_grace_ms));
                Err(e)
            }
        }
    }

    fn finish(mut self, how: Interruption) -> Result<FlightOutcome> {
        self.land(how != Interruption::None)?;
        self.drop_queued_swap();
        self.resolve_events();
        let rows = std::mem::take(&mut self.recorder.rows);
        self.logbook
            .close(&self.ctx.plan.name, &rows, &self.swaps.names);
        let mut outcome = self.outcome(rows, how, self.logbook.fatal);
        outcome.services.recording = self.recorder.finish_recording(&self.logbook.events)?;
        let namespace = self.ctx.namespace.to_string();
        drop(self);
        Ok(FlightOutcome {
            leftovers: namespace::leftovers(&namespace),
            ..outcome
        })
    }

    /// Stops the graph and records the last of its messages.
    fn land(&mut self, interrupted: bool) -> Result<()> {
        // Before the namespace goes: a live viewer leaves it on seeing this.
        remove_live(self.ctx);
        // While the publishers live: their samples go with them.
        self.recorder.drain()?;
        if self.stage != Stage::Over {
            self.stage = Stage::Over;
            // Best effort: the children are stopped by signal anyway.
            let _ = self.command(LoopControl::Stop, 0);
        }
        let forced = self
            .graph
            .shutdown(Duration::from_millis(self.ctx.plan.graph.stop_grace_ms));
        if !forced.is_empty() && !interrupted {
            self.logbook
                .note(format!("had to stop {} by signal", forced.join(", ")));
        }
        self.recorder.emit(&self.swaps.names, true)
    }
}
