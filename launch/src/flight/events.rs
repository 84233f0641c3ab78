//! The scenario's timed events (swap, kill, freeze). Lock-step: the plant
//! is asked to hold the clock before the event's tick, the event is applied
//! while it holds (a new MPC started and ready, a killed process reaped),
//! then the clock goes on — so events happen at the same tick on any
//! machine. Real-time: applied when the sim time has come.

use super::{Flight, READY_TIMEOUT};
use anyhow::Result;
use shared_types::scenario::Event;
use shared_types::{LoopControl, ServiceKind};
use std::time::Instant;

pub(super) struct Schedule {
    /// Scenario events still to come, latest first.
    due: Vec<Event>,
    /// Lock-step: where the plant's clock is held for the next event.
    hold: Hold,
    /// What must have happened before a held clock may go on.
    resume_after: Vec<Resume>,
}

/// Lock-step event timing: the plant's clock held for an event.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Hold {
    None,
    /// Asked the plant to hold before this tick.
    Requested(u64),
    /// The plant holds before `tick`; `applied` once the events are applied.
    Held {
        tick: u64,
        since: Instant,
        applied: bool,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Resume {
    /// The process reported Ready (or died: then it is a crash to handle).
    Ready(usize),
    /// The process has exited and was reaped.
    Reaped(usize),
}

impl Schedule {
    pub(super) fn new(events: &[Event]) -> Self {
        let mut due = events.to_vec();
        due.sort_by(|a, b| b.at.total_cmp(&a.at));
        Self {
            due,
            hold: Hold::None,
            resume_after: Vec::new(),
        }
    }

    /// Adds an event, in its place by time.
    pub(super) fn add(&mut self, event: Event) {
        let later = self.due.partition_point(|e| e.at > event.at);
        self.due.insert(later, event);
    }

    /// The plant's clock stands (lock-step).
    pub(super) fn held(&self) -> bool {
        matches!(self.hold, Hold::Held { .. })
    }

    /// The plant reports it holds before `tick`.
    pub(super) fn plant_holds(&mut self, tick: u64) {
        if matches!(self.hold, Hold::Requested(_)) {
            self.hold = Hold::Held {
                tick,
                since: Instant::now(),
                applied: false,
            };
        }
    }

    /// A held clock waits for process `i` to be ready.
    pub(super) fn resume_after_ready(&mut self, i: usize) {
        self.resume_after.push(Resume::Ready(i));
    }

    fn requested(&self) -> Option<u64> {
        match self.hold {
            Hold::Requested(k) => Some(k),
            _ => None,
        }
    }
}

impl Flight<'_> {
    /// Applies the events that are due: by sim time, or, in lock-step, at
    /// the tick the clock is held before.
    pub(super) fn apply_events(&mut self) -> Result<()> {
        if !self.lock_step() {
            let now = self.sim_time();
            while let Some(e) = self.schedule.due.pop_if(|e| e.at <= now) {
                self.apply(&e, now)?;
            }
            return Ok(());
        }
        match self.schedule.hold {
            // Set before the clock runs (see `go`); a live swap request is
            // earlier and moves the hold forward.
            Hold::None | Hold::Requested(_) => self.request_hold(),
            Hold::Held {
                tick,
                since,
                applied,
            } => {
                if !applied {
                    self.apply_held(tick)?;
                    self.schedule.hold = Hold::Held {
                        tick,
                        since,
                        applied: true,
                    };
                }
                self.resume_when_done(tick, since)
            }
        }
    }

    /// The events of the tick the clock stands before.
    fn apply_held(&mut self, tick: u64) -> Result<()> {
        let ts = self.ctx.plan.ts_s();
        while let Some(e) = self
            .schedule
            .due
            .pop_if(|e| ((e.at / ts).round() as u64) <= tick)
        {
            // The clock stands before `tick`: that is when it happens.
            self.apply(&e, tick as f64 * ts)?;
        }
        Ok(())
    }

    /// Lets a held clock go on once what its events started is ready and
    /// what they killed is reaped; gives the flight up if that never comes.
    fn resume_when_done(&mut self, tick: u64, since: Instant) -> Result<()> {
        let done = |r: &Resume| match *r {
            Resume::Ready(i) => self.graph.procs[i].ready || !self.graph.procs[i].alive(),
            Resume::Reaped(i) => !self.graph.procs[i].alive(),
        };
        if self.schedule.resume_after.iter().all(done) {
            self.schedule.resume_after.clear();
            self.schedule.hold = Hold::None;
            // The handover is registered before the clock moves on.
            self.hand_over()?;
            self.go()?;
        } else if since.elapsed() > READY_TIMEOUT {
            self.give_up(format!(
                "held at tick {tick} for {} s: the event's process never got ready",
                READY_TIMEOUT.as_secs()
            ));
        }
        Ok(())
    }

    /// Lock-step: asks the plant to hold before the next event's tick, if
    /// that is earlier than a hold already asked for.
    pub(super) fn request_hold(&mut self) -> Result<()> {
        if !self.lock_step() {
            return Ok(());
        }
        let ts = self.ctx.plan.ts_s();
        let next = self.schedule.due.last().map(|e| (e.at / ts).round() as u64);
        let asked = self.schedule.requested();
        if let Some(k) = next.filter(|k| asked.is_none_or(|h| *k < h)) {
            self.command(LoopControl::Hold, k)?;
            self.schedule.hold = Hold::Requested(k);
        }
        Ok(())
    }

    /// Lock-step: holds the clock until the new process `new` is ready, so
    /// the fallback flies the same ticks on any machine.
    pub(super) fn hold_until_ready(&mut self, new: usize) -> Result<()> {
        if !self.lock_step() {
            return Ok(());
        }
        self.schedule.resume_after_ready(new);
        if !self.schedule.held() {
            self.command(LoopControl::Hold, 0)?;
            self.schedule.hold = Hold::Requested(0);
        }
        Ok(())
    }

    /// Starts or resumes the clock, with the hold for the next event set first.
    pub(super) fn go(&mut self) -> Result<()> {
        self.request_hold()?;
        self.command(LoopControl::Go, 0)
    }

    /// Applies one event: a swap starts the new MPC (in shadow mode until
    /// the handover), a kill sends SIGKILL (the exit is handled as a crash).
    fn apply(&mut self, e: &Event, at_s: f64) -> Result<()> {
        if let Some(to) = e.swap {
            return self.apply_swap(to, at_s);
        }
        let signal = e
            .kill
            .as_deref()
            .map(|s| (s, true))
            .or(e.freeze.as_deref().map(|s| (s, false)))
            .and_then(|(s, kill)| Some((ServiceKind::from_name(s)?, kill)));
        if let Some((service, kill)) = signal {
            self.signal(service, kill, at_s);
        }
        Ok(())
    }

    /// SIGKILL (`kill`) or SIGSTOP to the living process of `service`.
    fn signal(&mut self, service: ServiceKind, kill: bool, at_s: f64) {
        let (kind, signal) = if kill {
            ("kill", "SIGKILL")
        } else {
            ("freeze", "SIGSTOP")
        };
        let mpc = (service == ServiceKind::AttitudeMpc).then_some(self.swaps.want);
        let Some(i) = self.graph.living(service, mpc) else {
            self.logbook.note(format!(
                "{kind} {} at {at_s:.2} s: no such process alive",
                service.name()
            ));
            return;
        };
        let tick = (at_s / self.ctx.plan.ts_s()).round() as u64;
        let p = &self.graph.procs[i];
        let detail = format!("{signal} to pid {} at tick {tick}", p.pid);
        let record = self.record(at_s, kind, p.describe(), detail);
        if kill {
            // Its exit is this event's, not a crash.
            self.graph.procs[i].kill_record = Some(record);
            self.graph.kill(i);
            self.schedule.resume_after.push(Resume::Reaped(i));
        } else {
            self.graph.freeze(i);
        }
    }
}
