//! Typed publishers and subscribers over iceoryx2, paired with event services.

use crate::HarnessError;
use crate::memory::{MemoryOutbox, MemoryQueue};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use pico_ipc_types::topics::{MAX_NODES, MAX_SUBSCRIBERS};
use pico_ipc_types::{Topic, Validate};
use std::cell::Cell;
use std::fmt::Debug;
use std::ops::{Deref, DerefMut};
use std::rc::Rc;
use zerocopy::FromZeros;

/// What a payload type must be to travel through the harness: a fixed-size
/// sample that validates itself and for which all-zero bytes are a value (a
/// loaned slot starts as zeros).
pub trait Payload: Validate + ZeroCopySend + FromZeros + Debug + Copy + 'static {}
impl<T: Validate + ZeroCopySend + FromZeros + Debug + Copy + 'static> Payload for T {}

/// How many samples of one topic a subscriber may hold at once: its
/// [`Subscriber::latest`] and the views its process keeps (a [`Received`] and
/// its clones count once). A process that keeps more copies them out.
pub const BORROW_LIMIT: usize = 4;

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
        .subscriber_max_buffer_size(topic.buffer.max(topic.max_buffer))
        .subscriber_max_borrowed_samples(BORROW_LIMIT)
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

/// Where a publisher's samples go.
// One per publisher, so the size does not matter; boxing the larger variant
// would add an indirection to every send.
#[allow(clippy::large_enum_variant)]
enum PubPort<T: Payload> {
    /// iceoryx2 shared memory, with the topic's event service.
    Shm {
        port: Rc<iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>>,
        notifier: Option<Notifier<ipc::Service>>,
        _service: PubSub<T>,
    },
    /// The in-memory transport of unit tests.
    Mem(MemoryOutbox),
}

/// A typed publisher. Publishing stamps the header (`seq`, `source`, `pid`),
/// writes the sample into shared memory and, for waking topics, notifies the
/// subscribers' listeners.
pub struct Publisher<T: Payload> {
    topic: Topic<T>,
    port: PubPort<T>,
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
            port: PubPort::Shm {
                port,
                notifier,
                _service: service,
            },
            seq: 0,
            source,
            pid: std::process::id(),
            counters,
        })
    }

    /// A publisher on the in-memory transport.
    pub(crate) fn in_memory(
        topic: &Topic<T>,
        source: u32,
        outbox: MemoryOutbox,
        counters: Rc<Counters>,
    ) -> Self {
        Self {
            topic: *topic,
            port: PubPort::Mem(outbox),
            seq: 0,
            source,
            pid: std::process::id(),
            counters,
        }
    }

    /// The topic this publisher serves.
    pub fn topic(&self) -> &Topic<T> {
        &self.topic
    }

    /// Loans a slot in shared memory, zeroed, for the caller to write the
    /// sample in place; [`Loan::send`] publishes it. The sample is written once,
    /// where its subscribers read it.
    pub fn loan(&mut self) -> Result<Loan<'_, T>, HarnessError> {
        let sample = match &self.port {
            PubPort::Shm { port, .. } => {
                let mut sample = port.loan_uninit().map_err(|e| self.send_err(&e))?;
                // SAFETY: `T: FromZeros`, so the all-zero bytes just written
                // are a valid `T`.
                Slot::Shm(unsafe {
                    sample.payload_mut().as_mut_ptr().write_bytes(0, 1);
                    sample.assume_init()
                })
            }
            PubPort::Mem(_) => Slot::Mem(boxed(T::new_zeroed)),
        };
        Ok(Loan {
            sample,
            publisher: self,
        })
    }

    /// Publishes `value` (copied once, into its slot): [`Publisher::loan`]
    /// for a small sample built on the stack. Returns how many subscribers got it.
    pub fn publish(&mut self, value: T) -> Result<usize, HarnessError> {
        let slot = match &self.port {
            PubPort::Shm { port, .. } => {
                let sample = port.loan_uninit().map_err(|e| self.send_err(&e))?;
                Slot::Shm(sample.write_payload(value))
            }
            PubPort::Mem(_) => Slot::Mem(boxed(|| value)),
        };
        self.send(slot)
    }

    /// Stamps the header's `seq`, `source` and `pid` (the caller sets `tick`
    /// and `stamp_ns`), sends, notifies and counts.
    fn send(&mut self, mut slot: Slot<T>) -> Result<usize, HarnessError> {
        self.seq += 1;
        let header = slot.payload_mut().header_mut();
        header.seq = self.seq;
        header.source = self.source;
        header.pid = self.pid;
        let tick = header.tick;
        let delivered = match (&self.port, slot) {
            (PubPort::Shm { notifier, .. }, Slot::Shm(sample)) => {
                let delivered = sample.send().map_err(|e| self.send_err(&e))?;
                if let Some(notifier) = notifier {
                    notifier.notify().map_err(|e| self.send_err(&e))?;
                }
                delivered
            }
            (PubPort::Mem(outbox), Slot::Mem(sample)) => outbox.send(sample),
            _ => unreachable!("a slot is always loaned from its publisher's own transport"),
        };
        let c = &self.counters;
        c.published.set(c.published.get() + 1);
        if tick > c.last_tick.get() || c.steps.get() == 0 {
            c.last_tick.set(tick);
            c.steps.set(c.steps.get() + 1);
        }
        Ok(delivered)
    }

    fn send_err(&self, e: &dyn Debug) -> HarnessError {
        HarnessError::Send {
            service: self.topic.name.to_owned(),
            detail: format!("{e:?}"),
        }
    }

    /// The port, for the node to deliver history to late subscribers (none
    /// for the in-memory transport, which delivers it on subscription).
    pub(crate) fn connections(&self) -> Option<Rc<dyn UpdateConnections>> {
        match &self.port {
            PubPort::Shm { port, .. } => Some(Rc::clone(port) as Rc<dyn UpdateConnections>),
            PubPort::Mem(_) => None,
        }
    }
}

