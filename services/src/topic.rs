//! A topic is a publish/subscribe service paired with an event service of
//! the same name: publish/subscribe has no wake-up of its own, so every send
//! is followed by a notify, and receivers block on the event's listener.
//! A notify costs a system call per listener of the topic, so a reader
//! that need not be woken holds a [`Subscription`] without one.
//! Both are opened with the settings of [`shared_types::services`] only.
//!
//! Every sample carries its publisher's send count and send time
//! ([`SampleHeader`], the user header), so a receiver counts the samples its
//! full buffer overwrote unread ([`Subscription::lost`]) — safe overflow
//! keeps a stalled reader from blocking the loop, this keeps the loss from
//! being silent — and can tell how long a message took
//! ([`Subscription::receive_sent`]).

use anyhow::{Context, Result};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use shared_types::SampleHeader;
use shared_types::services::{MAX_NODES, Topic};
use std::cell::{Cell, RefCell};
use std::fmt::Debug;

pub type Ipc = ipc::Service;

/// What can travel on a topic: the plain `#[repr(C)]` messages of shared-types.
pub trait Message: Debug + Copy + ZeroCopySend + IceoryxSend + 'static {}
impl<T: Debug + Copy + ZeroCopySend + IceoryxSend + 'static> Message for T {}

fn service_name(topic: &Topic) -> Result<ServiceName> {
    ServiceName::new(topic.name)
        .map_err(|e| anyhow::anyhow!("invalid service name '{}': {e:?}", topic.name))
}

