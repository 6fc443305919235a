//! Typed publishers and subscribers over iceoryx2, paired with event services.

use crate::HarnessError;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use pico_ipc_types::topics::{MAX_NODES, MAX_SUBSCRIBERS, TAP_BUFFER};
use pico_ipc_types::{Topic, Validate};
use std::cell::Cell;
use std::fmt::Debug;
use std::rc::Rc;

/// What a payload type must be to travel through the harness.
pub trait Payload: Validate + ZeroCopySend + Debug + Copy + 'static {}
impl<T: Validate + ZeroCopySend + Debug + Copy + 'static> Payload for T {}

/// Counters a node shares with its ports, reported in heartbeats.
#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub published: Cell<u64>,
    pub rejected: Cell<u32>,
    pub last_tick: Cell<u64>,
    pub steps: Cell<u64>,
}

pub(crate) type PubSub<T> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>;

fn service_name(name: &str) -> Result<ServiceName, HarnessError> {
    ServiceName::new(name).map_err(|e| HarnessError::Service {
        service: name.to_owned(),
        detail: format!("{e:?}"),
    })
}

/// Opens (or creates) the publish-subscribe service of `topic` with the
/// capacities every pico process uses.
pub(crate) fn open_pubsub<T: Payload>(
    node: &iceoryx2::node::Node<ipc::Service>,
    topic: &Topic<T>,
) -> Result<PubSub<T>, HarnessError> {
    node.service_builder(&service_name(topic.name)?)
        .publish_subscribe::<T>()
        .max_publishers(topic.max_publishers)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .history_size(topic.history)
        .subscriber_max_buffer_size(topic.buffer.max(TAP_BUFFER))
        .subscriber_max_borrowed_samples(2)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| HarnessError::Service {
            service: topic.name.to_owned(),
            detail: format!("{e:?}"),
        })
}

pub(crate) type EventService = iceoryx2::service::port_factory::event::PortFactory<ipc::Service>;

/// Opens (or creates) the event service paired with `topic` (same name, event pattern).
pub(crate) fn open_event<T>(
    node: &iceoryx2::node::Node<ipc::Service>,
    topic: &Topic<T>,
) -> Result<EventService, HarnessError> {
    node.service_builder(&service_name(topic.name)?)
        .event()
        .max_notifiers(topic.max_publishers.max(4))
        .max_listeners(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| HarnessError::Service {
            service: topic.name.to_owned(),
            detail: format!("{e:?}"),
        })
}

/// A typed publisher. Publishing stamps the header (`seq`, `source`, `pid`),
/// writes the sample into shared memory and, for waking topics, notifies the
/// subscribers' listeners.
pub struct Publisher<T: Payload> {
    topic: Topic<T>,
    port: Rc<iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>>,
    notifier: Option<Notifier<ipc::Service>>,
    _service: PubSub<T>,
    seq: u64,
    source: u32,
    pid: u32,
    counters: Rc<Counters>,
}

impl<T: Payload> Publisher<T> {
    pub(crate) fn new(
        node: &iceoryx2::node::Node<ipc::Service>,
        topic: &Topic<T>,
        source: u32,
        counters: Rc<Counters>,
    ) -> Result<Self, HarnessError> {
        let service = open_pubsub(node, topic)?;
        let port_err = |e: &dyn Debug| HarnessError::Port {
            service: topic.name.to_owned(),
            detail: format!("{e:?}"),
        };
        let port = Rc::new(
            service
                .publisher_builder()
                .create()
                .map_err(|e| port_err(&e))?,
        );
        let notifier = if topic.wakes {
            let events = open_event(node, topic)?;
            Some(
                events
                    .notifier_builder()
                    .create()
                    .map_err(|e| port_err(&e))?,
            )
        } else {
            None
        };
        Ok(Self {
            topic: *topic,
            port,
            notifier,
            _service: service,
            seq: 0,
            source,
            pid: std::process::id(),
            counters,
        })
    }

    /// The topic this publisher serves.
    pub fn topic(&self) -> &Topic<T> {
        &self.topic
    }

