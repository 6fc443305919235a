//! Stages declared: a pipeline stage states its inputs once, and the
//! [`Stage`] does the gating, the ordering and the buffering of backward
//! edges, in lockstep and in real time alike.
//!
//! A stage has one **trigger**, whose samples start its ticks, and any number
//! of other inputs, each with a policy:
//!
//! | declaration | the stage's tick k reads | holds tick k back until |
//! |---|---|---|
//! | [`Stage::latest`] | the newest sample (that of tick k, in lockstep) | a sample of tick k or later is in |
//! | [`Stage::in_order`] | every sample, in order, up to or before k | with [`Need::OfTick`]: a sample of tick k or later is in |
//! | [`Stage::previous`] | the newest sample of a tick before k, of the last `depth` | with [`Need::OfTickBefore`]: one of tick k−1 or later is in |
//! | [`Stage::queue`] | every sample that came, once | never |
//! | [`Stage::stamped`] | the samples stamped k − `delay` or before, once | never |
//!
//! An input either wakes the stage's process ([`Wake::Wakes`]) or is read
//! when another one does ([`Wake::Quiet`]): quiet is for an input that, in
//! lockstep, is always in before the one that wakes the stage.
//!
//! In lockstep a tick is handled once every gating input has reached it; in
//! real time once every gating input has said anything, with the newest
//! values. A tick is handled once: a repeated or older trigger tick (a
//! restarted upstream) is skipped. The other inputs are read *after* the
//! trigger sample is taken, so that whatever was published before the
//! trigger's sample is in by then, however late the wake-up ran.
//!
//! ```
//! use pico_harness::stage::{Stage, Wake};
//! use pico_harness::{ClockMode, MemoryBus};
//! use pico_ipc_types::{Header, Odometry, RawScan, topics};
//! # fn main() -> Result<(), pico_harness::HarnessError> {
//! let mut bus = MemoryBus::new(ClockMode::Lockstep);
//! let mut stage = Stage::newest(&mut bus, &topics::SCAN)?;
//! let odometry = stage.latest(&mut bus, &topics::ODOMETRY, Wake::Quiet)?;
//! let mut scan: RawScan = zerocopy::FromZeros::new_zeroed();
//! scan.header = Header::at(3, 0);
//! bus.publish(&topics::SCAN, scan)?;
//! // Tick 3 waits for the odometry of tick 3.
//! assert!(stage.next_tick()?.is_none());
//! let mut o: Odometry = zerocopy::FromZeros::new_zeroed();
//! o.header = Header::at(3, 0);
//! bus.publish(&topics::ODOMETRY, o)?;
//! let (tick, _scan) = stage.next_tick()?.expect("tick 3 is ready");
//! assert_eq!((tick, odometry.get().map(|o| o.header.tick)), (3, Some(3)));
//! # Ok(())
//! # }
//! ```

use crate::lockstep::{Previous as PreviousBuffer, StampedInbox, TickGate};
use crate::{ClockMode, HarnessError, Payload, Received, Subscriber, Topic, Wiring};
use pico_ipc_types::ring::Read;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

/// Whether an input's samples wake the stage's process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// A sample wakes the process.
    Wakes,
    /// Read when another input wakes it.
    Quiet,
}

/// What an input must have delivered before the stage handles tick k.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// A sample of tick k (or later).
    OfTick,
    /// A sample of tick k − 1 (or later): a backward edge.
    OfTickBefore,
    /// Nothing: the input never holds a tick back.
    Nothing,
}

/// Which of the trigger's samples start ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Take {
    /// Every sample, in order (a stage that must answer every tick).
    Every,
    /// The newest only (a stage that serves the present).
    Newest,
}

type Keep<T> = Box<dyn FnMut(&T) -> bool>;

/// A declared input, as the stage drives it.
trait Polled {
    /// Takes in what arrived; `handled` is the stage's last tick.
    fn poll(&self, handled: Option<u64>) -> Result<(), HarnessError>;
    /// The tick this input is ready for, if it gates (`Some(None)`: not yet).
    fn gate(&self) -> Option<Option<u64>>;
}

fn subscribe<T: Payload, W: Wiring>(
    w: &mut W,
    topic: &Topic<T>,
    wake: Wake,
    read: Read,
) -> Result<Subscriber<T>, HarnessError> {
    w.declare(topic.name, read)?;
    match wake {
        Wake::Wakes => w.subscribe(topic),
        Wake::Quiet => w.subscribe_quiet(topic),
    }
}

