//! The clock of the graph: when tick k is published, how long its answers
//! are waited for, and when the launcher holds it.
//!
//! - Lock-step: the next tick follows as soon as tick k is concluded; its
//!   answers are waited for at most `timeout` of wall time. The launcher may
//!   hold the clock before a tick while it applies a scenario event, so
//!   events land on the same tick on any machine. Tick k is not published
//!   before the launcher's recorder has drained tick k − [`RECORDER_WINDOW`]:
//!   a starved launcher slows the loop down instead of losing messages. That
//!   wait is the recording's cost and counts in the flight's wall time; no
//!   deadline runs during it (one starts when a tick is published).
//! - Real-time: tick k is due `k · ts` after the start; its answers are
//!   waited for until tick k+1 is due. The wall clock cannot be held, nor
//!   wait for the recorder (what it loses is counted).
//!
//! Time comes in as an argument (`now`), so the state machine is tested
//! without waiting.

use shared_types::scenario::{FlightPlan, LoopMode};
use shared_types::services::RECORDER_WINDOW;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Ports open, waiting for the launcher's Go.
    Idle,
    /// Tick k published; collecting its answers until `deadline`.
    Collect { k: u64, deadline: Instant },
    /// Real-time: tick k is due at `at`.
    Pace { k: u64, at: Instant },
    /// Lock-step: tick k is held back until the launcher's Go.
    Held { k: u64 },
    /// Lock-step: tick k waits until the recorder is within the window
    /// (then it may still be held, unless the vehicle `diverged`).
    Behind { k: u64, diverged: bool },
    /// The flight is over (last tick, divergence or Stop): wait for Stop.
    Finished,
}

/// What the clock asks of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Publish tick k, then call [`Clock::published`].
    Publish(u64),
    /// Tick k is held until the launcher's Go: report it.
    Held(u64),
    /// Tick k's answers are in, or its time is up: decide what flies over
    /// its interval, then call [`Clock::concluded`].
    Conclude(u64),
    /// Nothing to do before the next message (the launcher's, the
    /// recorder's progress), or before this instant.
    Wait(Option<Instant>),
}

#[derive(Debug, Clone)]
pub struct Clock {
    phase: Phase,
    ts: f64,
    ticks: u64,
    real_time: bool,
    timeout: Duration,
    /// Lock-step: hold the clock before this tick (the launcher applies an event).
    hold_at: Option<u64>,
    /// Lock-step: ticks the clock may run ahead of the recorder.
    window: Option<u64>,
    /// Newest tick the recorder has drained completely (0 until it says).
    recorded: u64,
    /// Wall time spent held is not part of the loop's throughput.
    held_since: Option<Instant>,
    held_for: Duration,
    started: Option<Instant>,
}

impl Clock {
    /// A clock of `ticks` ticks of `ts` seconds.
    pub fn new(ts: f64, ticks: u64, real_time: bool, timeout: Duration) -> Self {
        Self {
            phase: Phase::Idle,
            ts,
            ticks,
            real_time,
            timeout,
            hold_at: None,
            window: (!real_time).then_some(RECORDER_WINDOW),
            recorded: 0,
            held_since: None,
            held_for: Duration::ZERO,
            started: None,
        }
    }

    pub fn for_flight(plan: &FlightPlan) -> Self {
        Self::new(
            plan.ts_s(),
            plan.ticks(),
            plan.graph.mode == LoopMode::RealTime,
            Duration::from_secs_f64(plan.graph.tick_timeout_ms / 1000.0),
        )
    }

    /// Simulated time of tick k, s.
    pub fn time(&self, k: u64) -> f64 {
        k as f64 * self.ts
    }

    pub fn is_idle(&self) -> bool {
        matches!(self.phase, Phase::Idle)
    }

    /// The tick whose answers are being collected.
    pub fn collecting(&self) -> Option<u64> {
        match self.phase {
            Phase::Collect { k, .. } => Some(k),
            _ => None,
        }
    }

    /// The tick the flight is at, between Go and its end.
    pub fn in_flight(&self) -> Option<u64> {
        match self.phase {
            Phase::Collect { k, .. }
            | Phase::Pace { k, .. }
            | Phase::Held { k }
            | Phase::Behind { k, .. } => Some(k),
            Phase::Idle | Phase::Finished => None,
        }
    }

