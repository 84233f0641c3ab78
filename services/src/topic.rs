//! A topic is a publish/subscribe service paired with an event service of
//! the same name: publish/subscribe has no wake-up of its own, so every send
//! is followed by a notify, and receivers block on the event's listener.
//! A notify costs a system call per listener of the topic, so a reader
//! that need not be woken holds a [`Subscription`] without one.
//! Both are opened with the settings of [`shared_types::services`] only.

use anyhow::{Context, Result};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use shared_types::services::{MAX_NODES, Topic};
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
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>> {
    node.service_builder(&service_name(topic)?)
        .publish_subscribe::<T>()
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

/// Sending end of a topic. A receiver gets a sample only while its
/// publisher is alive: a process keeps its outboxes open until what it sent
/// has been read (the plant stays until the launcher's Stop for this reason).
pub struct Outbox<T: Message> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
    name: &'static str,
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
        })
    }

    /// Writes the message straight into a loaned shared-memory sample, sends
    /// it and wakes the topic's listeners.
    pub fn send(&self, message: T) -> Result<()> {
        self.send_counted(message).map(|_| ())
    }

    /// As [`Outbox::send`]; returns how many subscribers received it.
    pub fn send_counted(&self, message: T) -> Result<usize> {
        let sample = self
            .publisher
            .loan_uninit()
            .with_context(|| format!("cannot loan a sample on '{}'", self.name))?;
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
    subscriber: Subscriber<Ipc, T, ()>,
    name: &'static str,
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
        })
    }

    /// The oldest message not yet received, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>> {
        let sample = self
            .subscriber
            .receive()
            .with_context(|| format!("cannot receive on '{}'", self.name))?;
        Ok(sample.map(|s| *s.payload()))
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

    /// The listener to block on ([`crate::event_loop`]).
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    pub fn name(&self) -> &'static str {
        self.subscription.name()
    }
}
