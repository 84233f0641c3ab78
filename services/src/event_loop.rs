//! The one way every process of the graph waits: blocked in an iceoryx2
//! `WaitSet` on the listeners of its inputs, optionally until a deadline —
//! never polling. SIGINT/SIGTERM arrive as a termination request from the
//! wait (iceoryx2 handles them once a process waits in a WaitSet); any
//! other signal that interrupts it is only a wake-up.

use crate::topic::Ipc;
use anyhow::{Context, Result, bail};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::time::{Duration, Instant};

/// What the loop body wants next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Next {
    /// Block until a listener is notified.
    Wait,
    /// Block until a listener is notified or this instant has passed.
    WaitUntil(Instant),
    /// Leave the loop.
    Done,
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    Done,
    /// SIGINT or SIGTERM.
    Terminated,
}

/// Calls `body` once at the start and then after every wake-up (a
/// notification on one of `listeners`, or the deadline `body` asked for).
/// `body` must receive everything pending on its inboxes: the pending
/// notifications are consumed before it runs, so nothing that arrives later
/// is missed, and a wake-up with nothing new is harmless.
pub fn run(listeners: &[&Listener<Ipc>], mut body: impl FnMut() -> Result<Next>) -> Result<Ending> {
    run_watching(listeners, |_| body())
}

/// Longest a loop with a listener it does not watch waits: its inbox is
/// read at least this often, so a burst on it while nothing else wakes the
/// loop cannot overrun the inbox's buffer unread (a reading every 10 ms
/// keeps up with anything the loop's topics carry).
pub const UNWATCHED_READ_PERIOD: Duration = Duration::from_millis(10);

/// As [`run`], and `body` says which listeners wake the loop (`watched[i]`,
/// all at first). A listener not watched is not waited on and its
/// notifications are left pending (iceoryx2 sends nothing more to a
/// listener already notified), so its inbox is read when something else
/// wakes the loop, and at least every [`UNWATCHED_READ_PERIOD`]; when it is
/// watched again its pending notification wakes the loop at once.
pub fn run_watching(
    listeners: &[&Listener<Ipc>],
    mut body: impl FnMut(&mut [bool]) -> Result<Next>,
) -> Result<Ending> {
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Ipc>()
        .context("cannot create a WaitSet")?;
    fn attach<'w, 'l>(
        waitset: &'w WaitSet<Ipc>,
        listener: &'l Listener<Ipc>,
    ) -> Result<WaitSetGuard<'w, 'l, Ipc>> {
        waitset
            .attach_notification(listener)
            .context("cannot attach a listener to the WaitSet")
    }
    let mut guards = listeners
        .iter()
        .map(|l| attach(&waitset, l).map(Some))
        .collect::<Result<Vec<_>>>()?;
    let mut watched = vec![true; listeners.len()];
    // Only the listeners that fired have notifications to consume: each
    // look at one that has none is a system call for nothing.
    let mut fired = vec![false; listeners.len()];
    let mut next = body(&mut watched)?;
    loop {
        for ((guard, &watch), listener) in guards.iter_mut().zip(&watched).zip(listeners) {
            match (guard.is_some(), watch) {
                (false, true) => *guard = Some(attach(&waitset, listener)?),
                (true, false) => *guard = None,
                _ => {}
            }
        }
        let mut timeout = match next {
            Next::Done => return Ok(Ending::Done),
            Next::Wait => Duration::MAX,
            Next::WaitUntil(t) => t.saturating_duration_since(Instant::now()),
        };
        if watched.contains(&false) {
            timeout = timeout.min(UNWATCHED_READ_PERIOD);
        }
        if !timeout.is_zero() && guards.iter().all(Option::is_none) {
            // A WaitSet cannot wait on nothing: sleep to the deadline.
            if timeout == Duration::MAX {
                bail!("the loop would wait for ever: no listener is watched and no deadline set");
            }
            std::thread::sleep(timeout);
        } else if !timeout.is_zero() {
            let mark = |id: WaitSetAttachmentId<Ipc>| {
                for (f, g) in fired.iter_mut().zip(&guards) {
                    *f |= g.as_ref().is_some_and(|g| id.has_event_from(g));
                }
                CallbackProgression::Continue
            };
            match waitset
                .wait_and_process_once_with_timeout(mark, timeout)
                .context("waiting in the WaitSet failed")?
            {
                WaitSetRunResult::TerminationRequest => return Ok(Ending::Terminated),
                // Another signal (a debugger or tracer detaching, SIGCHLD…)
                // cut the wait short: a wake-up with nothing new.
                WaitSetRunResult::Interrupt
                | WaitSetRunResult::StopRequest
                | WaitSetRunResult::AllEventsHandled => {}
            }
        }
        for (listener, f) in listeners.iter().zip(&mut fired) {
            if std::mem::take(f) {
                listener
                    .try_wait(|_| {})
                    .context("cannot consume notifications")?;
            }
        }
        next = body(&mut watched)?;
    }
}

/// The earlier of two optional deadlines, as a [`Next`].
pub fn wait_until(deadline: Option<Instant>) -> Next {
    deadline.map_or(Next::Wait, Next::WaitUntil)
}