    /// The first tick not yet published: a controller instance that has
    /// subscribed by now answers it and every later one.
    pub fn first_unpublished(&self) -> u64 {
        match self.phase {
            Phase::Collect { k, .. } => k + 1,
            Phase::Pace { k, .. } | Phase::Held { k } | Phase::Behind { k, .. } => k,
            Phase::Idle | Phase::Finished => 0,
        }
    }

    /// Whether the next tick waits for the recorder: only then need its
    /// progress wake the loop.
    pub fn is_behind_recorder(&self) -> bool {
        matches!(self.phase, Phase::Behind { .. })
    }

    /// The recorder has drained every tick up to `tick`.
    pub fn recorded(&mut self, tick: u64) {
        self.recorded = self.recorded.max(tick);
    }

    /// The launcher's Go: starts the flight, or releases a held tick. Any
    /// other time it means nothing.
    pub fn go(&mut self, now: Instant) -> Option<Action> {
        match self.phase {
            Phase::Idle => {
                self.started = Some(now);
                Some(self.next_tick(0, false, now))
            }
            Phase::Held { k } => {
                // Only the hold just served: a later one may have come with this Go.
                self.hold_at = self.hold_at.filter(|h| *h > k);
                if let Some(since) = self.held_since.take() {
                    self.held_for += now.duration_since(since);
                }
                Some(self.unless_behind(k, false))
            }
            _ => None,
        }
    }

    /// The launcher's Hold: stop before tick k until its next Go.
    pub fn hold_before(&mut self, k: u64) {
        if !self.real_time {
            self.hold_at = Some(k);
        }
    }

    /// What is to be done at `now`; `complete(k)` says whether every answer
    /// tick k waits for has come.
    pub fn poll(&mut self, now: Instant, complete: impl FnOnce(u64) -> bool) -> Action {
        match self.phase {
            Phase::Idle | Phase::Finished | Phase::Held { .. } => Action::Wait(None),
            Phase::Behind { k, diverged } => {
                if self.recorder_allows(k) {
                    // A hold may have come for this tick meanwhile.
                    self.next_tick(k, diverged, now)
                } else {
                    Action::Wait(None)
                }
            }
            Phase::Collect { k, deadline } => {
                if !complete(k) && now < deadline {
                    Action::Wait(Some(deadline))
                } else {
                    Action::Conclude(k)
                }
            }
            Phase::Pace { k, at } => {
                if now < at {
                    Action::Wait(Some(at))
                } else {
                    Action::Publish(k)
                }
            }
        }
    }

    /// Tick k has been flown; `diverged` when the vehicle left the envelope
    /// (the next tick is then the last, published as soon as the recorder
    /// allows). `None` when the next tick is not due yet.
    pub fn concluded(&mut self, k: u64, diverged: bool, now: Instant) -> Option<Action> {
        if self.real_time && !diverged {
            self.phase = Phase::Pace {
                k: k + 1,
                at: self.due(k + 1, now),
            };
            return None;
        }
        Some(self.next_tick(k + 1, diverged, now))
    }

    /// Whether tick k ends the flight.
    pub fn is_last(&self, k: u64, diverged: bool) -> bool {
        k >= self.ticks || diverged
    }

    /// Tick k (not the last) has been published: its answers are collected
    /// from now on.
    pub fn published(&mut self, k: u64, now: Instant) {
        let deadline = if self.real_time {
            self.due(k + 1, now)
        } else {
            now + self.timeout
        };
        self.phase = Phase::Collect { k, deadline };
    }

    /// Ends the flight; returns its wall time without the time held, ns.
    pub fn finish(&mut self, now: Instant) -> u64 {
        self.phase = Phase::Finished;
        self.started.map_or(0, |s| {
            now.saturating_duration_since(s)
                .saturating_sub(self.held_for)
                .as_nanos() as u64
        })
    }

    /// Publish tick k, unless the launcher asked to hold the clock before it.
    fn next_tick(&mut self, k: u64, diverged: bool, now: Instant) -> Action {
        if self.hold_at.is_some_and(|h| h <= k) && !diverged && k < self.ticks {
            self.phase = Phase::Held { k };
            self.held_since = Some(now);
            return Action::Held(k);
        }
        self.unless_behind(k, diverged)
    }

    /// Publish tick k, unless the recorder is too far behind: then wait for
    /// its progress. Even the last tick waits, so its messages fit too.
    fn unless_behind(&mut self, k: u64, diverged: bool) -> Action {
        if self.recorder_allows(k) {
            return Action::Publish(k);
        }
        self.phase = Phase::Behind { k, diverged };
        Action::Wait(None)
    }

