//! What the harness's benches share: clocks and percentiles.
#![allow(dead_code)] // each bench uses its own part

fn clock_ns(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(clock, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// `CLOCK_MONOTONIC` in ns: the same clock in every process.
pub fn mono() -> u64 {
    clock_ns(libc::CLOCK_MONOTONIC)
}

/// This thread's CPU time in ns.
pub fn thread_cpu() -> u64 {
    clock_ns(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// The `p` quantile of sorted ns values, in µs.
pub fn percentile(sorted: &[u64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i] as f64 / 1000.0
}

/// The median of a few figures.
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A bench's receiving side: this executable run again as `role`, which
/// prints `ready`, then one latency in ns per line.
pub struct Receiver {
    child: std::process::Child,
    lines: std::io::Lines<std::io::BufReader<std::process::ChildStdout>>,
    instance: String,
    variant: String,
}

impl Receiver {
    /// Starts the receiver of `variant` in `instance`, with `env` besides
    /// `PICO_BENCH_ROLE` and `PICO_BENCH_INSTANCE`, and waits until it is ready.
    pub fn start(variant: &str, instance: &str, env: &[(&str, String)]) -> Self {
        use std::io::BufRead;
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .env("PICO_BENCH_ROLE", variant)
            .env("PICO_BENCH_INSTANCE", instance)
            .envs(env.iter().map(|(k, v)| (k, v)))
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
        assert_eq!(lines.next().unwrap().unwrap(), "ready");
        Self {
            child,
            lines,
            instance: instance.to_owned(),
            variant: variant.to_owned(),
        }
    }

    /// The receiver's latencies after the first `warmup`, sorted; waits for
    /// it to exit and removes the instance's files.
    pub fn latencies(mut self, warmup: usize, samples: usize) -> Vec<u64> {
        let mut lat: Vec<u64> = self
            .lines
            .by_ref()
            .map(|l| l.unwrap().parse::<u64>().unwrap())
            .skip(warmup)
            .collect();
        self.child.wait().unwrap();
        if let Ok(i) = pico_harness::Instance::new(&self.instance) {
            let _ = i.remove_leftovers();
        }
        assert_eq!(lat.len(), samples, "{}: every sample arrived", self.variant);
        lat.sort_unstable();
        lat
    }
}

type RawSubscriber<T> =
    iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, T, ()>;
type RawListener = iceoryx2::port::listener::Listener<iceoryx2::prelude::ipc::Service>;

/// The raw receiver: says `ready`, then blocks on a wait set and prints the
/// latency of each of `total` samples, after handing it to `touch`.
pub fn serve_raw<T: pico_harness::Payload>(
    sub: &RawSubscriber<T>,
    listener: &RawListener,
    total: usize,
    mut touch: impl FnMut(&T),
) {
    use iceoryx2::prelude::*;
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready").unwrap();
    out.flush().unwrap();
    let ws = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let guard = ws.attach_notification(listener).unwrap();
    let mut got = 0;
    while got < total {
        ws.wait_and_process_once(|id| {
            if id.has_event_from(&guard) {
                listener.try_wait(|_| {}).unwrap();
                while let Some(s) = sub.receive().unwrap() {
                    touch(s.payload());
                    writeln!(out, "{}", mono() - s.payload().header().stamp_ns).unwrap();
                    got += 1;
                }
            }
            CallbackProgression::Continue
        })
        .unwrap();
    }
    out.flush().unwrap();
}

/// The harness's receiver on `topic` in `instance`: says `ready`, then runs
/// a node and prints the latency of each of `total` samples, after handing
/// it to `touch`.
pub fn serve_harness<T: pico_harness::Payload>(
    instance: &str,
    topic: &pico_harness::Topic<T>,
    total: usize,
    mut touch: impl FnMut(&T),
) {
    use pico_harness::{Flow, Node, NodeArgs};
    use std::io::Write;
    let mut node = Node::new(&NodeArgs::for_tests(instance, "bench-rx"), 0).unwrap();
    let mut sub = node.subscribe(topic).unwrap();
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready").unwrap();
    out.flush().unwrap();
    let mut got = 0;
    node.run(|_| {
        while let Some(s) = sub.receive()? {
            touch(&s);
            writeln!(out, "{}", mono() - s.header().stamp_ns).unwrap();
            got += 1;
        }
        Ok::<_, pico_harness::HarnessError>(if got >= total { Flow::Stop } else { Flow::Wait })
    })
    .unwrap();
    out.flush().unwrap();
}
