//! One IPC hop of the graph, measured: a message published on a topic, the
//! event that wakes the receiving process out of its WaitSet, the receive —
//! between two processes, with the same plumbing as the services.
//!
//! `cargo run --release -p quadmpc-services --example ipc_hop [ROUND_TRIPS]`
//! starts an echo process, times round trips (ping on `quadmpc/tick`, pong
//! on `quadmpc/setpoint`) and prints the one-way hop (half a round trip) in µs.

use anyhow::{Context, Result};
use quadmpc_services::event_loop::{self, Next};
use quadmpc_services::namespace;
use quadmpc_services::topic::{Inbox, Outbox};
use shared_types::services::{LOOP_BUFFER, SETPOINT, TICK};
use shared_types::{Setpoint, Stamp, Tick};
use std::time::Instant;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--echo") {
        return echo(&args[2]);
    }
    let trips: usize = args
        .get(1)
        .map_or(Ok(20_000), |n| n.parse())
        .context("ROUND_TRIPS must be a number")?;
    let ns = format!("hop{}", std::process::id());
    let node = namespace::node(&ns, "timer")?;
    let ping = Outbox::<Tick>::open(&node, &TICK)?;
    let pong = Inbox::<Setpoint>::open(&node, &SETPOINT, LOOP_BUFFER)?;
    let mut child = std::process::Command::new(std::env::current_exe()?)
        .args(["--echo", &ns])
        .spawn()?;
    // The echo answers tick 0 once its ports are open.
    let mut trip_us = Vec::with_capacity(trips);
    let (mut k, mut sent) = (0u64, Instant::now());
    let mut last_ping = Instant::now();
    event_loop::run(&[pong.listener()], || {
        while let Some(p) = pong.receive()? {
            if p.stamp.tick == k {
                if k > 0 {
                    trip_us.push(sent.elapsed().as_secs_f64() * 1e6);
                }
                k += 1;
                if trip_us.len() == trips {
                    return Ok(Next::Done);
                }
                sent = Instant::now();
                ping.send(Tick {
                    stamp: Stamp::new(k, 0.0),
                    last: 0,
                    _reserved: 0,
                })?;
            }
        }
        if k == 0 && last_ping.elapsed().as_millis() > 50 {
            // Until the echo has subscribed, pings are lost: repeat.
            last_ping = Instant::now();
            ping.send(Tick {
                stamp: Stamp::new(0, 0.0),
                last: 0,
                _reserved: 0,
            })?;
        }
        Ok(Next::WaitUntil(
            Instant::now() + std::time::Duration::from_millis(50),
        ))
    })?;
    ping.send(Tick {
        stamp: Stamp::new(u64::MAX, 0.0),
        last: 1,
        _reserved: 0,
    })?;
    child.wait()?;
    drop((ping, pong, node));
    namespace::remove(&ns)?;
    let hop: Vec<f64> = trip_us.iter().map(|t| t / 2.0).collect();
    let mut sorted = hop.clone();
    sorted.sort_by(f64::total_cmp);
    let at = |q: f64| sorted[((q * (sorted.len() - 1) as f64).round()) as usize];
    println!(
        "IPC hop over {trips} round trips: median {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs",
        at(0.5),
        at(0.99),
        at(0.999),
        at(1.0)
    );
    Ok(())
}

fn echo(ns: &str) -> Result<()> {
    let node = namespace::node(ns, "echo")?;
    let ping = Inbox::<Tick>::open(&node, &TICK, LOOP_BUFFER)?;
    let pong = Outbox::<Setpoint>::open(&node, &SETPOINT)?;
    event_loop::run(&[ping.listener()], || {
        while let Some(t) = ping.receive()? {
            if t.last == 1 {
                return Ok(Next::Done);
            }
            pong.send(Setpoint {
                stamp: t.stamp,
                ..Default::default()
            })?;
        }
        Ok(Next::Wait)
    })?;
    Ok(())
}
