//! A pico node: the process's place in its instance, its ports and its loop.

use crate::ports::{Counters, Payload, Pending};
use crate::{ClockMode, HarnessError, Instance, NodeArgs, Publisher, StopSignal, Subscriber};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2_bb_posix::socket_pair::StreamingSocket;
use pico_ipc_types::ring;
use pico_ipc_types::{Heartbeat, Text, Topic, WorkerHealth, topics};
use std::cell::Cell;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// Why a node's loop woke its process.
#[derive(Debug, Clone, Copy)]
pub struct Wake {
    /// At least one input was notified since the last wake.
    pub inputs: bool,
    /// The wall clock at this wake, for pacing and timeouts only (never robot logic).
    pub now: Instant,
}

/// What the process wants after handling a wake.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Wait for the next input (or the heartbeat period).
    Wait,
    /// Wait for the next input, but wake after at most this long.
    WaitAtMost(Duration),
    /// Leave the loop.
    Stop,
}

/// Why [`Node::run`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The process returned [`Flow::Stop`].
    Finished,
    /// SIGINT or SIGTERM.
    Signal,
    /// The supervising parent died.
    ParentGone,
}

/// A process's node in its instance.
pub struct Node {
    /// Dropped by hand, first, in `Drop` (see there).
    node: std::mem::ManuallyDrop<iceoryx2::node::Node<ipc::Service>>,
    instance: Instance,
    name: String,
    clock: ClockMode,
    role: u32,
    heartbeat_period: Duration,
    /// None for a node that must not publish at all (a tap).
    heartbeat: Option<Publisher<Heartbeat>>,
    listeners: Vec<(String, Listener<ipc::Service>)>,
    /// The waking subscribers' queues, polled by a lockstep wait's spin
    /// (empty unless `spin_allowed`).
    pending: Vec<Rc<dyn Pending>>,
    /// Every publisher's port: on each heartbeat their history is delivered
    /// to subscribers that connected after the last sample was sent.
    outputs: Vec<Rc<dyn iceoryx2::port::update_connections::UpdateConnections>>,
    counters: Rc<Counters>,
    stop: StopSignal,
    /// The receiving ends of [`Node::waker`]s, attached to the wait set,
    /// each with a copy of its sending end: so that a dropped [`Waker`]
    /// never leaves a socket at its end, readable for ever.
    wakers: Vec<(StreamingSocket, StreamingSocket)>,
    health: HealthHandle,
    /// How long a wait first polls its inputs, yielding the CPU between
    /// polls, before it blocks (None: it blocks at once); set by
    /// [`Node::spin_in_lockstep`] from `spin_allowed`.
    spin: Option<Duration>,
    /// `--lockstep-spin-us`, in lockstep only.
    spin_allowed: Option<Duration>,
}

/// Wakes a node's loop from another thread of the process (one that talks to
/// something outside the set, such as a ROS client): [`Node::run`] then calls
/// its `on_wake` with `inputs` set, as for a notified input.
pub struct Waker {
    socket: StreamingSocket,
}

impl Waker {
    /// Wakes the loop (at once, or as soon as it next waits); wakes that
    /// arrive while one is pending merge into one.
    pub fn wake(&self) {
        // A full socket already holds a pending wake.
        let _ = self.socket.try_send(&[1]);
    }
}

impl std::fmt::Debug for Waker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Waker")
    }
}

/// What a node's heartbeats say of its health, settable from inside its
/// loop ([`Node::health`]).
#[derive(Debug, Clone)]
pub struct HealthHandle(Rc<Cell<WorkerHealth>>);

impl HealthHandle {
    /// Says `health` from the next heartbeat on.
    pub fn set(&self, health: WorkerHealth) {
        self.0.set(health);
    }

    /// What the heartbeats say now.
    pub fn get(&self) -> WorkerHealth {
        self.0.get()
    }
}