/// A stage: its trigger, its declared inputs and the ticks it has handled.
pub struct Stage<T: Payload> {
    clock: ClockMode,
    trigger: Subscriber<T>,
    take: Take,
    keep: Option<Keep<T>>,
    pending: Option<Received<T>>,
    gate: TickGate,
    inputs: Vec<Rc<dyn Polled>>,
    /// The gating inputs' ticks, refilled on every call of `next_tick`.
    synced: Vec<Option<u64>>,
}

impl<T: Payload> std::fmt::Debug for Stage<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stage")
            .field("trigger", &self.trigger.topic().name)
            .field("last", &self.gate.last())
            .field("inputs", &self.inputs.len())
            .finish_non_exhaustive()
    }
}

impl<T: Payload> Stage<T> {
    fn new<W: Wiring>(w: &mut W, topic: &Topic<T>, take: Take) -> Result<Self, HarnessError> {
        Ok(Self {
            clock: w.clock(),
            trigger: subscribe(w, topic, Wake::Wakes, Read::Trigger)?,
            take,
            keep: None,
            pending: None,
            gate: TickGate::new(),
            inputs: Vec::new(),
            synced: Vec::new(),
        })
    }

    /// A stage whose ticks are started by every sample of `topic`, in order.
    pub fn every<W: Wiring>(w: &mut W, topic: &Topic<T>) -> Result<Self, HarnessError> {
        Self::new(w, topic, Take::Every)
    }

    /// A stage whose ticks are started by the newest sample of `topic`.
    pub fn newest<W: Wiring>(w: &mut W, topic: &Topic<T>) -> Result<Self, HarnessError> {
        Self::new(w, topic, Take::Newest)
    }

    /// Only trigger samples `keep` accepts start ticks (e.g. the poses of the
    /// localiser generation followed).
    #[must_use]
    pub fn keeping(mut self, keep: impl FnMut(&T) -> bool + 'static) -> Self {
        self.keep = Some(Box::new(keep));
        self
    }

    /// The last tick handled.
    pub fn last(&self) -> Option<u64> {
        self.gate.last()
    }

