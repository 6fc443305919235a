//! `pico-probe`, a worker for tests and demos.
//!
//! It talks (publishes raw scans with increasing ticks at a wall-clock rate) or
//! listens (prints each scan it receives). As a fault injector it crashes,
//! hangs or goes mute at a given tick, so the supervisor's crash, hang and
//! stale-output handling can be tested with a real process.

use anyhow::Context;
use pico_harness::{Flow, Node, NodeArgs};
use pico_ipc_types::{BaseCommand, DriveMode, DriveTarget, Header, RawScan, SCAN_BEAMS, topics};
use std::io::Write;
use std::time::{Duration, Instant};

/// A misbehaviour, each at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Abort the process (a crash the supervisor sees as a signal exit).
    Crash(u64),
    /// Stop everything, heartbeats included, forever.
    Hang(u64),
    /// Stop publishing data, keep heartbeating.
    Mute(u64),
}

/// What the probe does.
#[derive(Debug, Clone)]
pub enum Mode {
    /// Publish scans.
    Talk {
        /// Samples per second.
        rate_hz: f64,
        /// Stop after this many.
        count: Option<u64>,
        /// First tick.
        first_tick: u64,
        /// Faults to inject.
        faults: Vec<Fault>,
    },
    /// Answer each scan with a scripted base command of its tick.
    Drive {
        /// Forward velocity.
        vx: f64,
        /// Leftward velocity.
        vy: f64,
        /// Rotation rate.
        wz: f64,
        /// From this tick on, zero.
        stop_at: Option<u64>,
    },
    /// Publish an idle drive target every tick (a mission keeping PICO still).
    Hold,
    /// Print received scans.
    Listen {
        /// Stop after this many.
        count: Option<u64>,
    },
}

/// The probe's configuration.
#[derive(Debug, Clone)]
pub struct ProbeConfig {
    /// Harness options.
    pub node: NodeArgs,
    /// What to do.
    pub mode: Mode,
}

/// A scan whose every range encodes its tick (range = tick mod 10 m), so a
/// listener can check the payload came through whole.
pub fn scan_for_tick(tick: u64) -> RawScan {
    let mut scan = RawScan::new(Header::at(tick, tick * 33_333_333));
    scan.count = SCAN_BEAMS as u32;
    let r = (tick % 1000) as f32 * 0.01;
    scan.ranges_m = [r; SCAN_BEAMS];
    scan
}

/// Runs the probe until its count is reached or it is stopped.
pub fn run(cfg: ProbeConfig) -> anyhow::Result<()> {
    let mut node = Node::new(&cfg.node, topics::roles::OTHER).context("joining the instance")?;
    match cfg.mode {
        Mode::Talk {
            rate_hz,
            count,
            first_tick,
            faults,
        } => talk(&mut node, rate_hz, count, first_tick, &faults),
        Mode::Listen { count } => listen(&mut node, count),
        Mode::Drive {
            vx,
            vy,
            wz,
            stop_at,
        } => drive(&mut node, [vx, vy, wz], stop_at),
        Mode::Hold => hold(&mut node),
    }
}

fn talk(
    node: &mut Node,
    rate_hz: f64,
    count: Option<u64>,
    first_tick: u64,
    faults: &[Fault],
) -> anyhow::Result<()> {
    let mut publisher = node.publisher(&topics::SCAN)?;
    let period = Duration::from_secs_f64(1.0 / rate_hz.max(0.001));
    let mut tick = first_tick;
    let mut sent = 0u64;
    let mut next: Option<Instant> = None;
    let mut muted = false;
    node.run(|wake| {
        let due = *next.get_or_insert(wake.now);
        if wake.now < due {
            return Ok(Flow::WaitAtMost(due - wake.now));
        }
        for fault in faults {
            match *fault {
                Fault::Crash(at) if at == tick => {
                    tracing::warn!(tick, "crashing on request");
                    std::process::abort();
                }
                Fault::Hang(at) if at == tick => {
                    tracing::warn!(tick, "hanging on request");
                    loop {
                        std::thread::sleep(Duration::from_secs(3600));
                    }
                }
                Fault::Mute(at) if at == tick && !muted => {
                    tracing::warn!(tick, "going mute on request");
                    muted = true;
                }
                _ => {}
            }
        }
        if !muted {
            publisher.publish(scan_for_tick(tick))?;
            sent += 1;
        }
        tick += 1;
        next = Some(due + period);
        if count.is_some_and(|c| sent >= c) {
            return Ok(Flow::Stop);
        }
        Ok::<_, anyhow::Error>(Flow::WaitAtMost(period))
    })?;
    Ok(())
}

fn listen(node: &mut Node, count: Option<u64>) -> anyhow::Result<()> {
    let mut scans = node.subscribe(&topics::SCAN)?;
    let mut got = 0u64;
    let mut out = std::io::stdout().lock();
    node.run(|_wake| {
        while let Some(scan) = scans.receive()? {
            let h = scan.header;
            let expected = (h.tick % 1000) as f32 * 0.01;
            let whole = scan.ranges().iter().all(|&r| r == expected);
            writeln!(
                out,
                "tick={} seq={} pid={} beams={} whole={}",
                h.tick,
                h.seq,
                h.pid,
                scan.ranges().len(),
                whole
            )?;
            out.flush()?;
            got += 1;
            if count.is_some_and(|c| got >= c) {
                return Ok(Flow::Stop);
            }
        }
        Ok::<_, anyhow::Error>(Flow::Wait)
    })?;
    Ok(())
}

fn drive(node: &mut Node, v: [f64; 3], stop_at: Option<u64>) -> anyhow::Result<()> {
    let mut scans = node.subscribe(&topics::SCAN)?;
    let mut commands = node.publisher(&topics::BASE_COMMAND)?;
    node.run(|_wake| {
        while let Some(scan) = scans.receive()? {
            let tick = scan.header.tick;
            let moving = stop_at.is_none_or(|s| tick < s);
            let [vx, vy, wz] = if moving { v } else { [0.0; 3] };
            commands.publish(BaseCommand {
                header: scan.header,
                vx_mps: vx,
                vy_mps: vy,
                wz_radps: wz,
            })?;
        }
        Ok::<_, anyhow::Error>(Flow::Wait)
    })?;
    Ok(())
}

/// Stands in for a mission that wants PICO to stand still: an idle drive
/// target for every conditioned scan's tick.
fn hold(node: &mut Node) -> anyhow::Result<()> {
    let mut scans = node.subscribe(&topics::PERCEPTION_SCAN)?;
    let mut targets = node.publisher(&topics::DRIVE_TARGET)?;
    node.run(|_wake| {
        while let Some(scan) = scans.receive()? {
            let mut t = DriveTarget::with_mode(DriveMode::Idle);
            t.header = scan.header;
            targets.publish(t)?;
        }
        Ok::<_, anyhow::Error>(Flow::Wait)
    })?;
    Ok(())
}
