//! An in-memory transport, for unit tests of a stage's loop without shared
//! memory: [`MemoryBus`] hands out the same [`Publisher`]s and
//! [`Subscriber`]s a [`Node`](crate::Node) does ([`Wiring`]), with the same
//! semantics — queues of the topic's `buffer` that drop their oldest sample
//! when full, the topic's `history` for a late subscriber, headers stamped on
//! publication, every received sample validated — but in one thread's memory.
//!
//! A test publishes the inputs (as the stages before would have), calls the
//! stage's step, and reads what it published:
//!
//! ```
//! use pico_harness::{ClockMode, MemoryBus, Wiring};
//! use pico_ipc_types::{Header, Odometry, topics};
//! # fn main() -> Result<(), pico_harness::HarnessError> {
//! let mut bus = MemoryBus::new(ClockMode::Lockstep);
//! let mut odometry = bus.subscribe(&topics::ODOMETRY)?;
//! let mut o: Odometry = zerocopy::FromZeros::new_zeroed();
//! o.header = Header::at(7, 0);
//! bus.publish(&topics::ODOMETRY, o)?;
//! assert!(bus.take_woken());
//! assert_eq!(odometry.receive()?.map(|o| o.header.tick), Some(7));
//! # Ok(())
//! # }
//! ```

use crate::ports::{Counters, Payload};
use crate::{ClockMode, HarnessError, Publisher, Subscriber, Topic};
use pico_ipc_types::ring::Read;
use std::any::Any;
use std::cell::{Cell, RefCell};
use std::collections::{HashMap, VecDeque};
use std::rc::{Rc, Weak};

/// Makes the ports of a stage: a [`Node`](crate::Node) in a process, a
/// [`MemoryBus`] in a unit test. A stage written against `Wiring` runs the
/// same code in both.
pub trait Wiring {
    /// The clock mode of the set.
    fn clock(&self) -> ClockMode;
    /// A subscriber whose samples wake the stage.
    fn subscribe<T: Payload>(&mut self, topic: &Topic<T>) -> Result<Subscriber<T>, HarnessError>;
    /// A subscriber read only when another input wakes the stage.
    fn subscribe_quiet<T: Payload>(
        &mut self,
        topic: &Topic<T>,
    ) -> Result<Subscriber<T>, HarnessError>;
    /// A publisher on `topic`.
    fn publisher<T: Payload>(&mut self, topic: &Topic<T>) -> Result<Publisher<T>, HarnessError>;
    /// Declares how a stage reads `topic` (called by [`crate::stage`]
    /// before it subscribes): an in-memory bus records it, a node checks it
    /// against the ring ([`pico_ipc_types::ring`]).
    fn declare(&mut self, _topic: &'static str, _read: Read) -> Result<(), HarnessError> {
        Ok(())
    }
}

/// One subscriber's queue, type-erased for the bus.
trait Inbox {
    fn deliver(&self, sample: &dyn Any);
}

/// The queue behind an in-memory subscriber.
pub(crate) struct MemoryQueue<T> {
    samples: RefCell<VecDeque<T>>,
    capacity: usize,
}

impl<T: Payload> MemoryQueue<T> {
    /// The oldest sample, on the heap (built in this frame, not the
    /// caller's: see `ports::boxed`).
    #[inline(never)]
    pub(crate) fn pop(&self) -> Option<Box<T>> {
        self.samples.borrow_mut().pop_front().map(Box::new)
    }
}

impl<T: Payload> Inbox for MemoryQueue<T> {
    fn deliver(&self, sample: &dyn Any) {
        if let Some(s) = sample.downcast_ref::<T>() {
            let mut q = self.samples.borrow_mut();
            // Safe overflow, as iceoryx2's: the oldest sample goes.
            if q.len() == self.capacity {
                q.pop_front();
            }
            q.push_back(*s);
        }
    }
}

#[derive(Default)]
struct TopicState {
    history: VecDeque<Rc<dyn Any>>,
    history_len: usize,
    inboxes: Vec<(bool, Weak<dyn Inbox>)>,
    /// Every sample published, for [`MemoryBus::take`].
    log: Vec<Rc<dyn Any>>,
}

#[derive(Default)]
struct BusState {
    topics: HashMap<&'static str, TopicState>,
    woken: Cell<bool>,
    /// What stages declared reading, in order.
    declared: Vec<(&'static str, Read)>,
    /// What publishers were made for, in order.
    written: Vec<&'static str>,
}

/// The in-memory transport: every port it makes shares its topics.
#[derive(Clone)]
pub struct MemoryBus {
    clock: ClockMode,
    state: Rc<RefCell<BusState>>,
    counters: Rc<Counters>,
}

impl std::fmt::Debug for MemoryBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MemoryBus")
            .field("clock", &self.clock)
            .finish_non_exhaustive()
    }
}

/// The sending end of an in-memory publisher.
#[derive(Clone)]
pub(crate) struct MemoryOutbox {
    bus: MemoryBus,
    name: &'static str,
    history: usize,
}