impl Node {
    /// Joins the instance of `args` as `role` (a `topics::roles` constant),
    /// cleaning up what dead nodes of the instance left behind.
    pub fn new(args: &NodeArgs, role: u32) -> Result<Self, HarnessError> {
        if args.check {
            return Err(HarnessError::Checked);
        }
        let instance = Instance::new(&args.instance)?;
        instance.prepare()?;
        let name = args.worker_name.clone().unwrap_or_else(default_name);
        let stop = StopSignal::install(args.supervisor_pid).map_err(HarnessError::Signals)?;
        crate::logging::quiet_iceoryx2();
        let node_err = |detail: String| HarnessError::Node {
            node: name.clone(),
            detail,
        };
        let node_name = NodeName::new(&name).map_err(|e| node_err(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(instance.config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| node_err(format!("{e:?}")))?;
        // iceoryx2 makes its node-counting segment writable by everyone.
        instance.restrict_memory();
        let cleaned = node.try_cleanup_dead_nodes();
        if cleaned.cleanups > 0 {
            tracing::info!(
                instance = instance.name(),
                cleanups = cleaned.cleanups,
                "removed resources of dead nodes"
            );
        }
        let counters = Rc::new(Counters::default());
        // `--heartbeat-ms 0`: a silent node (a tap publishes nothing, not even beats).
        let heartbeat = if args.heartbeat_ms == 0 {
            None
        } else {
            Some(Publisher::new(
                &node,
                &topics::HEARTBEAT,
                role,
                Rc::new(Counters::default()),
            )?)
        };
        Ok(Self {
            node: std::mem::ManuallyDrop::new(node),
            instance,
            name,
            clock: args.clock,
            role,
            heartbeat_period: args.heartbeat_period(),
            heartbeat,
            listeners: Vec::new(),
            pending: Vec::new(),
            outputs: Vec::new(),
            counters,
            stop,
            wakers: Vec::new(),
            health: HealthHandle(Rc::new(Cell::new(WorkerHealth::Running))),
            spin: None,
            spin_allowed: (args.clock == ClockMode::Lockstep && args.lockstep_spin_us > 0)
                .then(|| Duration::from_micros(args.lockstep_spin_us)),
        })
    }

    /// A [`Waker`] for another thread of this process.
    pub fn waker(&mut self) -> Result<Waker, HarnessError> {
        let (ours, theirs) = StreamingSocket::create_pair()
            .map_err(|e| HarnessError::Wait(format!("a waker's socket pair: {e:?}")))?;
        let kept = theirs
            .duplicate()
            .map_err(|e| HarnessError::Wait(format!("a waker's socket: {e:?}")))?;
        self.wakers.push((ours, kept));
        Ok(Waker { socket: theirs })
    }

    /// The handle that sets what this node's heartbeats say of its health
    /// (`Running` unless set).
    pub fn health(&self) -> HealthHandle {
        self.health.clone()
    }

    /// The instance this node lives in.
    pub fn instance(&self) -> &Instance {
        &self.instance
    }

    /// The worker name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The clock mode of the set.
    pub fn clock(&self) -> ClockMode {
        self.clock
    }

    /// The stop flag, e.g. to request a stop from inside the process.
    pub fn stop_signal(&self) -> &StopSignal {
        &self.stop
    }

    /// A publisher on `topic`, stamping this node's role.
    pub fn publisher<T: Payload>(
        &mut self,
        topic: &Topic<T>,
    ) -> Result<Publisher<T>, HarnessError> {
        if ring::binds(self.role) && !ring::may_write(self.role, topic.name) {
            return Err(self.undeclared("writes", topic.name));
        }
        let publisher = Publisher::new(&self.node, topic, self.role, Rc::clone(&self.counters))?;
        if let Some(port) = publisher.connections() {
            self.outputs.push(port);
        }
        Ok(publisher)
    }

    /// A subscriber on `topic`; for waking topics, [`Node::run`] wakes when it gets data.
    pub fn subscribe<T: Payload>(
        &mut self,
        topic: &Topic<T>,
    ) -> Result<Subscriber<T>, HarnessError> {
        self.subscribe_with_buffer(topic, topic.buffer)
    }

    /// A subscriber on `topic` that never wakes this process: it is read
    /// when another input does. For an input that, in lockstep, is always in
    /// before the input that wakes the stage (published before it, or before
    /// what it was computed from: the odometry the simulator sends before the
    /// tick's scan, the scan a pose was computed from). A tick's wake-ups are
    /// then one per stage, not one per input. Were such an input late after
    /// all, the stage would still handle the tick, on its next wake-up (at
    /// the latest one heartbeat period later).
    pub fn subscribe_quiet<T: Payload>(
        &mut self,
        topic: &Topic<T>,
    ) -> Result<Subscriber<T>, HarnessError> {
        self.may_read(topic.name, None)?;
        let (subscriber, _) = Subscriber::new(
            &self.node,
            &topic.quiet(),
            topic.buffer,
            Rc::clone(&self.counters),
        )?;
        Ok(subscriber)
    }

    /// A subscriber with a queue of `buffer` samples (at most the topic's
    /// `max_buffer`, by default
    /// [`TAP_BUFFER`](pico_ipc_types::topics::TAP_BUFFER)), for taps that must
    /// not lose samples to a fast run.
    pub fn subscribe_with_buffer<T: Payload>(
        &mut self,
        topic: &Topic<T>,
        buffer: usize,
    ) -> Result<Subscriber<T>, HarnessError> {
        self.may_read(topic.name, None)?;
        let (subscriber, listener) =
            Subscriber::new(&self.node, topic, buffer, Rc::clone(&self.counters))?;
        if let Some((listener, pending)) = listener {
            self.listeners.push((topic.name.to_owned(), listener));
            // Kept (and with it the port) only where a wait may spin.
            if self.spin_allowed.is_some() {
                self.pending.push(pending);
            }
        }
        Ok(subscriber)
    }

    /// The underlying iceoryx2 node (for services the harness does not wrap,
    /// such as the supervisor's control service).
    pub fn raw(&self) -> &iceoryx2::node::Node<ipc::Service> {
        &self.node
    }

    /// Runs the process's loop until it returns [`Flow::Stop`], a stop signal
    /// arrives or the supervising parent dies.
    ///
    /// `on_wake` is called once at the start, then after every wake-up: when an
    /// input was notified, when the time it asked for ran out, and at least once
    /// per heartbeat period. Between calls the process blocks in the kernel,
    /// after polling its inputs for a while first if the node spins
    /// ([`Node::spin_in_lockstep`]). Heartbeats are sent on their period
    /// whatever `on_wake` does, as long as it returns.
    #[allow(clippy::disallowed_methods)] // the harness owns the wall clock
    pub fn run<E, F>(&mut self, mut on_wake: F) -> Result<StopReason, E>
    where
        E: From<HarnessError>,
        F: FnMut(Wake) -> Result<Flow, E>,
    {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| HarnessError::Wait(format!("{e:?}")))?;
        // The waitset must outlive the guards; both live in this frame.
        let mut guards = Vec::with_capacity(self.listeners.len());
        for (name, listener) in &self.listeners {
            let guard = waitset
                .attach_notification(listener)
                .map_err(|e| HarnessError::Wait(format!("{name}: {e:?}")))?;
            guards.push(guard);
        }
        let mut waker_guards = Vec::with_capacity(self.wakers.len());
        for (socket, _) in &self.wakers {
            let guard = waitset
                .attach_notification(socket)
                .map_err(|e| HarnessError::Wait(format!("a waker: {e:?}")))?;
            waker_guards.push(guard);
        }
        let listeners = &self.listeners;
        let wakers = &self.wakers;
        let mut next_beat = Instant::now();
        let mut inputs = true; // handle whatever arrived before we attached
        let reason = loop {
            if self.stop.requested() {
                break if self.stop.parent_gone() {
                    StopReason::ParentGone
                } else {
                    StopReason::Signal
                };
            }
            let now = Instant::now();
            if now >= next_beat {
                // Heartbeats are best effort: failing to send one is logged, and
                // the supervisor notices if it persists.
                let health = self.health.get();
                if let Err(e) = beat(&mut self.heartbeat, &self.counters, &self.name, health) {
                    tracing::warn!(error = %e, "heartbeat failed");
                }
                next_beat = now + self.heartbeat_period;
                // A subscriber that connected after a publisher's last sample
                // (a stage started or restarted mid-tick) gets it now, instead
                // of waiting for a next sample that lockstep will not send
                // until this one is answered.
                for port in &self.outputs {
                    let _ = port.update_connections();
                }
            }
            let wait_at_most = match on_wake(Wake { inputs, now })? {
                Flow::Stop => break StopReason::Finished,
                Flow::Wait => None,
                Flow::WaitAtMost(d) => Some(d),
            };
            if self.stop.flagged() {
                continue;
            }
            let now = Instant::now();
            let until_beat = next_beat.saturating_duration_since(now);
            let timeout = wait_at_most.map_or(until_beat, |d| d.min(until_beat));
            inputs = false;
            if let Some(spin) = self.spin {
                let until = now + spin.min(timeout);
                loop {
                    // A sample in a queue is a cheap hint; its notification
                    // (sent just after it) is what counts, so that a sample
                    // the stage left queued does not make the wait spin hot.
                    if self.pending.iter().any(|p| p.pending()) {
                        for (_, listener) in listeners {
                            let _ = listener.try_wait(|_| inputs = true);
                        }
                        if inputs {
                            break;
                        }
                    }
                    if self.stop.flagged() || Instant::now() >= until {
                        break;
                    }
                    std::thread::yield_now();
                }
                if inputs {
                    continue;
                }
            }
            if guards.is_empty() && waker_guards.is_empty() {
                std::thread::sleep(timeout);
                continue;
            }
            let result = waitset.wait_and_process_once_with_timeout(
                |id| {
                    for (guard, (_, listener)) in guards.iter().zip(listeners.iter()) {
                        if id.has_event_from(guard) {
                            // Drain the notifications, else the waitset spins.
                            let _ = listener.try_wait(|_| {});
                            inputs = true;
                        }
                    }
                    for (guard, (socket, _)) in waker_guards.iter().zip(wakers.iter()) {
                        if id.has_event_from(guard) {
                            let mut buf = [0u8; 64];
                            while socket.try_receive(&mut buf).is_ok_and(|n| n > 0) {}
                            inputs = true;
                        }
                    }
                    CallbackProgression::Continue
                },
                timeout,
            );
            // An interrupt (EINTR from SIGINT/SIGTERM) needs no handling here:
            // the stop flag is checked at the top of the loop.
            if let Err(e) = result {
                return Err(HarnessError::Wait(format!("{e:?}")).into());
            }
        };
        drop(guards);
        drop(waker_guards);
        // The last beat tells the supervisor this stop was on purpose.
        let _ = beat(
            &mut self.heartbeat,
            &self.counters,
            &self.name,
            WorkerHealth::Stopping,
        );
        tracing::debug!(worker = %self.name, ?reason, "loop ended");
        Ok(reason)
    }
}

impl crate::Wiring for Node {
    fn clock(&self) -> ClockMode {
        self.clock
    }