    fn add<S: Polled + 'static>(&mut self, state: S) -> Rc<S> {
        let state = Rc::new(state);
        self.inputs.push(Rc::clone(&state) as Rc<dyn Polled>);
        state
    }

    /// Declares an input read as its newest sample, needed of the same tick.
    pub fn latest<U: Payload, W: Wiring>(
        &mut self,
        w: &mut W,
        topic: &Topic<U>,
        wake: Wake,
    ) -> Result<Latest<U>, HarnessError> {
        self.latest_keeping(w, topic, wake, |_| true)
    }

    /// [`Stage::latest`], taking only the samples `keep` accepts.
    pub fn latest_keeping<U: Payload, W: Wiring>(
        &mut self,
        w: &mut W,
        topic: &Topic<U>,
        wake: Wake,
        keep: impl FnMut(&U) -> bool + 'static,
    ) -> Result<Latest<U>, HarnessError> {
        let sub = subscribe(w, topic, wake, Read::Latest)?;
        Ok(Latest(self.add(RefCell::new(LatestState {
            sub,
            keep: Box::new(keep),
        }))))
    }

    /// Declares an input of which every sample is used, in order.
    pub fn in_order<U: Payload, W: Wiring>(
        &mut self,
        w: &mut W,
        topic: &Topic<U>,
        need: Need,
    ) -> Result<InOrder<U>, HarnessError> {
        let read = match need {
            Need::OfTick => Read::InOrder,
            Need::OfTickBefore | Need::Nothing => Read::Following,
        };
        let sub = subscribe(w, topic, Wake::Quiet, read)?;
        Ok(InOrder(self.add(RefCell::new(InOrderState {
            sub,
            need,
            buffered: VecDeque::new(),
            newest: None,
        }))))
    }

    /// Declares a backward edge: tick k reads the newest sample of a tick
    /// before k, of the last `depth` kept.
    pub fn previous<U: Payload, W: Wiring>(
        &mut self,
        w: &mut W,
        topic: &Topic<U>,
        depth: usize,
        wake: Wake,
        need: Need,
    ) -> Result<Previous<U>, HarnessError> {
        let sub = subscribe(w, topic, wake, Read::Previous)?;
        let state = self.add(RefCell::new(PreviousState {
            sub,
            need,
            recent: PreviousBuffer::new(depth),
        }));
        Ok(Previous(state, self.clock))
    }

    /// Declares a quiet input whose samples are each taken once, whenever
    /// they came (re-seeds, a live pose to start from).
    pub fn queue<U: Payload, W: Wiring>(
        &mut self,
        w: &mut W,
        topic: &Topic<U>,
    ) -> Result<Queue<U>, HarnessError> {
        let sub = subscribe(w, topic, Wake::Quiet, Read::Queue)?;
        Ok(Queue(self.add(RefCell::new(QueueState {
            sub,
            queued: VecDeque::new(),
        }))))
    }

    /// Declares a quiet input from beside the ring (the supervisor's
    /// alerts): a sample stamped tick s acts at tick s + `delay`, whenever it
    /// came; one that comes later acts at once and is logged.
    pub fn stamped<U: Payload, W: Wiring>(
        &mut self,
        w: &mut W,
        topic: &Topic<U>,
        delay: u64,
    ) -> Result<Stamped<U>, HarnessError> {
        let sub = subscribe(w, topic, Wake::Quiet, Read::Stamped)?;
        Ok(Stamped(self.add(RefCell::new(StampedState {
            sub,
            inbox: StampedInbox::new(delay),
        }))))
    }

    /// Takes the next trigger sample into `pending`, if there is none.
    fn pull(&mut self) -> Result<(), HarnessError> {
        let keep = &mut self.keep;
        let mut accept = |s: &T| keep.as_mut().is_none_or(|k| k(s));
        match self.take {
            Take::Every => {
                while self.pending.is_none() {
                    let Some(s) = self.trigger.receive()? else {
                        break;
                    };
                    if accept(&s) {
                        self.pending = Some(s);
                    }
                }
            }
            Take::Newest => {
                if self.trigger.refresh_with(&mut accept)? {
                    self.pending = self.trigger.latest_view();
                }
            }
        }
        Ok(())
    }

    /// The next tick to handle and its trigger sample, or `None` until more
    /// comes in. Call it until `None` on every wake-up.
    pub fn next_tick(&mut self) -> Result<Option<(u64, Received<T>)>, HarnessError> {
        loop {
            self.pull()?;
            // After the trigger: what was sent before its sample is in now.
            for input in &self.inputs {
                input.poll(self.gate.last())?;
            }
            let Some(tick) = self.pending.as_ref().map(|s| s.header().tick) else {
                return Ok(None);
            };
            if self.gate.last().is_some_and(|last| tick <= last) {
                self.pending = None;
                continue;
            }
            self.synced.clear();
            self.synced
                .extend(self.inputs.iter().filter_map(|i| i.gate()));
            if self
                .gate
                .ready(self.clock, Some(tick), &self.synced)
                .is_none()
            {
                return Ok(None);
            }
            return Ok(self.pending.take().map(|s| (tick, s)));
        }
    }
}

struct LatestState<U: Payload> {
    sub: Subscriber<U>,
    keep: Keep<U>,
}

impl<U: Payload> Polled for RefCell<LatestState<U>> {
    fn poll(&self, _: Option<u64>) -> Result<(), HarnessError> {
        let s = &mut *self.borrow_mut();
        s.sub.refresh_with(&mut s.keep).map(|_| ())
    }

    fn gate(&self) -> Option<Option<u64>> {
        Some(self.borrow().sub.latest().map(|s| s.header().tick))
    }
}

/// An input read as its newest sample ([`Stage::latest`]).
pub struct Latest<U: Payload>(Rc<RefCell<LatestState<U>>>);

impl<U: Payload> Latest<U> {
    /// The newest sample, where it lies; for a tick the stage handed out, of
    /// that tick in lockstep (`None` only before anything came).
    pub fn get(&self) -> Option<Received<U>> {
        self.0.borrow().sub.latest_view()
    }
}

struct InOrderState<U: Payload> {
    sub: Subscriber<U>,
    need: Need,
    buffered: VecDeque<U>,
    newest: Option<u64>,
}

impl<U: Payload> Polled for RefCell<InOrderState<U>> {
    fn poll(&self, _: Option<u64>) -> Result<(), HarnessError> {
        let s = &mut *self.borrow_mut();
        while let Some(r) = s.sub.receive()? {
            s.newest = Some(r.header().tick);
            s.buffered.push_back(*r);
        }
        Ok(())
    }

