//! The tile-monitor service: which monitored floor tile the robot is on.
//!
//! Back-end `sim`: [`arena::TileMonitorSim`] polls the three simulated power supplies in
//! turn from the arena's poses, with the polling latency of arena.md, and publishes a
//! `TileReport` whenever its belief is due. In the lockstep protocol it acknowledges each
//! `ClockTick` once it has handled every pose up to the tick's stamp, so the learner knows
//! every report stamped at or before a sample has been published. With `[run]
//! group_recovery` it writes its part of each group checkpoint (the polling state and its
//! stream) before the first pose after the barrier ([`service::checkpoint`]), and starts
//! from it on `--resume`.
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
use service::checkpoint;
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
    let mut m = match checkpoint::restore::<Polling>(ctx)? {
        Some((_, state)) => state,
        None => Polling { sim: TileMonitorSim::new(spec.cfg.sim.monitor.clone(), spec.seed), last_pose_ns: 0, sent: 0 },
    };
    // Group checkpoints: the cut is before the first pose after a barrier.
    let mut cut = checkpoint::Cut::of(ctx, &spec);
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
    let mut pending_tick = first;
    // The run's end, heard on `trial` now or taken there earlier by a cut.
    let finished = |trial: &mut bus::Subscriber<msgs::TrialEvent, bus::Local>, cut: &Option<checkpoint::Cut>| {
        Ok::<_, anyhow::Error>(rec::replay::run_finished(trial)? || cut.as_ref().is_some_and(|c| c.finished()))
    };
    while !stop.requested() {
        let tick = match pending_tick.take() {
            Some(t) => t,
            None => match service::recv(&mut clock, Duration::from_millis(100))? {
                Some(t) => t,
                None => {
                    if finished(&mut trial, &cut)? {
                        service::run_end::acknowledge_end(&mut acks, me, &mut trial, stop)?;
                        stop.request();
                        break;
                    }
                    // Poses may flow without ticks (realtime arena before a tick): keep up.
                    while let Some(p) = poses.try_recv()? {
                        m.on_pose(&p, &mut reports, &mut trial, cut.as_mut())?;
                    }
                    continue;
                }
            },
        };
        // Handle every pose up to the tick's stamp (they were published before the tick).
        while m.last_pose_ns < tick.header.stamp_ns && !stop.requested() {
            match service::recv(&mut poses, spec.timeout)? {
                Some(p) => m.on_pose(&p, &mut reports, &mut trial, cut.as_mut())?,
                None => {
                    debug!(tick = tick.tick, "no pose up to the tick's stamp within the timeout");
                    break;
                }
            }
        }
        acks.send(&ack(tick.tick, tick.header.stamp_ns, reports.next_seq()))?;
        if finished(&mut trial, &cut)? {
            service::run_end::acknowledge_end(&mut acks, me, &mut trial, stop)?;
            stop.request();
            break;
        }
    }
    info!(reports = m.sent, rx = ?poses.stats(), "tile monitor stopped");
    Ok(())
}

/// The simulated monitor's polling and what it has done (its part of a group checkpoint).
#[cfg(feature = "sim")]
#[derive(serde::Serialize, serde::Deserialize)]
struct Polling {
    sim: TileMonitorSim,
    /// The newest pose handled, and the reports sent.
    last_pose_ns: u64,
    sent: u64,
}

#[cfg(feature = "sim")]
impl Polling {
    /// Handles the next pose, after the cut of a barrier due before it.
    fn on_pose(
        &mut self,
        p: &msgs::RobotPose,
        reports: &mut bus::Publisher<msgs::TileReport, bus::Local>,
        trial: &mut bus::Subscriber<msgs::TrialEvent, bus::Local>,
        cut: Option<&mut checkpoint::Cut>,
    ) -> Result<()> {
        if let Some(cut) = cut {
            cut.before(trial, p.header.stamp_ns, || &*self)?;
        }
        self.last_pose_ns = self.last_pose_ns.max(p.header.stamp_ns);
        if let Some(r) = self.sim.poll(p) {
            reports.send(&r)?;
            self.sent += 1;
        }
        Ok(())
    }
}