/// A sample of the in-memory transport on the heap, built in a frame of its
/// own: were it built in the caller's, every call of the shared-memory path
/// beside it would reserve (and probe) a frame the size of `T`, which for a
/// 4 MB sample overflows the stack.
#[inline(never)]
fn boxed<T>(make: impl FnOnce() -> T) -> Box<T> {
    Box::new(make())
}

/// A slot loaned from a [`Publisher`]: the sample is written here, in shared
/// memory, and [`Loan::send`] publishes it. Dropped unsent, the slot goes back
/// and nothing is published.
pub struct Loan<'p, T: Payload> {
    sample: Slot<T>,
    publisher: &'p mut Publisher<T>,
}

/// A loaned slot: in shared memory, or on the heap for the in-memory transport.
enum Slot<T: Payload> {
    Shm(iceoryx2::sample_mut::SampleMut<ipc::Service, T, ()>),
    Mem(Box<T>),
}

impl<T: Payload> Slot<T> {
    fn payload(&self) -> &T {
        match self {
            Slot::Shm(s) => s.payload(),
            Slot::Mem(b) => b,
        }
    }

    fn payload_mut(&mut self) -> &mut T {
        match self {
            Slot::Shm(s) => s.payload_mut(),
            Slot::Mem(b) => b,
        }
    }
}

impl<T: Payload> Loan<'_, T> {
    /// Publishes the sample, stamping its header's `seq`, `source` and `pid`
    /// (the caller sets `tick` and `stamp_ns`). Returns how many subscribers got it.
    pub fn send(self) -> Result<usize, HarnessError> {
        self.publisher.send(self.sample)
    }
}

impl<T: Payload> Deref for Loan<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.sample.payload()
    }
}

impl<T: Payload> DerefMut for Loan<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        self.sample.payload_mut()
    }
}

impl<T: Payload> Debug for Loan<'_, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Loan").field(self.sample.payload()).finish()
    }
}

/// A valid sample as it lies in shared memory, borrowed from the publisher's
/// slot until the last clone is dropped. It reads as `&T`; `*received` copies
/// it out (for a process that keeps more than [`BORROW_LIMIT`] samples).
pub struct Received<T: Payload>(Rc<Held<T>>);

/// What a [`Received`] views. Never holds a `T` inline: a frame or an `Rc`
/// the size of a 4 MB sample would be built on the stack.
enum Held<T: Payload> {
    Shm(iceoryx2::sample::Sample<ipc::Service, T, ()>),
    Mem(Box<T>),
}

impl<T: Payload> Held<T> {
    fn payload(&self) -> &T {
        match self {
            Held::Shm(s) => s.payload(),
            Held::Mem(v) => v,
        }
    }
}

impl<T: Payload> Clone for Received<T> {
    fn clone(&self) -> Self {
        Self(Rc::clone(&self.0))
    }
}

impl<T: Payload> Deref for Received<T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.0.payload()
    }
}

impl<T: Payload> AsRef<T> for Received<T> {
    fn as_ref(&self) -> &T {
        self.0.payload()
    }
}

impl<T: Payload> Debug for Received<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.payload().fmt(f)
    }
}

/// Where a subscriber's samples come from.
enum SubPort<T: Payload> {
    Shm {
        port: Rc<iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>>,
        service: PubSub<T>,
    },
    Mem(Rc<MemoryQueue<T>>),
}

