//! One IPC hop of the graph, measured: a message published on a topic, the
//! event that wakes the receiving process out of its WaitSet, the receive —
//! between two processes, with the same plumbing as the services.
//!
//! [`measure`] times round trips to an [`echo`] process (ping on
//! `quadmpc/tick`, pong on `quadmpc/setpoint`, each answered in a WaitSet
//! like a service's input) and returns the one-way hops: half of each round
//! trip. Both sides run in a namespace of their own, removed afterwards.

use crate::event_loop::{self, Next};
use crate::namespace;
use crate::topic::{Inbox, Outbox};
use anyhow::{Result, bail};
use shared_types::services::{LOOP_BUFFER, SETPOINT, TICK};
use shared_types::{Setpoint, Stamp, Tick};
use std::process::Child;
use std::time::{Duration, Instant};

/// Round trips run and discarded first (page faults, caches, the echo's
/// first wake-ups).
pub const WARM_UP_TRIPS: usize = 200;
/// Longest the echo may take to answer its first ping.
const START_TIMEOUT: Duration = Duration::from_secs(20);
/// Pings sent before the echo has subscribed are lost: repeated this often.
const RETRY: Duration = Duration::from_millis(50);

fn ping(k: u64, last: bool) -> Tick {
    Tick {
        stamp: Stamp::new(k, 0.0),
        last: u32::from(last),
        _reserved: 0,
    }
}

/// Times `round_trips` hops to an echo process that `spawn_echo` starts in
/// `namespace` (it must run [`echo`] there). Returns one-way hop times, µs.
/// The namespace must be unused; it is removed afterwards, also on error.
pub fn measure(
    namespace: &str,
    round_trips: usize,
    spawn_echo: impl FnOnce(&str) -> Result<Child>,
) -> Result<Vec<f64>> {
    namespace::remove(namespace)?;
    let result = time_trips(namespace, round_trips, spawn_echo);
    namespace::remove(namespace)?;
    result
}

/// Kills the echo process unless it was waited for.
struct Echo(Child);

impl Drop for Echo {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn time_trips(
    namespace: &str,
    round_trips: usize,
    spawn_echo: impl FnOnce(&str) -> Result<Child>,
) -> Result<Vec<f64>> {
    let node = namespace::node(namespace, "hop-timer")?;
    let pings = Outbox::<Tick>::open(&node, &TICK)?;
    let pongs = Inbox::<Setpoint>::open(&node, &SETPOINT, LOOP_BUFFER)?;
    let mut echo = Echo(spawn_echo(namespace)?);
    let total = WARM_UP_TRIPS + round_trips;
    let mut hop_us = Vec::with_capacity(round_trips);
    // Ping 0 is answered once the echo has subscribed; it is not timed.
    let (mut k, mut sent) = (0u64, Instant::now());
    let (started, mut last_ping) = (Instant::now(), Instant::now() - RETRY);
    event_loop::run(&[pongs.listener()], || {
        while let Some(p) = pongs.receive()? {
            if p.stamp.tick != k {
                continue;
            }
            if k as usize > WARM_UP_TRIPS {
                hop_us.push(sent.elapsed().as_secs_f64() * 1e6 / 2.0);
            }
            if k as usize == total {
                return Ok(Next::Done);
            }
            k += 1;
            sent = Instant::now();
            pings.send(ping(k, false))?;
        }
        if k == 0 {
            if let Some(status) = echo.0.try_wait()? {
                bail!("the echo process {status} before answering");
            }
            if started.elapsed() > START_TIMEOUT {
                bail!(
                    "the echo process did not answer within {} s",
                    START_TIMEOUT.as_secs()
                );
            }
            if last_ping.elapsed() >= RETRY {
                last_ping = Instant::now();
                pings.send(ping(0, false))?;
            }
            return Ok(Next::WaitUntil(Instant::now() + RETRY));
        }
        Ok(Next::Wait)
    })?;
    // The publisher lives until the echo has read the last ping (a sample
    // dies with its publisher).
    pings.send(ping(u64::MAX, true))?;
    let until = Instant::now() + START_TIMEOUT;
    loop {
        if let Some(status) = echo.0.try_wait()? {
            if !status.success() {
                bail!("the echo process {status}");
            }
            break;
        }
        if Instant::now() > until {
            bail!("the echo process did not stop after the last ping");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(hop_us)
}

/// The echo side: answers every ping on `quadmpc/tick` with a pong of the
/// same tick on `quadmpc/setpoint` until the last ping.
pub fn echo(namespace: &str) -> Result<()> {
    let node = namespace::node(namespace, "hop-echo")?;
    let pings = Inbox::<Tick>::open(&node, &TICK, LOOP_BUFFER)?;
    let pongs = Outbox::<Setpoint>::open(&node, &SETPOINT)?;
    event_loop::run(&[pings.listener()], || {
        while let Some(t) = pings.receive()? {
            if t.last == 1 {
                return Ok(Next::Done);
            }
            pongs.send(Setpoint {
                stamp: t.stamp,
                ..Default::default()
            })?;
        }
        Ok(Next::Wait)
    })?;
    Ok(())
}
