//! Back-end `replay`: the `TileReport`s of a recording (`lcsbot record`), following the
//! graph's sensor samples (`rec::replay` says how a replay graph is built).
//!
//! On each sample stamped `t` it publishes every recorded report stamped at or before `t` not
//! yet published, then acknowledges the sample as the `sim` back-end acknowledges a tick (the
//! group's tick, covering the reports sent so far), so the learner handles the same reports
//! before each sample as in the recorded run, whatever the pace.
use anyhow::Result;
use msgs::{topics, Header, LockstepAck, TileReport};
use rec::replay::{run_finished, ReplaySetup};
use service::lockstep::{participant_id, READY};
use service::{Context, Shutdown};
use std::time::Duration;
use tracing::info;

/// Plays the recording's reports until the run ends or a stop is requested.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    let setup = ReplaySetup::load(ctx)?;
    let recorded: Vec<TileReport> = setup.recording.messages(topics::TILE)?;
    let group_ns = (setup.spec.period_ticks * setup.spec.dt_ns).max(1);
    let local = ctx.bus.local();
    let mut samples = local.subscriber(topics::SENSORS)?;
    let mut trial = local.subscriber(topics::TRIAL)?;
    let mut reports = local.publisher(topics::TILE)?;
    let mut acks = local.publisher(topics::ack(ctx.name()))?;
    let me = participant_id(ctx, ctx.name());
    let ack = |tick: u64, stamp: u64, covers: u64| LockstepAck {
        header: Header::new(0, stamp),
        participant: me,
        _pad: 0,
        tick,
        covers,
    };
    // Ready until the first sample comes.
    let mut next = None;
    while next.is_none() && !stop.requested() {
        acks.send(&ack(READY, 0, 0))?;
        next = service::recv(&mut samples, Duration::from_millis(50))?;
    }
    info!(reports = recorded.len(), "replaying tile reports");
    let mut queue = recorded.iter().peekable();
    while !stop.requested() {
        let s = match next.take() {
            Some(s) => s,
            None => match service::recv(&mut samples, Duration::from_millis(100))? {
                Some(s) => s,
                None => {
                    if run_finished(&mut trial)? {
                        service::run_end::acknowledge_end(&mut acks, me, &mut trial, stop)?;
                        break;
                    }
                    continue;
                }
            },
        };
        let t = s.header.stamp_ns;
        while let Some(r) = queue.next_if(|r| r.header.stamp_ns <= t) {
            reports.send(r)?;
        }
        acks.send(&ack(t / group_ns, t, reports.next_seq()))?;
        if run_finished(&mut trial)? {
            service::run_end::acknowledge_end(&mut acks, me, &mut trial, stop)?;
            break;
        }
    }
    info!(reports = reports.next_seq(), of = recorded.len(), "tile monitor stopped");
    Ok(())
}