    fn subscribe<T: Payload>(&mut self, topic: &Topic<T>) -> Result<Subscriber<T>, HarnessError> {
        Node::subscribe(self, topic)
    }

    fn subscribe_quiet<T: Payload>(
        &mut self,
        topic: &Topic<T>,
    ) -> Result<Subscriber<T>, HarnessError> {
        Node::subscribe_quiet(self, topic)
    }

    fn publisher<T: Payload>(&mut self, topic: &Topic<T>) -> Result<Publisher<T>, HarnessError> {
        Node::publisher(self, topic)
    }

    fn declare(&mut self, topic: &'static str, read: ring::Read) -> Result<(), HarnessError> {
        self.may_read(topic, Some(read))
    }
}

impl Node {
    /// Whether this node's role may read `topic` (as `read`) by the ring.
    fn may_read(&self, topic: &str, read: Option<ring::Read>) -> Result<(), HarnessError> {
        if ring::binds(self.role) && !ring::may_read(self.role, topic, read) {
            let what = read.map_or("reads".to_owned(), |r| format!("reads as {}", r.name()));
            return Err(self.undeclared(&what, topic));
        }
        Ok(())
    }

    fn undeclared(&self, what: &str, topic: &str) -> HarnessError {
        HarnessError::Undeclared {
            role_name: ring::role_name(self.role).to_owned(),
            what: what.to_owned(),
            service: topic.to_owned(),
        }
    }
}

impl Node {
    /// Makes this node's waits poll their inputs for up to
    /// `--lockstep-spin-us`, yielding the CPU between polls, before they
    /// block: for a process on the lockstep ring (a stage, the simulator),
    /// never for one beside it. Nothing changes in real time or without the
    /// option. A [`Waker`]'s wake is seen once the spin ends.
    pub fn spin_in_lockstep(&mut self) {
        self.spin = self.spin_allowed;
    }

