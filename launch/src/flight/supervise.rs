//! Supervision of the processes: what they report of themselves (Ready,
//! samples rejected or lost, the plant's end or hold), and their exits — a
//! crash record, a replacement for a loop service (up to [`MAX_RESTARTS`]),
//! the end of the flight without the plant. What a hung service gets is in
//! `watch`; both are described in docs/reliability.md, "A service
//! that dies or hangs".

use super::Flight;
use super::life::Stage;
use crate::graph::{Memory, describe_exit};
use anyhow::{Result, bail};
use quadmpc_services::namespace;
use quadmpc_services::topic::Inbox;
use shared_types::{ServiceKind, ServiceState, ServiceStatus};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::time::Instant;

/// Replacements per service and flight before the flight is given up.
const MAX_RESTARTS: u32 = 3;

#[derive(Debug, Default)]
pub(super) struct Supervision {
    /// Replacements so far, by service.
    restarts: BTreeMap<ServiceKind, u32>,
}

impl Flight<'_> {
    pub(super) fn read_statuses(&mut self, status: &Inbox<ServiceStatus>) -> Result<()> {
        while let Some((s, sent)) = status.receive_sent()? {
            self.recorder.record_untimed(&s, sent)?;
            if let Some(state) = ServiceState::from_u32(s.state) {
                self.on_status(&s, state);
            }
        }
        Ok(())
    }

    fn on_status(&mut self, s: &ServiceStatus, state: ServiceState) {
        let proc = self.graph.by_pid(s.pid);
        let tick = self.tick();
        let plant = s.service == ServiceKind::Plant as u32;
        match state {
            ServiceState::Ready => {
                if let Some(i) = proc {
                    self.graph.procs[i].ready = true;
                    self.graph.procs[i].ready_at = Some((Instant::now(), tick));
                }
            }
            ServiceState::Rejected => raise(&mut self.tally.rejected, s.pid, s.detail),
            ServiceState::Overflowed => raise(&mut self.tally.lost, s.pid, s.detail),
            ServiceState::Done | ServiceState::Diverged if plant => {
                self.plant_finished(s, state == ServiceState::Diverged, proc);
            }
            ServiceState::Held if plant => self.schedule.plant_holds(s.tick),
            ServiceState::Done
            | ServiceState::Diverged
            | ServiceState::Failed
            | ServiceState::Held => {}
        }
    }

    /// The plant is done (or its vehicle diverged) at `s.tick`: its wall
    /// time, the processes' memory, and the wait for its last messages.
    fn plant_finished(&mut self, s: &ServiceStatus, diverged: bool, proc: Option<usize>) {
        self.tally.plant_wall_ns = s.detail;
        // While every process still waits for Stop.
        self.tally.memory = self
            .graph
            .procs
            .iter()
            .filter(|p| p.alive())
            .filter_map(|p| Some((p.label(), Memory::of(p.pid)?)))
            .collect();
        if diverged {
            self.logbook.diverged = true;
            let why = proc
                .and_then(|i| self.diagnosis_line(i))
                .unwrap_or_else(|| {
                    format!(
                        "plant: tick {}: the vehicle left the flight envelope",
                        s.tick
                    )
                });
            self.logbook.note(why);
        }
        if matches!(self.stage, Stage::Flying) {
            self.stage = Stage::Draining {
                since: Instant::now(),
                tick: s.tick,
            };
        }
    }

    /// The plant's own words on a divergence, from its log.
    fn diagnosis_line(&self, i: usize) -> Option<String> {
        let tail = self.graph.log_tail(i, 20);
        tail.lines()
            .rev()
            .find_map(|l| l.strip_prefix("quadmpc-diagnosis: "))
            .map(str::to_string)
    }

    /// Reacts to children that exited: expected, recoverable, or the end.
    pub(super) fn supervise(&mut self) -> Result<()> {
        for i in self.graph.reap() {
            if self.graph.procs[i].retiring {
                continue;
            }
            let record = self.exit_record(i)?;
            if self.stage == Stage::Flying && self.recover(i, record)?.is_break() {
                return Ok(());
            }
        }
        Ok(())
    }

    /// The record of process `i`'s exit: the kill's that caused it, or a
    /// new crash record. Before the flight started, an exit is an error.
    fn exit_record(&mut self, i: usize) -> Result<usize> {
        let p = &self.graph.procs[i];
        let (label, pid) = (p.describe(), p.pid);
        let how = describe_exit(p.exit.as_ref().expect("reaped"));
        let tick = self.tick();
        if matches!(self.stage, Stage::Starting { .. }) {
            bail!(
                "{label} (pid {pid}) {how} before the flight started; its log ends:\n{}",
                self.graph.log_tail(i, 8)
            );
        }
        if let Some(record) = p.kill_record {
            return Ok(record);
        }
        let detail = match self.graph.log_tail(i, 1) {
            last if last.is_empty() => format!("pid {pid} {how} at tick {tick}"),
            last => format!("pid {pid} {how} at tick {tick}; its log ends: {last}"),
        };
        Ok(self.record(self.sim_time(), "crash", label, detail))
    }

    /// In the air, an exit is recovered from by a replacement; without the
    /// plant, or after too many replacements, the flight breaks off.
    fn recover(&mut self, i: usize, record: usize) -> Result<ControlFlow<()>> {
        let p = &self.graph.procs[i];
        let (kind, pid, controller) = (p.kind, p.pid, p.controller);
        let tick = self.tick();
        if kind == ServiceKind::Plant {
            let how = describe_exit(p.exit.as_ref().expect("reaped"));
            self.give_up(format!(
                "the plant (pid {pid}) {how} at tick {tick}: the flight cannot go on without it"
            ));
            return Ok(ControlFlow::Break(()));
        }
        if kind == ServiceKind::AttitudeMpc
            && controller.is_none_or(|(_, id)| id != self.swaps.want)
        {
            // An instance on its way out: the wanted one flies on.
            self.logbook.events[record].recovered = true;
            return Ok(ControlFlow::Continue(()));
        }
        let n = self.supervision.restarts.entry(kind).or_default();
        *n += 1;
        let n = *n;
        if n > MAX_RESTARTS {
            self.give_up(format!(
                "{} failed {n} times; given up at tick {tick}",
                kind.name()
            ));
            return Ok(ControlFlow::Break(()));
        }
        self.clean_up_dead_nodes(record);
        self.restart(i, record)?;
        Ok(ControlFlow::Continue(()))
    }

    /// The dead process's node: its ports still hold places on the
    /// services (publishers, subscribers) the replacement needs.
    fn clean_up_dead_nodes(&mut self, record: usize) {
        match namespace::cleanup_dead_nodes(self.ctx.namespace) {
            Ok(0) => {}
            Ok(n) => self
                .logbook
                .detail(record, format!("{n} dead iceoryx2 node(s) cleaned up")),
            Err(e) => self
                .logbook
                .detail(record, format!("dead-node cleanup failed: {e:#}")),
        }
    }

    /// Starts a replacement of process `i`, which flies once it is ready
    /// (for an MPC: as the wanted instance).
    fn restart(&mut self, i: usize, record: usize) -> Result<()> {
        let (kind, controller) = (self.graph.procs[i].kind, self.graph.procs[i].controller);
        let new = self.graph.spawn(kind, controller.map(|c| c.0))?;
        if let Some(controller) = self.graph.procs[new].controller {
            self.swaps.adopt(controller);
        }
        self.logbook.events[record].to = self.graph.procs[new].describe();
        self.hold_until_ready(new)?;
        self.logbook.await_recovery(record, self.swaps.want, new);
        Ok(())
    }
}

/// A running count as its process reports it: the newest is the largest.
fn raise(counts: &mut BTreeMap<u32, u64>, pid: u32, count: u64) {
    let n = counts.entry(pid).or_default();
    *n = (*n).max(count);
}