fn open_pubsub<T: Message>(
    node: &Node<Ipc>,
    topic: &Topic,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, SampleHeader>> {
    node.service_builder(&service_name(topic)?)
        .publish_subscribe::<T>()
        .user_header::<SampleHeader>()
        .max_publishers(topic.max_publishers)
        .max_subscribers(topic.max_subscribers)
        .subscriber_max_buffer_size(topic.max_buffer)
        .history_size(topic.history)
        .max_nodes(MAX_NODES)
        .enable_safe_overflow(true)
        .open_or_create()
        .with_context(|| format!("cannot open topic '{}' (publish/subscribe)", topic.name))
}

fn open_event(
    node: &Node<Ipc>,
    topic: &Topic,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>> {
    node.service_builder(&service_name(topic)?)
        .event()
        .max_notifiers(topic.max_publishers)
        .max_listeners(topic.max_subscribers)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .with_context(|| format!("cannot open topic '{}' (event)", topic.name))
}

/// `CLOCK_MONOTONIC` now, ns: comparable across the processes of a machine
/// (`Instant` is the same clock, but opaque).
pub fn monotonic_ns() -> u64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// Sending end of a topic. A receiver gets a sample only while its
/// publisher is alive: a process keeps its outboxes open until what it sent
/// has been read (the plant stays until the launcher's Stop for this reason).
pub struct Outbox<T: Message> {
    publisher: Publisher<Ipc, T, SampleHeader>,
    notifier: Notifier<Ipc>,
    name: &'static str,
    sent: Cell<u64>,
}

impl<T: Message> Outbox<T> {
    pub fn open(node: &Node<Ipc>, topic: &Topic) -> Result<Self> {
        let publisher = open_pubsub::<T>(node, topic)?
            .publisher_builder()
            .create()
            .with_context(|| format!("cannot create a publisher on '{}'", topic.name))?;
        let notifier = open_event(node, topic)?
            .notifier_builder()
            .create()
            .with_context(|| format!("cannot create a notifier on '{}'", topic.name))?;
        Ok(Self {
            publisher,
            notifier,
            name: topic.name,
            sent: Cell::new(0),
        })
    }

    /// Writes the message straight into a loaned shared-memory sample, sends
    /// it and wakes the topic's listeners.
    pub fn send(&self, message: T) -> Result<()> {
        self.send_counted(message).map(|_| ())
    }

    /// As [`Outbox::send`]; returns how many subscribers received it.
    pub fn send_counted(&self, message: T) -> Result<usize> {
        let mut sample = self
            .publisher
            .loan_uninit()
            .with_context(|| format!("cannot loan a sample on '{}'", self.name))?;
        let seq = self.sent.get() + 1;
        self.sent.set(seq);
        *sample.user_header_mut() = SampleHeader {
            seq,
            sent_ns: monotonic_ns(),
        };
        let reached = sample
            .write_payload(message)
            .send()
            .with_context(|| format!("cannot send on '{}'", self.name))?;
        self.notifier
            .notify()
            .with_context(|| format!("cannot notify on '{}'", self.name))?;
        Ok(reached)
    }
}

/// Receiving end of a topic read on the reader's own schedule: no
/// listener, so a send neither notifies nor wakes it (the recorder drains
/// its subscriptions on the launcher's supervision period).
pub struct Subscription<T: Message> {
    subscriber: Subscriber<Ipc, T, SampleHeader>,
    name: &'static str,
    /// Last send count seen of each publisher, as many as the topic may have
    /// (reserved at open: receiving never allocates).
    senders: RefCell<Vec<(UniquePublisherId, u64)>>,
    lost: Cell<u64>,
}

impl<T: Message> Subscription<T> {
    /// `buffer`: samples kept for this receiver before the oldest is
    /// overwritten ([`shared_types::services::LOOP_BUFFER`] or `RECORDER_BUFFER`).
    pub fn open(node: &Node<Ipc>, topic: &Topic, buffer: usize) -> Result<Self> {
        let subscriber = open_pubsub::<T>(node, topic)?
            .subscriber_builder()
            .buffer_size(buffer.min(topic.max_buffer))
            .create()
            .with_context(|| format!("cannot create a subscriber on '{}'", topic.name))?;
        Ok(Self {
            subscriber,
            name: topic.name,
            senders: RefCell::new(Vec::with_capacity(topic.max_publishers)),
            lost: Cell::new(0),
        })
    }

    /// The oldest message not yet received, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>> {
        Ok(self.receive_sent()?.map(|(m, _)| m))
    }

    /// As [`Subscription::receive`], with the message's send time
    /// ([`monotonic_ns`] of the sender).
    pub fn receive_sent(&self) -> Result<Option<(T, u64)>> {
        let sample = self
            .subscriber
            .receive()
            .with_context(|| format!("cannot receive on '{}'", self.name))?;
        Ok(sample.map(|s| {
            let header = *s.user_header();
            self.count_gap(s.header().publisher_id(), header.seq);
            (*s.payload(), header.sent_ns)
        }))
    }

    /// Samples of the topic's publishers that were overwritten in this
    /// receiver's buffer before it read them, since it opened.
    pub fn lost(&self) -> u64 {
        self.lost.get()
    }

    /// A publisher's first sample here sets where it stands: what it sent
    /// before this receiver connected was never meant for it.
    fn count_gap(&self, publisher: UniquePublisherId, seq: u64) {
        let mut senders = self.senders.borrow_mut();
        match senders.iter_mut().find(|(id, _)| *id == publisher) {
            Some((_, last)) => {
                self.lost
                    .set(self.lost.get() + seq.saturating_sub(*last + 1));
                *last = seq;
            }
            None => {
                // Gone publishers leave their entries: the oldest makes room.
                if senders.len() == senders.capacity() && !senders.is_empty() {
                    senders.remove(0);
                }
                senders.push((publisher, seq));
            }
        }
    }

    pub fn name(&self) -> &'static str {
        self.name
    }
}

/// Receiving end of a topic whose sends wake the receiver: a
/// [`Subscription`] and the listener of the topic's event.
pub struct Inbox<T: Message> {
    subscription: Subscription<T>,
    listener: Listener<Ipc>,
}

impl<T: Message> Inbox<T> {
    /// `buffer` as for [`Subscription::open`].
    pub fn open(node: &Node<Ipc>, topic: &Topic, buffer: usize) -> Result<Self> {
        let subscription = Subscription::open(node, topic, buffer)?;
        let listener = open_event(node, topic)?
            .listener_builder()
            .create()
            .with_context(|| format!("cannot create a listener on '{}'", topic.name))?;
        Ok(Self {
            subscription,
            listener,
        })
    }

    /// The oldest message not yet received, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>> {
        self.subscription.receive()
    }

    /// As [`Subscription::receive_sent`].
    pub fn receive_sent(&self) -> Result<Option<(T, u64)>> {
        self.subscription.receive_sent()
    }

    /// As [`Subscription::lost`].
    pub fn lost(&self) -> u64 {
        self.subscription.lost()
    }

    /// The listener to block on ([`crate::event_loop`]).
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    pub fn name(&self) -> &'static str {
        self.subscription.name()
    }
}