    fn gate(&self) -> Option<Option<u64>> {
        let s = self.borrow();
        match s.need {
            Need::OfTick => Some(s.newest),
            Need::OfTickBefore => Some(s.newest.map(|t| t + 1)),
            Need::Nothing => None,
        }
    }
}

/// An input of which every sample is used, in order ([`Stage::in_order`]).
pub struct InOrder<U: Payload>(Rc<RefCell<InOrderState<U>>>);

impl<U: Payload> InOrder<U> {
    /// The next sample of tick `tick` or before, taken out.
    pub fn next_up_to(&self, tick: u64) -> Option<U> {
        let mut s = self.0.borrow_mut();
        if s.buffered.front()?.header().tick <= tick {
            s.buffered.pop_front()
        } else {
            None
        }
    }

    /// The next sample of a tick before `tick`, taken out.
    pub fn next_before(&self, tick: u64) -> Option<U> {
        self.next_up_to(tick.checked_sub(1)?)
    }
}

struct PreviousState<U: Payload> {
    sub: Subscriber<U>,
    need: Need,
    recent: PreviousBuffer<U>,
}

impl<U: Payload> Polled for RefCell<PreviousState<U>> {
    fn poll(&self, _: Option<u64>) -> Result<(), HarnessError> {
        let s = &mut *self.borrow_mut();
        while let Some(r) = s.sub.receive()? {
            s.recent.push(*r);
        }
        Ok(())
    }

    fn gate(&self) -> Option<Option<u64>> {
        let s = self.borrow();
        match s.need {
            // `ready_for` is the newest sample's tick + 1.
            Need::OfTick => Some(s.recent.ready_for().map(|t| t - 1)),
            Need::OfTickBefore => Some(s.recent.ready_for()),
            Need::Nothing => None,
        }
    }
}

/// A backward edge ([`Stage::previous`]).
pub struct Previous<U: Payload>(Rc<RefCell<PreviousState<U>>>, ClockMode);

impl<U: Payload> Previous<U> {
    /// The sample tick `tick` reads: the newest of a tick before it; in real
    /// time, when there is none, the newest there is.
    pub fn for_tick(&self, tick: u64) -> Option<U> {
        self.0.borrow().recent.for_tick(self.1, tick).copied()
    }
}

struct QueueState<U: Payload> {
    sub: Subscriber<U>,
    queued: VecDeque<U>,
}

impl<U: Payload> Polled for RefCell<QueueState<U>> {
    fn poll(&self, _: Option<u64>) -> Result<(), HarnessError> {
        let s = &mut *self.borrow_mut();
        while let Some(r) = s.sub.receive()? {
            s.queued.push_back(*r);
        }
        Ok(())
    }

    fn gate(&self) -> Option<Option<u64>> {
        None
    }
}

/// An input whose samples are each taken once ([`Stage::queue`]).
pub struct Queue<U: Payload>(Rc<RefCell<QueueState<U>>>);

impl<U: Payload> Queue<U> {
    /// The oldest sample not yet taken.
    pub fn next(&self) -> Option<U> {
        self.0.borrow_mut().queued.pop_front()
    }
}

struct StampedState<U: Payload> {
    sub: Subscriber<U>,
    inbox: StampedInbox<U>,
}

impl<U: Payload> Polled for RefCell<StampedState<U>> {
    fn poll(&self, handled: Option<u64>) -> Result<(), HarnessError> {
        let s = &mut *self.borrow_mut();
        while let Some(r) = s.sub.receive()? {
            let late = s.inbox.late();
            let stamp = r.header().tick;
            s.inbox.push(stamp, handled, *r);
            if s.inbox.late() > late {
                tracing::warn!(
                    topic = s.sub.topic().name,
                    tick = stamp,
                    "an input came after the tick it was due at: it acts now"
                );
            }
        }
        Ok(())
    }

    fn gate(&self) -> Option<Option<u64>> {
        None
    }
}

/// An input acting at its stamp plus a delay ([`Stage::stamped`]).
pub struct Stamped<U: Payload>(Rc<RefCell<StampedState<U>>>);

impl<U: Payload> Stamped<U> {
    /// The samples due at `tick`, in the order they came, taken out.
    pub fn due(&self, tick: u64) -> Vec<U> {
        self.0.borrow_mut().inbox.due(tick)
    }
}

#[cfg(test)]
#[path = "stage_tests.rs"]
mod tests;