    /// Runs a declared stage's `step` ([`crate::stage`]) on every wake-up
    /// until the process is stopped: the loop of a pipeline stage, which
    /// waits for its inputs and handles every tick that is ready.
    pub fn run_stage(
        &mut self,
        mut step: impl FnMut() -> Result<(), HarnessError>,
    ) -> Result<StopReason, HarnessError> {
        self.spin_in_lockstep();
        self.run(|_wake| {
            step()?;
            Ok::<_, HarnessError>(Flow::Wait)
        })
    }
}

fn beat(
    publisher: &mut Option<Publisher<Heartbeat>>,
    counters: &Counters,
    name: &str,
    health: WorkerHealth,
) -> Result<(), HarnessError> {
    let Some(publisher) = publisher else {
        return Ok(());
    };
    let mut hb = Heartbeat {
        name: Text::new(name),
        health_raw: health.raw(),
        rejected: counters.rejected.get(),
        steps: counters.steps.get(),
        published: counters.published.get(),
        ..Default::default()
    };
    hb.header.tick = counters.last_tick.get();
    publisher.publish(hb).map(|_| ())
}

fn default_name() -> String {
    std::env::args()
        .next()
        .and_then(|a| {
            std::path::Path::new(&a)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "pico".to_owned())
}

impl Drop for Node {
    /// Leaves the instance; the last node of an instance to leave (a worker
    /// run on its own, stopped by a signal) also removes what the instance
    /// left in `/dev/shm` and its directory, so that nothing stays behind.
    fn drop(&mut self) {
        self.heartbeat = None;
        self.listeners.clear();
        self.pending.clear();
        self.outputs.clear();
        // SAFETY: `node` is not used after this; it is dropped exactly once,
        // here, before the check below, which must not count this node.
        unsafe { std::mem::ManuallyDrop::drop(&mut self.node) };
        let mut alive = 0usize;
        let listed = iceoryx2::node::Node::<ipc::Service>::list(self.instance.config(), |state| {
            if let NodeState::Alive(_) = state {
                alive += 1;
            }
            CallbackProgression::Continue
        });
        if listed.is_ok()
            && alive == 0
            && let Err(e) = self.instance.remove_leftovers()
        {
            tracing::debug!(
                instance = self.instance.name(),
                "cannot remove the instance's files: {e}"
            );
        }
    }
}