impl MemoryOutbox {
    /// Delivers `sample` to every subscriber of the topic, keeps it as
    /// history and in the log, and notes a wake-up if a waking subscriber got it.
    ///
    /// Boxed, and in a frame of its own, so that the shared-memory path
    /// beside it never holds a `T` on the stack.
    #[inline(never)]
    pub(crate) fn send<T: Payload>(&self, sample: Box<T>) -> usize {
        let state = self.bus.state.borrow();
        let mut delivered = 0;
        let mut woke = false;
        if let Some(t) = state.topics.get(self.name) {
            for (wakes, inbox) in &t.inboxes {
                if let Some(inbox) = inbox.upgrade() {
                    inbox.deliver(&*sample);
                    delivered += 1;
                    woke |= *wakes;
                }
            }
        }
        if woke {
            state.woken.set(true);
        }
        drop(state);
        let mut state = self.bus.state.borrow_mut();
        let t = state.topics.entry(self.name).or_default();
        t.history_len = t.history_len.max(self.history);
        let kept: Rc<dyn Any> = Rc::<T>::from(sample);
        t.history.push_back(Rc::clone(&kept));
        while t.history.len() > t.history_len {
            t.history.pop_front();
        }
        t.log.push(kept);
        delivered
    }
}

impl MemoryBus {
    /// What the stages built on this bus declared: the services they read
    /// and how ([`Wiring::declare`]), and those they made publishers for,
    /// each in order. A stage's test compares them with its spec in the
    /// ring ([`pico_ipc_types::ring`]).
    pub fn declared(&self) -> (Vec<(&'static str, Read)>, Vec<&'static str>) {
        let s = self.state.borrow();
        (s.declared.clone(), s.written.clone())
    }

    /// Whether the stages built on this bus declared exactly what the ring's
    /// spec `name` says ([`pico_ipc_types::ring::Spec::compare`]).
    pub fn matches_spec(&self, name: &str) -> Result<(), String> {
        let spec = pico_ipc_types::ring::named(name)
            .ok_or_else(|| format!("the ring has no spec {name:?}"))?;
        let (read, written) = self.declared();
        spec.compare(&read, &written)
    }

    /// An empty bus for a set in `clock` mode.
    pub fn new(clock: ClockMode) -> Self {
        Self {
            clock,
            state: Rc::default(),
            counters: Rc::default(),
        }
    }

    fn inbox<T: Payload>(&self, topic: &Topic<T>, wakes: bool) -> Rc<MemoryQueue<T>> {
        let queue = Rc::new(MemoryQueue {
            samples: RefCell::new(VecDeque::new()),
            capacity: topic.buffer.max(1),
        });
        let mut state = self.state.borrow_mut();
        let t = state.topics.entry(topic.name).or_default();
        // A late subscriber gets the topic's history, as in iceoryx2.
        for s in t.history.iter().rev().take(topic.history).rev() {
            queue.deliver(s.as_ref());
        }
        // The bus holds the queue only weakly; the subscriber owns it.
        let erased: Rc<dyn Inbox> = queue.clone();
        t.inboxes.push((wakes, Rc::downgrade(&erased)));
        queue
    }

    fn outbox<T: Payload>(&self, topic: &Topic<T>) -> MemoryOutbox {
        MemoryOutbox {
            bus: self.clone(),
            name: topic.name,
            history: topic.history,
        }
    }

    /// Publishes `sample` on `topic` as another stage would: its header's
    /// `seq`, `source` and `pid` are stamped, `tick` and `stamp_ns` kept.
    pub fn publish<T: Payload>(&self, topic: &Topic<T>, sample: T) -> Result<(), HarnessError> {
        let mut p = Publisher::in_memory(
            topic,
            pico_ipc_types::topics::roles::OTHER,
            self.outbox(topic),
            Rc::clone(&self.counters),
        );
        p.publish(sample).map(|_| ())
    }

    /// Every sample published on `topic` since the last `take` of it, in order.
    pub fn take<T: Payload>(&self, topic: &Topic<T>) -> Vec<T> {
        let mut state = self.state.borrow_mut();
        let Some(t) = state.topics.get_mut(topic.name) else {
            return Vec::new();
        };
        t.log
            .drain(..)
            .filter_map(|s| s.downcast_ref::<T>().copied())
            .collect()
    }

    /// Whether a sample reached a waking subscriber since the last call: what
    /// would have woken a stage's process.
    pub fn take_woken(&self) -> bool {
        self.state.borrow().woken.replace(false)
    }
}

impl Wiring for MemoryBus {
    fn clock(&self) -> ClockMode {
        self.clock
    }

    fn subscribe<T: Payload>(&mut self, topic: &Topic<T>) -> Result<Subscriber<T>, HarnessError> {
        let queue = self.inbox(topic, topic.wakes);
        Ok(Subscriber::in_memory(
            topic,
            queue,
            Rc::clone(&self.counters),
        ))
    }

    fn subscribe_quiet<T: Payload>(
        &mut self,
        topic: &Topic<T>,
    ) -> Result<Subscriber<T>, HarnessError> {
        let queue = self.inbox(topic, false);
        Ok(Subscriber::in_memory(
            topic,
            queue,
            Rc::clone(&self.counters),
        ))
    }

    fn publisher<T: Payload>(&mut self, topic: &Topic<T>) -> Result<Publisher<T>, HarnessError> {
        self.state.borrow_mut().written.push(topic.name);
        Ok(Publisher::in_memory(
            topic,
            pico_ipc_types::topics::roles::OTHER,
            self.outbox(topic),
            Rc::clone(&self.counters),
        ))
    }

    fn declare(&mut self, topic: &'static str, read: Read) -> Result<(), HarnessError> {
        self.state.borrow_mut().declared.push((topic, read));
        Ok(())
    }
}
