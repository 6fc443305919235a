//! Supervision figures: crash-to-first-sample of the replacement, and the
//! supervisor's own CPU while it watches an idle set.
//!
//! `cargo build --release --bins && cargo bench -p pico-supervisor --bench supervision`
//! (binaries from `PICO_BIN_DIR`, default `target/release`).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
#![allow(clippy::disallowed_methods)] // a bench measures the wall clock on purpose

use pico_harness::{Flow, Node, NodeArgs};
use pico_ipc_types::topics;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn bin_dir() -> PathBuf {
    std::env::var_os("PICO_BIN_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("target/release"))
}

fn up(set: &str, instance: &str) -> Child {
    Command::new(bin_dir().join("pico"))
        .args([
            "--config-dir",
            workspace().join("config").to_str().unwrap(),
            "up",
            set,
            "--instance",
            instance,
        ])
        .env("PICO_LOG", "error")
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

fn stop(mut child: Child, instance: &str) {
    let _ = Command::new(bin_dir().join("pico"))
        .args(["stop", "--instance", instance])
        .stdout(Stdio::null())
        .status();
    let _ = child.wait();
}

fn cpu_ticks(pid: u32) -> u64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of stat; here (after the name) 12 and 13.
    f.get(11).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0)
        + f.get(12).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0)
}

fn recovery(backoff_ms: u64, kills: usize) -> Vec<f64> {
    let dir = std::env::temp_dir().join(format!("pico-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let set = dir.join(format!("talker-{backoff_ms}.toml"));
    // A short intensity window: every kill is the first restart in its window,
    // so the delay is the initial backoff, not a grown one.
    std::fs::write(
        &set,
        format!("name = \"talker\"\n[supervision]\nintensity = 1000\nintensity-period-s = 0.1\nbackoff-initial-ms = {backoff_ms}\n[[worker]]\nname = \"talker\"\nbinary = \"pico-probe\"\nargs = [\"talk\", \"--rate-hz\", \"1000\"]\n"),
    )
    .unwrap();
    let instance = format!("bench-sv-{}-{backoff_ms}", std::process::id());
    let sup = up(set.to_str().unwrap(), &instance);
    let mut node = Node::new(&NodeArgs::for_tests(&instance, "bench"), 0).unwrap();
    let mut scans = node.subscribe(&topics::SCAN).unwrap();
    let mut lat = Vec::new();
    let mut current: Option<u32> = None;
    let mut killed: Option<(u32, Instant)> = None;
    let mut settle_until = Instant::now() + Duration::from_millis(500);
    node.run(|wake| {
        while let Some(s) = scans.receive()? {
            let pid = s.header.pid;
            if let Some((old, t0)) = killed
                && pid != old
            {
                lat.push(t0.elapsed().as_secs_f64() * 1e3);
                killed = None;
                settle_until = wake.now + Duration::from_millis(200);
            }
            current = Some(pid);
        }
        if killed.is_none() && wake.now >= settle_until {
            if lat.len() >= kills {
                return Ok(Flow::Stop);
            }
            if let Some(pid) = current {
                unsafe { libc::kill(pid as i32, libc::SIGKILL) };
                killed = Some((pid, Instant::now()));
            }
        }
        Ok::<_, pico_harness::HarnessError>(Flow::WaitAtMost(Duration::from_millis(5)))
    })
    .unwrap();
    drop(scans);
    drop(node);
    stop(sup, &instance);
    lat
}

fn pct(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    println!("## crash → first sample of the replacement (SIGKILL of a 1 kHz talker)");
    println!("| initial backoff | kills | median ms | p99 ms | max ms |");
    println!("|---|---|---|---|---|");
    for backoff in [20, 0] {
        let lat = recovery(backoff, pico_harness::bench_size(100, 10));
        println!(
            "| {backoff} ms | {} | {:.1} | {:.1} | {:.1} |",
            lat.len(),
            pct(&lat, 0.5),
            pct(&lat, 0.99),
            pct(&lat, 1.0)
        );
    }
    println!();
    println!("## CPU while watching an idle set (`spin`, real time, 30 Hz)");
    let instance = format!("bench-idle-{}", std::process::id());
    let sup = up("spin", &instance);
    std::thread::sleep(Duration::from_secs(2));
    let hz = 100.0; // USER_HZ on Linux
    let children: Vec<u32> =
        std::fs::read_to_string(format!("/proc/{}/task/{}/children", sup.id(), sup.id()))
            .unwrap_or_default()
            .split_whitespace()
            .filter_map(|p| p.parse().ok())
            .collect();
    let window = pico_harness::bench_size(20.0, 3.0);
    let before: Vec<u64> = std::iter::once(sup.id())
        .chain(children.iter().copied())
        .map(cpu_ticks)
        .collect();
    std::thread::sleep(Duration::from_secs_f64(window));
    let after: Vec<u64> = std::iter::once(sup.id())
        .chain(children.iter().copied())
        .map(cpu_ticks)
        .collect();
    println!("| process | CPU over {window:.0} s | % of a core |");
    println!("|---|---|---|");
    for (i, name) in std::iter::once("pico (supervisor)".to_owned())
        .chain(children.iter().map(|p| format!("worker pid {p}")))
        .enumerate()
    {
        let secs = (after[i] - before[i]) as f64 / hz;
        println!("| {name} | {secs:.2} s | {:.2} % |", secs / window * 100.0);
    }
    stop(sup, &instance);
}
