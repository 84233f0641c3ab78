//! The one way every process of the graph waits: blocked in an iceoryx2
//! `WaitSet` on the listeners of its inputs, optionally until a deadline —
//! never polling. SIGINT/SIGTERM arrive as a termination request from the
//! wait (iceoryx2 handles them once a process waits in a WaitSet).

use crate::topic::Ipc;
use anyhow::{Context, Result};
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
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Ipc>()
        .context("cannot create a WaitSet")?;
    let _guards = listeners
        .iter()
        .map(|l| waitset.attach_notification(*l))
        .collect::<Result<Vec<_>, _>>()
        .context("cannot attach a listener to the WaitSet")?;
    let mut next = body()?;
    loop {
        let timeout = match next {
            Next::Done => return Ok(Ending::Done),
            Next::Wait => Duration::MAX,
            Next::WaitUntil(t) => t.saturating_duration_since(Instant::now()),
        };
        if !timeout.is_zero() {
            match waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout)
                .context("waiting in the WaitSet failed")?
            {
                WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => {
                    return Ok(Ending::Terminated);
                }
                WaitSetRunResult::StopRequest | WaitSetRunResult::AllEventsHandled => {}
            }
        }
        for listener in listeners {
            listener
                .try_wait(|_| {})
                .context("cannot consume notifications")?;
        }
        next = body()?;
    }
}

/// The earlier of two optional deadlines, as a [`Next`].
pub fn wait_until(deadline: Option<Instant>) -> Next {
    deadline.map_or(Next::Wait, Next::WaitUntil)
}
