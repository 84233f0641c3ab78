//! Watching a flight in the air: a loop service that has gone silent, a
//! graph that no longer ticks, the progress bar, and the load on the CPU
//! the services are pinned to (docs/reliability.md, "Where the services
//! run" and "A service that dies or hangs").

use super::Flight;
use crate::placement::PinWatch;
use anyhow::Result;
use quadmpc_services::authority::FALLBACK_ID;
use shared_types::ServiceKind;
use shared_types::graph;
use std::time::{Duration, Instant};

pub(super) struct Watch {
    /// Newest tick seen and when it changed (stall watchdog, progress).
    progress: (u64, Instant),
    shown: Instant,
    /// While the services are pinned: the load on their CPU.
    pin: Option<PinWatch>,
    /// Where the services ran, in words (metrics.json).
    pub(super) placement: String,
}

impl Watch {
    pub(super) fn new(cpu: Option<usize>) -> Self {
        Self {
            progress: (0, Instant::now()),
            shown: Instant::now(),
            pin: None,
            placement: cpu.map_or("not pinned".into(), |c| format!("CPU {c}")),
        }
    }

    /// Watches the load on `cpu`, if the services `pids` are pinned to one.
    pub(super) fn pin(&mut self, cpu: Option<usize>, pids: impl Iterator<Item = u32>) {
        self.pin = cpu.and_then(|c| PinWatch::new(c, pids));
    }

    /// The clock runs: the stall watchdog starts from here.
    pub(super) fn flying(&mut self) {
        self.progress = (0, Instant::now());
    }
}

/// Ticks a silent service must have been offered before it is declared dead.
const SILENT_TICKS: u64 = 3;

/// A loop service that has not answered for too long.
struct Silent {
    process: usize,
    /// Its last answer: tick, and when it came.
    answer: Option<(u64, Instant)>,
    /// How long it had been silent when the topics were last read.
    silent_for: Duration,
}

impl Flight<'_> {
    /// A loop service that has not answered for `graph.dead_after_s` of
    /// wall time while the plant's fallback flies is declared dead: killed,
    /// and then restarted as a crash is. Without this a hung process makes
    /// every lock-step tick wait its full timeout, for ever.
    pub(super) fn watch_liveness(&mut self) {
        let fallback_flies = self.active() == Some(FALLBACK_ID) && self.tick() > 0;
        if !fallback_flies || self.schedule.held() {
            return;
        }
        if let Some(silent) = self.silent_service() {
            self.declare_unresponsive(silent);
        }
    }

    /// The first loop service of the chain silent for too long: for
    /// `graph.dead_after_s` of wall time up to the last read of the topics,
    /// and over at least [`SILENT_TICKS`] ticks it could have answered. On
    /// a starved machine wall time alone would blame a replacement that has
    /// not yet been offered a tick, or the launcher's own delay. Upstream
    /// services go first: a silent estimator silences the controllers too.
    fn silent_service(&self) -> Option<Silent> {
        let dead_after = Duration::from_secs_f64(self.ctx.plan.graph.dead_after_s);
        let a = &self.recorder.answers;
        let read_at = a.read_at.unwrap_or_else(Instant::now);
        let want = self.swaps.want;
        for node in graph::chain() {
            let kind = node.service;
            let (mpc, answer) = match kind {
                ServiceKind::Trajectory => (None, a.setpoint),
                ServiceKind::Estimator => (None, a.estimate),
                ServiceKind::PositionPid => (None, a.attitude_command),
                ServiceKind::AttitudeMpc => (Some(want), a.actuator.get(&want).copied()),
                ServiceKind::Plant => continue,
            };
            let Some(i) = self.graph.living(kind, mpc) else {
                continue;
            };
            let p = &self.graph.procs[i];
            let Some(ready) = p.ready_at.filter(|_| p.kill_record.is_none()) else {
                continue;
            };
            let (last, since_tick) =
                answer.map_or(ready, |(tick, at)| (at.max(ready.0), tick.max(ready.1)));
            let offered = self.tick().saturating_sub(since_tick);
            let silent_for = read_at.saturating_duration_since(last);
            if silent_for >= dead_after && offered >= SILENT_TICKS {
                return Some(Silent {
                    process: i,
                    answer,
                    silent_for,
                });
            }
        }
        None
    }

    /// Records the silent process as unresponsive and kills it; its exit
    /// is then handled as a crash.
    fn declare_unresponsive(&mut self, silent: Silent) {
        let Silent {
            process: i,
            answer,
            silent_for,
        } = silent;
        let p = &self.graph.procs[i];
        let detail = format!(
            "no answer for {:.1} s of wall time while the fallback flew (last answered tick {}); SIGKILL to pid {} at tick {}",
            silent_for.as_secs_f64(),
            answer.map_or("none".to_string(), |(t, _)| t.to_string()),
            p.pid,
            self.tick()
        );
        let record = self.record(self.sim_time(), "unresponsive", p.describe(), detail);
        self.graph.procs[i].kill_record = Some(record);
        self.graph.kill(i);
    }

    /// Progress display and the stall watchdog: with no new tick for a
    /// long time the graph is stuck, which must end the flight, not hang it.
    pub(super) fn watch_progress(&mut self) {
        let tick = self.tick();
        let held = self.schedule.held();
        if tick != self.watch.progress.0 || held {
            self.watch.progress = (tick, Instant::now());
        }
        let timeout_s = self.ctx.plan.graph.tick_timeout_ms / 1000.0;
        let limit = Duration::from_secs_f64((20.0 * timeout_s).max(10.0));
        if self.watch.progress.1.elapsed() > limit && !held {
            let waiting: Vec<String> = self
                .graph
                .procs
                .iter()
                .filter(|p| p.alive())
                .map(|p| p.label())
                .collect();
            self.give_up(format!(
                "no new tick for {:.0} s: the graph is stuck at tick {tick} (alive: {})",
                limit.as_secs_f64(),
                waiting.join(", ")
            ));
        }
        self.show_progress(tick);
    }

    fn show_progress(&mut self, tick: u64) {
        if self.watch.shown.elapsed() <= Duration::from_millis(100) {
            return;
        }
        self.watch.shown = Instant::now();
        let flying = self
            .active()
            .map_or("-".to_string(), |id| match self.swaps.names.get(&id) {
                Some(c) => format!("{c} #{id}"),
                None => "fallback-pd".to_string(),
            });
        self.ctx.progress.set_position(tick);
        self.ctx
            .progress
            .set_message(format!("t = {:.1} s, {flying}", self.sim_time()));
    }

    /// A pinned flight whose CPU other work fills moves off it: pinned, it
    /// would get only what is left of that CPU, however idle the others are.
    pub(super) fn watch_cpu(&mut self) -> Result<()> {
        let Some(watch) = &mut self.watch.pin else {
            return Ok(());
        };
        let pids = self.graph.procs.iter().filter(|p| p.alive()).map(|p| p.pid);
        if let Some(share) = watch.saturated(pids) {
            let cpu = self.graph.cpu().map_or(String::new(), |c| c.to_string());
            self.graph.unpin()?;
            self.watch.pin = None;
            self.watch.placement = format!(
                "CPU {cpu}, moved off at tick {} (other work took {:.0} % of it)",
                self.tick(),
                100.0 * share
            );
            eprintln!("flight {}: {}", self.ctx.plan.name, self.watch.placement);
        }
        Ok(())
    }
}
