//! The sensors service: three LDRs, three IR proximity sensors and two bumpers, sampled at the
//! sensor rate (20 Hz by default) and published as `SensorSample`s.
//!
//! Back-end `sim`: the arena publishes the noiseless `WorldState` at each sample time and
//! [`arena::SensorSim`] adds the seeded sensor noise, exactly as in the in-process rig.
//! With `[run] group_recovery` it writes its part of each group checkpoint (the sampler and
//! its noise stream) before the first world state after the barrier
//! ([`service::checkpoint`]), and starts from it on `--resume`.
//!
//! Back-end `serial` ([`serial`]): the sensor board's framed lines over a serial port
//! (docs/hardware.md), in real time; samples carry the same fields, stamped with the
//! machine's monotonic clock.
//!
//! Back-end `replay` ([`replay`]): the samples of a recording (`lcsbot record`), in lockstep
//! with the learner or at their recorded pace (`rec::replay`).

pub mod replay;
pub mod serial;

use anyhow::Result;
#[cfg(feature = "sim")]
use arena::SensorSim;
#[cfg(feature = "sim")]
use msgs::topics;
#[cfg(feature = "sim")]
use service::checkpoint;
#[cfg(feature = "sim")]
use service::lockstep::{announce, participant_id, RunSpec, READY};
use service::{Context, Shutdown};
#[cfg(feature = "sim")]
use std::time::Duration;
#[cfg(feature = "sim")]
use tracing::info;

/// Runs the sampler of the process's back-end until a stop is requested.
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
    let (mut sim, mut n) = match checkpoint::restore::<(SensorSim, u64)>(ctx)? {
        Some((_, state)) => state,
        None => (SensorSim::new(spec.cfg.sim.sensors.clone(), spec.seed), 0),
    };
    let mut world = local.subscriber(topics::WORLD_STATE)?;
    let mut clock = local.subscriber(topics::CLOCK)?;
    let mut samples = local.publisher(topics::SENSORS)?;
    let mut acks = local.publisher(topics::ack(ctx.name()))?;
    // Group checkpoints: the cut is before the first world state after a barrier.
    let mut cut = checkpoint::Cut::of(ctx, &spec);
    let mut trial = if cut.is_some() { Some(local.subscriber(topics::TRIAL)?) } else { None };
    let me = participant_id(ctx, ctx.name());
    announce(&mut acks, &mut clock, (me, READY), stop, || Ok(false))?;
    while !stop.requested() {
        while clock.try_recv()?.is_some() {}
        if let Some(w) = service::recv(&mut world, Duration::from_millis(100))? {
            if let (Some(cut), Some(trial)) = (cut.as_mut(), trial.as_mut()) {
                cut.before(trial, w.header.stamp_ns, || (&sim, n))?;
            }
            samples.send(&sim.sample_state(&w))?;
            n += 1;
        }
    }
    info!(samples = n, rx = ?world.stats(), "sensors stopped");
    Ok(())
}