/// Whether a subscriber's queue holds a sample, seen in shared memory
/// without a system call: what a lockstep wait polls before it blocks.
pub(crate) trait Pending {
    /// A sample is waiting (or the port cannot tell: then look).
    fn pending(&self) -> bool;
}

impl<T: Payload> Pending for iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()> {
    fn pending(&self) -> bool {
        self.has_samples().unwrap_or(true)
    }
}

/// What a waking subscriber gives its node: the listener the node blocks
/// on, and the queue a lockstep spin polls.
pub(crate) type Wakeup = (Listener<ipc::Service>, Rc<dyn Pending>);

/// A typed subscriber. It hands out views of the samples in shared memory
/// ([`Received`]), and only of samples that pass validation; the others are
/// counted (see the heartbeat's `rejected`) and dropped.
pub struct Subscriber<T: Payload> {
    topic: Topic<T>,
    port: SubPort<T>,
    latest: Option<Received<T>>,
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
    ) -> Result<(Self, Option<Wakeup>), HarnessError> {
        let service = open_pubsub(node, topic)?;
        let port_err = |e: &dyn Debug| HarnessError::Port {
            service: topic.name.to_owned(),
            detail: format!("{e:?}"),
        };
        let port = Rc::new(
            service
                .subscriber_builder()
                .buffer_size(buffer)
                .create()
                .map_err(|e| port_err(&e))?,
        );
        let listener = if topic.wakes {
            let events = open_event(node, topic)?;
            let listener = events
                .listener_builder()
                .create()
                .map_err(|e| port_err(&e))?;
            Some((listener, Rc::clone(&port) as Rc<dyn Pending>))
        } else {
            None
        };
        Ok((
            Self {
                topic: *topic,
                port: SubPort::Shm { port, service },
                latest: None,
                counters,
            },
            listener,
        ))
    }

    /// A subscriber on the in-memory transport.
    pub(crate) fn in_memory(
        topic: &Topic<T>,
        queue: Rc<MemoryQueue<T>>,
        counters: Rc<Counters>,
    ) -> Self {
        Self {
            topic: *topic,
            port: SubPort::Mem(queue),
            latest: None,
            counters,
        }
    }

    /// The topic this subscriber reads.
    pub fn topic(&self) -> &Topic<T> {
        &self.topic
    }

    /// The next valid sample in arrival order, or `None` when the queue is empty.
    /// Every sample returned also becomes [`Subscriber::latest`].
    pub fn receive(&mut self) -> Result<Option<Received<T>>, HarnessError> {
        let next = self.next_valid()?;
        if let Some(r) = &next {
            self.latest = Some(r.clone());
        }
        Ok(next)
    }

    /// The next sample that passes validation, leaving `latest` alone.
    fn next_valid(&mut self) -> Result<Option<Received<T>>, HarnessError> {
        loop {
            let held = match &self.port {
                SubPort::Shm { port, .. } => port
                    .receive()
                    .map_err(|e| HarnessError::Receive {
                        service: self.topic.name.to_owned(),
                        detail: format!("{e:?}"),
                    })?
                    .map(Held::Shm),
                SubPort::Mem(queue) => queue.pop().map(Held::Mem),
            };
            let Some(held) = held else {
                return Ok(None);
            };
            match held.payload().validate() {
                Ok(()) => return Ok(Some(Received(Rc::new(held)))),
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
        self.refresh_with(|_| true)
    }

    /// Drains the queue like [`Subscriber::refresh`], but only samples `keep`
    /// accepts become [`Subscriber::latest`]; returns whether one did.
    pub fn refresh_with(&mut self, mut keep: impl FnMut(&T) -> bool) -> Result<bool, HarnessError> {
        let mut any = false;
        while let Some(r) = self.next_valid()? {
            if keep(&r) {
                self.latest = Some(r);
                any = true;
            }
        }
        Ok(any)
    }

    /// The newest valid sample received so far, where it lies in shared memory.
    pub fn latest(&self) -> Option<&T> {
        self.latest.as_deref()
    }

    /// The newest valid sample received so far, as a view that may be kept.
    pub fn latest_view(&self) -> Option<Received<T>> {
        self.latest.clone()
    }

    /// How many publishers and subscribers the service has now (this one included).
    /// (0, 0) on the in-memory transport.
    pub fn ports(&self) -> (usize, usize) {
        use iceoryx2::service::port_factory::PortFactory;
        let SubPort::Shm { service, .. } = &self.port else {
            return (0, 0);
        };
        let config = service.dynamic_config();
        (
            config.number_of_publishers(),
            config.number_of_subscribers(),
        )
    }
}
