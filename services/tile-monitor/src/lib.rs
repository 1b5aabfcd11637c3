//! The tile-monitor service: which monitored floor tile the robot is on.
//!
//! Back-end `sim`: [`arena::TileMonitorSim`] polls the three simulated power supplies in
//! turn from the arena's poses, with the polling latency of arena.md, and publishes a
//! `TileReport` whenever its belief is due. In the lockstep protocol it acknowledges each
//! `ClockTick` once it has handled every pose up to the tick's stamp, so the learner knows
//! every report stamped at or before a sample has been published.
//!
//! Back-end `serial` ([`serial`]): the real supplies over their serial ports with SCPI,
//! in real time; reports carry the same fields, plus which supplies are stale.
//!
//! Back-end `replay` ([`replay`]): the reports of a recording (`lcsbot record`), following
//! the graph's sensor samples (`rec::replay`).

pub mod replay;
pub mod serial;

use anyhow::Result;
#[cfg(feature = "sim")]
use arena::TileMonitorSim;
#[cfg(feature = "sim")]
use msgs::{topics, LockstepAck};
#[cfg(feature = "sim")]
use service::lockstep::{announce, participant_id, RunSpec, READY};
use service::{Context, Shutdown};
#[cfg(feature = "sim")]
use std::time::Duration;
#[cfg(feature = "sim")]
use tracing::{debug, info};

/// Runs the monitor of the process's back-end until a stop is requested.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    use graph::Backend;
    let backends: &[(Backend, service::BackendRun)] = &[
        #[cfg(feature = "sim")]
        (Backend::Sim, run_sim),
        (Backend::Serial, serial::run),
        (Backend::Replay, replay::run),
    ];
    service::dispatch(ctx, stop, backends)
}

/// The `sim` back-end, in the lockstep protocol of [`service::lockstep`] (cargo feature
/// `sim`, on by default; a hardware-only build, `--no-default-features`, leaves it and
/// the simulator out).
#[cfg(feature = "sim")]
fn run_sim(ctx: &Context, stop: &Shutdown) -> Result<()> {
    // One thread: the single-thread iceoryx2 port flavour (no lock per call).
    let local = ctx.bus.local();
    let spec = RunSpec::load(ctx)?;
    let mut monitor = TileMonitorSim::new(spec.cfg.sim.monitor.clone(), spec.seed);
    let mut poses = local.subscriber(topics::POSE)?;
    let mut clock = local.subscriber(topics::CLOCK)?;
    let mut reports = local.publisher(topics::TILE)?;
    // The end of the run (the monitor may be alone on its machine and must then exit itself).
    let mut trial = local.subscriber(topics::TRIAL)?;
    let mut acks = local.publisher(topics::ack(ctx.name()))?;
    let me = participant_id(ctx, ctx.name());
    let ack = |tick: u64, stamp: u64, covers: u64| LockstepAck::new(me, tick, stamp, covers);
    // Ready until the arena speaks.
    let first = announce(&mut acks, &mut clock, (me, READY), stop, || Ok(false))?;
    let mut last_pose_ns: u64 = 0;
    let mut sent = 0u64;
    let mut pending_tick = first;
    while !stop.requested() {
        let tick = match pending_tick.take() {
            Some(t) => t,
            None => match service::recv(&mut clock, Duration::from_millis(100))? {
                Some(t) => t,
                None => {
                    if rec::replay::run_finished(&mut trial)? {
                        service::run_end::acknowledge_end(&mut acks, me, &mut trial, stop)?;
                        stop.request();
                        break;
                    }
                    // Poses may flow without ticks (realtime arena before a tick): keep up.
                    while let Some(p) = poses.try_recv()? {
                        last_pose_ns = last_pose_ns.max(p.header.stamp_ns);
                        if let Some(r) = monitor.poll(&p) {
                            reports.send(&r)?;
                            sent += 1;
                        }
                    }
                    continue;
                }
            },
        };
        // Handle every pose up to the tick's stamp (they were published before the tick).
        while last_pose_ns < tick.header.stamp_ns && !stop.requested() {
            match service::recv(&mut poses, spec.timeout)? {
                Some(p) => {
                    last_pose_ns = p.header.stamp_ns;
                    if let Some(r) = monitor.poll(&p) {
                        reports.send(&r)?;
                        sent += 1;
                    }
                }
                None => {
                    debug!(tick = tick.tick, "no pose up to the tick's stamp within the timeout");
                    break;
                }
            }
        }
        acks.send(&ack(tick.tick, tick.header.stamp_ns, reports.next_seq()))?;
        if rec::replay::run_finished(&mut trial)? {
            service::run_end::acknowledge_end(&mut acks, me, &mut trial, stop)?;
            stop.request();
            break;
        }
    }
    info!(reports = sent, rx = ?poses.stats(), "tile monitor stopped");
    Ok(())
}
