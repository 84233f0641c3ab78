//! Which controller answer counts for tick k. Every instance's commands are
//! checked on their own stream; only answers for the tick being collected
//! are kept. Tick k is complete when the active instance has answered (the
//! fallback: when the attitude command it flies on is there) and, during a
//! handover, the pending instance too. At conclusion the active answer
//! flies; a silent active instance is a missed tick: in lock-step the
//! fallback takes over at once, in real-time the last command is held until
//! the instance has been silent for the timeout.

use crate::authority::{Authority, FALLBACK_ID};
use crate::checks::{InputCheck, Rejection};
use shared_types::scenario::{FlightPlan, LoopMode};
use shared_types::services::ACTUATOR_COMMAND;
use shared_types::{ActuatorCommand, Handover};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// What flies over a tick's interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// The active instance's command.
    Apply([f64; 4]),
    /// The command held over the last interval (real-time: the active
    /// instance missed this tick but is not yet timed out).
    Hold,
    /// The fallback flies, as it did.
    Fallback,
    /// This instance fell silent: the fallback flies from now on.
    FellBack(u32),
}

#[derive(Debug)]
pub struct Arbiter {
    authority: Authority,
    /// First tick whose answer the pending instance is waited for.
    pending_from: u64,
    /// Answers for the tick being collected, one per controller instance
    /// (at most the topic's publishers, so the reserved room never grows:
    /// no allocation per tick).
    answers: Vec<ActuatorCommand>,
    checks: BTreeMap<u32, InputCheck>,
    /// Real-time: how long the active instance may be silent before the
    /// fallback takes over; lock-step: `None`, it takes over at once.
    patience: Option<Duration>,
    /// When the active instance last answered on time.
    last_on_time: Instant,
    missed: u64,
    flew_fallback: bool,
}

impl Arbiter {
    pub fn new(patience: Option<Duration>) -> Self {
        Self {
            authority: Authority::new(),
            pending_from: 0,
            answers: Vec::with_capacity(ACTUATOR_COMMAND.max_publishers),
            checks: BTreeMap::new(),
            patience,
            last_on_time: Instant::now(),
            missed: 0,
            flew_fallback: false,
        }
    }

    pub fn for_flight(plan: &FlightPlan) -> Self {
        let timeout = Duration::from_secs_f64(plan.graph.tick_timeout_ms / 1000.0);
        Self::new((plan.graph.mode == LoopMode::RealTime).then_some(timeout))
    }

    /// The flight starts: silence is measured from here.
    pub fn start(&mut self, now: Instant) {
        self.last_on_time = now;
    }

    /// The instance that flies.
    pub fn active(&self) -> u32 {
        self.authority.active()
    }

    /// Whether the fallback flew over the last interval concluded.
    pub fn flew_fallback(&self) -> bool {
        self.flew_fallback
    }

    /// Ticks the active instance (or the fallback's attitude command) missed.
    pub fn missed(&self) -> u64 {
        self.missed
    }

    /// A handover request from the launcher; `first_unpublished` is the
    /// first tick the clock has not published yet.
    pub fn handover(&mut self, h: &Handover, first_unpublished: u64) -> Result<(), Rejection> {
        let before = self.authority.pending();
        let result = self.authority.request(h);
        if self.authority.pending() != before {
            // The new instance subscribed before this request was sent,
            // so it answers every tick published from now on.
            self.pending_from = first_unpublished;
        }
        result
    }

    /// A controller's command, while the clock collects tick `collecting`.
    pub fn take(&mut self, c: ActuatorCommand, collecting: Option<u64>) -> Result<(), Rejection> {
        if c.controller_id == FALLBACK_ID {
            return Err(Rejection::ReservedControllerId { tick: c.stamp.tick });
        }
        self.checks
            .entry(c.controller_id)
            .or_insert_with(|| InputCheck::new(ACTUATOR_COMMAND.name))
            .check(&c)?;
        match collecting {
            Some(k) if c.stamp.tick == k => {
                match self
                    .answers
                    .iter_mut()
                    .find(|a| a.controller_id == c.controller_id)
                {
                    Some(a) => *a = c,
                    None => self.answers.push(c),
                }
            }
            Some(k) if c.stamp.tick > k => {
                return Err(Rejection::FromTheFuture {
                    topic: ACTUATOR_COMMAND.name,
                    tick: c.stamp.tick,
                    current: k,
                });
            }
            // Late (already counted as missed) or between ticks: not applied.
            _ => {}
        }
        Ok(())
    }

    /// Every answer tick k waits for has come; `fallback_ready`: the
    /// fallback's attitude command for tick k is there.
    pub fn complete(&self, k: u64, fallback_ready: bool) -> bool {
        let active = self.authority.active();
        let active_in = if active == FALLBACK_ID {
            fallback_ready
        } else {
            self.answer(active).is_some()
        };
        active_in
            && self
                .authority
                .pending()
                .is_none_or(|p| k < self.pending_from || self.answer(p.to).is_some())
    }

    /// Decides what flies over tick k's interval, at `now`, and forgets
    /// tick k's answers.
    pub fn conclude(&mut self, k: u64, now: Instant, fallback_ready: bool) -> Verdict {
        if let Some(p) = self.authority.pending().filter(|_| k >= self.pending_from) {
            let on_time = self.answer(p.to).is_some();
            self.authority.pending_answered(on_time);
        }
        let active = self.authority.active();
        let verdict = match (active, self.answer(active)) {
            (FALLBACK_ID, _) => {
                if !fallback_ready {
                    self.missed += 1;
                }
                Verdict::Fallback
            }
            (_, Some(a)) => {
                self.last_on_time = now;
                Verdict::Apply(a.u)
            }
            (id, None) => {
                self.missed += 1;
                let silent = now.duration_since(self.last_on_time);
                if self.patience.is_none_or(|p| silent >= p) {
                    self.authority.fall_back();
                    Verdict::FellBack(id)
                } else {
                    Verdict::Hold
                }
            }
        };
        self.flew_fallback = self.authority.active() == FALLBACK_ID;
        self.answers.clear();
        verdict
    }

    /// The answer of controller instance `id` for the tick being collected.
    fn answer(&self, id: u32) -> Option<ActuatorCommand> {
        self.answers.iter().find(|a| a.controller_id == id).copied()
    }
}

#[cfg(test)]
mod tests;