    fn recorder_allows(&self, k: u64) -> bool {
        self.window.is_none_or(|w| k <= self.recorded + w)
    }

    /// Wall-clock time tick k is due in real-time mode.
    fn due(&self, k: u64, now: Instant) -> Instant {
        self.started.unwrap_or(now) + Duration::from_secs_f64(self.time(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TS: f64 = 0.01;
    const TIMEOUT: Duration = Duration::from_millis(500);

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    /// A clock of `ticks` ticks, started at `t0` and with tick 0 published.
    fn started(real_time: bool, ticks: u64, t0: Instant) -> Clock {
        let mut c = Clock::new(TS, ticks, real_time, TIMEOUT);
        assert_eq!(c.go(t0), Some(Action::Publish(0)));
        c.published(0, t0);
        c
    }

    #[test]
    fn lock_step_concludes_as_soon_as_the_answers_are_in_or_the_timeout_passed() {
        let t0 = Instant::now();
        let mut c = started(false, 10, t0);
        assert_eq!(c.collecting(), Some(0));
        assert_eq!(
            c.poll(t0 + ms(1), |_| false),
            Action::Wait(Some(t0 + TIMEOUT))
        );
        assert_eq!(c.poll(t0 + ms(1), |k| k == 0), Action::Conclude(0));
        assert_eq!(c.concluded(0, false, t0 + ms(1)), Some(Action::Publish(1)));
        c.published(1, t0 + ms(2));
        assert_eq!(c.first_unpublished(), 2);
        assert_eq!(
            c.poll(t0 + ms(2) + TIMEOUT, |_| false),
            Action::Conclude(1),
            "the timeout concludes the tick without its answers"
        );
    }

    #[test]
    fn lock_step_holds_the_tick_asked_for_until_go_and_keeps_a_later_hold() {
        let t0 = Instant::now();
        let mut c = started(false, 10, t0);
        c.hold_before(1);
        assert_eq!(c.concluded(0, false, t0 + ms(1)), Some(Action::Held(1)));
        assert_eq!(c.in_flight(), Some(1));
        assert_eq!(c.first_unpublished(), 1);
        assert_eq!(c.poll(t0 + ms(900), |_| true), Action::Wait(None));
        c.hold_before(3);
        assert_eq!(c.go(t0 + ms(101)), Some(Action::Publish(1)));
        c.published(1, t0 + ms(101));
        assert_eq!(
            c.concluded(1, false, t0 + ms(102)),
            Some(Action::Publish(2))
        );
        c.published(2, t0 + ms(102));
        assert_eq!(c.concluded(2, false, t0 + ms(103)), Some(Action::Held(3)));
        assert_eq!(
            c.finish(t0 + ms(203)),
            (ms(103).as_nanos()) as u64,
            "the 100 ms held before tick 1 are left out; a hold not yet served is not"
        );
    }

    #[test]
    fn a_diverged_flight_is_not_held_and_its_next_tick_is_the_last() {
        let t0 = Instant::now();
        let mut c = started(false, 10, t0);
        c.hold_before(1);
        assert_eq!(c.concluded(0, true, t0), Some(Action::Publish(1)));
        assert!(c.is_last(1, true));
        assert!(!c.is_last(1, false));
        assert!(c.is_last(10, false));
    }

    #[test]
    fn real_time_paces_ticks_by_the_wall_clock_and_cannot_be_held() {
        let t0 = Instant::now();
        let mut c = started(true, 10, t0);
        c.hold_before(1);
        assert_eq!(
            c.poll(t0 + ms(3), |_| false),
            Action::Wait(Some(t0 + ms(10))),
            "tick 0's answers are waited for until tick 1 is due"
        );
        assert_eq!(c.poll(t0 + ms(10), |_| false), Action::Conclude(0));
        assert_eq!(c.concluded(0, false, t0 + ms(4)), None);
        assert_eq!(c.in_flight(), Some(1));
        assert_eq!(c.collecting(), None);
        assert_eq!(
            c.poll(t0 + ms(5), |_| true),
            Action::Wait(Some(t0 + ms(10)))
        );
        assert_eq!(c.poll(t0 + ms(10), |_| true), Action::Publish(1));
        c.published(1, t0 + ms(11));
        assert_eq!(
            c.poll(t0 + ms(12), |_| false),
            Action::Wait(Some(t0 + ms(20)))
        );
        assert_eq!(c.concluded(1, true, t0 + ms(12)), Some(Action::Publish(2)));
    }

    /// Concludes tick k and publishes the next one, as the plant does.
    fn step(c: &mut Clock, k: u64, now: Instant) {
        assert_eq!(c.concluded(k, false, now), Some(Action::Publish(k + 1)));
        c.published(k + 1, now);
    }

    #[test]
    fn lock_step_waits_for_the_recorder_beyond_its_window_without_a_deadline() {
        let t0 = Instant::now();
        let w = RECORDER_WINDOW;
        let mut c = started(false, 3 * w, t0);
        for k in 0..w {
            step(&mut c, k, t0);
        }
        assert_eq!(
            c.collecting(),
            Some(w),
            "no progress yet: the first window runs free"
        );
        assert_eq!(c.concluded(w, false, t0), Some(Action::Wait(None)));
        assert!(c.is_behind_recorder());
        assert_eq!((c.in_flight(), c.first_unpublished()), (Some(w + 1), w + 1));
        assert_eq!(
            c.poll(t0 + 10 * TIMEOUT, |_| true),
            Action::Wait(None),
            "held for the recorder, no tick times out"
        );
        c.recorded(1);
        assert_eq!(c.poll(t0 + 10 * TIMEOUT, |_| true), Action::Publish(w + 1));
        c.published(w + 1, t0 + 10 * TIMEOUT);
        assert!(!c.is_behind_recorder());
        assert_eq!(
            c.poll(t0 + 10 * TIMEOUT, |_| false),
            Action::Wait(Some(t0 + 11 * TIMEOUT)),
            "the deadline starts when the tick is published"
        );
        assert_eq!(c.concluded(w + 1, false, t0), Some(Action::Wait(None)));
        c.recorded(0);
        assert_eq!(
            c.poll(t0, |_| true),
            Action::Wait(None),
            "older progress does not move the recorder back"
        );
    }

    #[test]
    fn a_released_hold_still_waits_for_the_recorder_and_a_hold_comes_while_waiting() {
        let t0 = Instant::now();
        let w = RECORDER_WINDOW;
        let mut c = started(false, 3 * w, t0);
        for k in 0..w {
            step(&mut c, k, t0);
        }
        c.hold_before(w + 1);
        assert_eq!(c.concluded(w, false, t0), Some(Action::Held(w + 1)));
        assert_eq!(c.go(t0), Some(Action::Wait(None)));
        c.recorded(1);
        assert_eq!(c.poll(t0, |_| true), Action::Publish(w + 1));
        c.published(w + 1, t0);
        assert_eq!(c.concluded(w + 1, false, t0), Some(Action::Wait(None)));
        c.hold_before(w + 2);
        c.recorded(2);
        assert_eq!(
            c.poll(t0, |_| true),
            Action::Held(w + 2),
            "a hold that came while the clock waited for the recorder is served"
        );
        assert_eq!(c.go(t0), Some(Action::Publish(w + 2)));
    }

    #[test]
    fn real_time_never_waits_for_the_recorder() {
        let t0 = Instant::now();
        let w = RECORDER_WINDOW;
        let mut c = started(true, 3 * w, t0);
        for k in 0..=w {
            assert_eq!(c.concluded(k, false, t0), None);
            let due = t0 + Duration::from_secs_f64(TS * (k + 1) as f64);
            assert_eq!(c.poll(due, |_| true), Action::Publish(k + 1));
            c.published(k + 1, due);
        }
        assert_eq!(c.collecting(), Some(w + 1));
        assert!(!c.is_behind_recorder());
    }

    #[test]
    fn go_means_nothing_while_collecting_and_the_phase_names_the_ticks() {
        let t0 = Instant::now();
        let mut c = Clock::new(TS, 10, false, TIMEOUT);
        assert!(c.is_idle());
        assert_eq!((c.in_flight(), c.first_unpublished()), (None, 0));
        c.hold_before(0);
        assert_eq!(c.go(t0), Some(Action::Held(0)), "a hold may come before Go");
        assert_eq!(c.go(t0), Some(Action::Publish(0)));
        c.published(0, t0);
        assert_eq!(c.go(t0), None);
        assert_eq!(c.in_flight(), Some(0));
        c.finish(t0);
        assert_eq!(c.poll(t0, |_| true), Action::Wait(None));
        assert_eq!(c.in_flight(), None);
    }
}
