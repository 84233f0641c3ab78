//! The shared plumbing in one process: topics deliver within a namespace and
//! never across namespaces, the event loop wakes on a send and on a
//! deadline, and removing a namespace leaves nothing in shared memory.

use quadmpc_services::event_loop::{self, Ending, Next};
use quadmpc_services::namespace;
use quadmpc_services::topic::{Inbox, Outbox};
use shared_types::services::{LOOP_BUFFER, TICK};
use shared_types::{Stamp, Tick};
use std::time::{Duration, Instant};

/// A namespace for one test, removed when the test ends, passed or not.
struct Scratch(String);

impl Scratch {
    fn new(name: &str) -> Self {
        Self(format!("{name}-{}", std::process::id()))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = namespace::remove(&self.0);
    }
}

#[test]
fn topics_deliver_within_a_namespace_only() {
    let (sa, sb) = (Scratch::new("plumb-a"), Scratch::new("plumb-b"));
    let (a, b) = (&sa.0, &sb.0);
    {
        let node_a = namespace::node(a, "test-a").unwrap();
        let node_b = namespace::node(b, "test-b").unwrap();
        let out = Outbox::<Tick>::open(&node_a, &TICK).unwrap();
        let inbox_a = Inbox::<Tick>::open(&node_a, &TICK, LOOP_BUFFER).unwrap();
        let inbox_b = Inbox::<Tick>::open(&node_b, &TICK, LOOP_BUFFER).unwrap();
        out.send(Tick {
            stamp: Stamp::new(42, 0.42),
            last: 0,
            _reserved: 0,
        })
        .unwrap();

        let mut got = Vec::new();
        let give_up = Instant::now() + Duration::from_secs(5);
        let ending = event_loop::run(&[inbox_a.listener()], || {
            while let Some(t) = inbox_a.receive()? {
                got.push(t.stamp.tick);
            }
            Ok(if got.is_empty() && Instant::now() < give_up {
                Next::WaitUntil(give_up)
            } else {
                Next::Done
            })
        })
        .unwrap();
        assert_eq!(ending, Ending::Done);
        assert_eq!(got, [42]);
        assert!(
            inbox_b.receive().unwrap().is_none(),
            "namespace b saw a message of namespace a"
        );
        assert!(
            !namespace::leftovers(a).is_empty(),
            "a live namespace has files"
        );
    }
    for ns in [&a, &b] {
        namespace::remove(ns).unwrap();
        assert!(
            namespace::leftovers(ns).is_empty(),
            "{ns}: {:?}",
            namespace::leftovers(ns)
        );
    }
}

#[test]
fn the_loop_wakes_at_its_deadline_without_messages() {
    let scratch = Scratch::new("plumb-deadline");
    {
        let node = namespace::node(&scratch.0, "test").unwrap();
        let inbox = Inbox::<Tick>::open(&node, &TICK, LOOP_BUFFER).unwrap();
        let start = Instant::now();
        let deadline = start + Duration::from_millis(30);
        let mut calls = 0;
        event_loop::run(&[inbox.listener()], || {
            calls += 1;
            Ok(if Instant::now() < deadline {
                Next::WaitUntil(deadline)
            } else {
                Next::Done
            })
        })
        .unwrap();
        assert!(start.elapsed() >= Duration::from_millis(30));
        // Once at the start, once at the deadline: it blocked, it did not spin.
        assert!(calls <= 3, "woke {calls} times");
    }
}

#[test]
fn the_longest_namespace_still_opens_listeners() {
    // Event listeners are Unix sockets under the namespace's root: the
    // length limit of a namespace is what keeps their paths legal.
    let id = std::process::id().to_string();
    let scratch = Scratch(format!(
        "{id}{}",
        "x".repeat(namespace::MAX_NAMESPACE_LEN - id.len())
    ));
    let node = namespace::node(&scratch.0, "test").unwrap();
    Inbox::<Tick>::open(&node, &TICK, LOOP_BUFFER).unwrap();
    assert!(namespace::node(&format!("{}x", scratch.0), "test").is_err());
}

#[test]
fn a_listener_not_watched_is_read_periodically_and_wakes_the_loop_once_watched() {
    let scratch = Scratch::new("plumb-watch");
    let node = namespace::node(&scratch.0, "test").unwrap();
    let out = Outbox::<Tick>::open(&node, &TICK).unwrap();
    let inbox = Inbox::<Tick>::open(&node, &TICK, LOOP_BUFFER).unwrap();
    let tick = |k| Tick {
        stamp: Stamp::new(k, 0.0),
        last: 0,
        _reserved: 0,
    };
    let far = Duration::from_secs(5);
    let (mut woke, mut got) = (Vec::new(), Vec::new());
    let started = Instant::now();
    let ending = event_loop::run_watching(&[inbox.listener()], |watched| {
        woke.push(started.elapsed());
        while let Some(t) = inbox.receive()? {
            got.push((woke.len(), t.stamp.tick));
        }
        match woke.len() {
            // Muted: the send must not wake the loop; the read period does.
            1 => {
                watched[0] = false;
                out.send(tick(1))?;
                Ok(Next::WaitUntil(started + far))
            }
            // Watched again: this send wakes it long before the deadline.
            2 => {
                watched[0] = true;
                out.send(tick(2))?;
                Ok(Next::WaitUntil(Instant::now() + far))
            }
            _ => Ok(Next::Done),
        }
    })
    .unwrap();
    assert_eq!(ending, Ending::Done);
    assert!(
        woke[1] >= event_loop::UNWATCHED_READ_PERIOD && woke[1] < far,
        "{woke:?}"
    );
    assert!(woke[2] - woke[1] < far - Duration::from_secs(1), "{woke:?}");
    assert_eq!(got, [(2, 1), (3, 2)]);
}

#[test]
fn samples_overwritten_in_a_full_inbox_are_counted_as_lost() {
    let scratch = Scratch::new("plumb-overflow");
    let node = namespace::node(&scratch.0, "test").unwrap();
    let inbox = Inbox::<Tick>::open(&node, &TICK, LOOP_BUFFER).unwrap();
    let tick = |k| Tick {
        stamp: Stamp::new(k, 0.0),
        last: 0,
        _reserved: 0,
    };
    // Two publishers, as during a restart: each one's gaps are its own.
    let (a, b) = (
        Outbox::<Tick>::open(&node, &TICK).unwrap(),
        Outbox::<Tick>::open(&node, &TICK).unwrap(),
    );
    a.send(tick(0)).unwrap();
    assert_eq!(inbox.receive().unwrap().map(|t| t.stamp.tick), Some(0));
    let burst = 3 * LOOP_BUFFER as u64;
    for k in 1..=burst {
        a.send(tick(k)).unwrap();
    }
    b.send(tick(1000)).unwrap();
    let mut got = Vec::new();
    while let Some(t) = inbox.receive().unwrap() {
        got.push(t.stamp.tick);
    }
    // The oldest were overwritten (iceoryx2 may keep one more than the
    // buffer); what is read plus what is counted is all.
    assert!(
        (LOOP_BUFFER..=LOOP_BUFFER + 1).contains(&got.len()),
        "{got:?}"
    );
    assert_eq!(got.last(), Some(&1000));
    assert_eq!(inbox.lost() + got.len() as u64, burst + 1);
    // Read in time, nothing more is counted.
    a.send(tick(burst + 1)).unwrap();
    b.send(tick(1001)).unwrap();
    while inbox.receive().unwrap().is_some() {}
    assert_eq!(inbox.lost() + got.len() as u64, burst + 1);
}