    /// Publishes `value`, stamping its header's `seq`, `source` and `pid` (the
    /// caller sets `tick` and `stamp_ns`). Returns how many subscribers got it.
    pub fn publish(&mut self, mut value: T) -> Result<usize, HarnessError> {
        self.seq += 1;
        let header = value.header_mut();
        header.seq = self.seq;
        header.source = self.source;
        header.pid = self.pid;
        let tick = header.tick;
        let send_err = |e: &dyn Debug| HarnessError::Send {
            service: self.topic.name.to_owned(),
            detail: format!("{e:?}"),
        };
        let sample = self.port.loan_uninit().map_err(|e| send_err(&e))?;
        let delivered = sample
            .write_payload(value)
            .send()
            .map_err(|e| send_err(&e))?;
        if let Some(notifier) = &self.notifier {
            notifier.notify().map_err(|e| send_err(&e))?;
        }
        let c = &self.counters;
        c.published.set(c.published.get() + 1);
        if tick > c.last_tick.get() || c.steps.get() == 0 {
            c.last_tick.set(tick);
            c.steps.set(c.steps.get() + 1);
        }
        Ok(delivered)
    }

    /// The port, for the node to deliver history to late subscribers.
    pub(crate) fn connections(&self) -> Rc<dyn UpdateConnections> {
        Rc::clone(&self.port) as Rc<dyn UpdateConnections>
    }
}

/// A typed subscriber. It hands out only samples that pass validation; the
/// others are counted (see the heartbeat's `rejected`) and dropped.
pub struct Subscriber<T: Payload> {
    topic: Topic<T>,
    port: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    _service: PubSub<T>,
    latest: Option<T>,
    counters: Rc<Counters>,
}

impl<T: Payload> Subscriber<T> {
    /// Creates the subscriber with a queue of `buffer` samples and, for waking
    /// topics, the listener the node waits on.
    pub(crate) fn new(
        node: &iceoryx2::node::Node<ipc::Service>,
        topic: &Topic<T>,
        buffer: usize,
        counters: Rc<Counters>,
    ) -> Result<(Self, Option<Listener<ipc::Service>>), HarnessError> {
        let service = open_pubsub(node, topic)?;
        let port_err = |e: &dyn Debug| HarnessError::Port {
            service: topic.name.to_owned(),
            detail: format!("{e:?}"),
        };
        let port = service
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| port_err(&e))?;
        let listener = if topic.wakes {
            let events = open_event(node, topic)?;
            Some(
                events
                    .listener_builder()
                    .create()
                    .map_err(|e| port_err(&e))?,
            )
        } else {
            None
        };
        Ok((
            Self {
                topic: *topic,
                port,
                _service: service,
                latest: None,
                counters,
            },
            listener,
        ))
    }

    /// The topic this subscriber reads.
    pub fn topic(&self) -> &Topic<T> {
        &self.topic
    }

    /// The next valid sample in arrival order, or `None` when the queue is empty.
    /// Every sample returned also becomes [`Subscriber::latest`].
    pub fn receive(&mut self) -> Result<Option<T>, HarnessError> {
        loop {
            let sample = self.port.receive().map_err(|e| HarnessError::Receive {
                service: self.topic.name.to_owned(),
                detail: format!("{e:?}"),
            })?;
            let Some(sample) = sample else {
                return Ok(None);
            };
            let value = *sample.payload();
            drop(sample);
            match value.validate() {
                Ok(()) => {
                    self.latest = Some(value);
                    return Ok(Some(value));
                }
                Err(why) => {
                    let c = &self.counters;
                    c.rejected.set(c.rejected.get().saturating_add(1));
                    tracing::debug!(service = self.topic.name, %why, "dropped a corrupt sample");
                }
            }
        }
    }

    /// Drains the queue, keeping only the newest valid sample; returns whether
    /// anything new arrived.
    pub fn refresh(&mut self) -> Result<bool, HarnessError> {
        let mut any = false;
        while self.receive()?.is_some() {
            any = true;
        }
        Ok(any)
    }

    /// Drains the queue like [`Subscriber::refresh`], but only samples `keep`
    /// accepts become [`Subscriber::latest`]; returns whether one did.
    pub fn refresh_with(&mut self, mut keep: impl FnMut(&T) -> bool) -> Result<bool, HarnessError> {
        let before = self.latest.take();
        let mut kept = None;
        while let Some(s) = self.receive()? {
            if keep(&s) {
                kept = Some(s);
            }
        }
        self.latest = kept.or(before);
        Ok(kept.is_some())
    }

    /// The newest valid sample received so far.
    pub fn latest(&self) -> Option<&T> {
        self.latest.as_ref()
    }

    /// How many publishers and subscribers the service has now (this one included).
    pub fn ports(&self) -> (usize, usize) {
        use iceoryx2::service::port_factory::PortFactory;
        let config = self._service.dynamic_config();
        (
            config.number_of_publishers(),
            config.number_of_subscribers(),
        )
    }
}
