//! Back-end `replay`: the `SensorSample`s of a recording (`lcsbot record`), in lockstep with
//! the learner or at their recorded pace (`rec::replay` says how a replay graph is built).
use anyhow::Result;
use msgs::{topics, SensorSample, TrialEvent, TrialEventKind};
use rec::replay::{run_finished, Pace, Pacer, ReplaySetup};
use service::lockstep::is_ready;
use service::{Context, Shutdown};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How long the processes fed are waited for at the start.
const READY_WITHIN: Duration = Duration::from_secs(60);

/// How long the run's end is waited for after the recording's last sample.
const END_WITHIN: Duration = Duration::from_secs(2);

/// Plays the recording's samples until it ends, the run ends or a stop is requested.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    let setup = ReplaySetup::load(ctx)?;
    let recorded: Vec<SensorSample> = setup.recording.messages(topics::SENSORS)?;
    let local = ctx.bus.local();
    let mut samples = local.publisher(topics::SENSORS)?;
    let mut trial = local.subscriber(topics::TRIAL)?;
    // This process answers only the run's end on its acknowledgement topic.
    let mut end_ack = local.publisher(topics::ack(ctx.name()))?;
    let me = service::lockstep::participant_id(ctx, ctx.name());
    let (mut fed, learner) = fed(ctx, &local)?;
    if !service::await_ready(&mut fed, READY_WITHIN, stop)? {
        return Ok(());
    }
    info!(samples = recorded.len(), "graph ready; replay starts");
    // Whether each sample waits for the learner's answer (not once it has stopped answering).
    let mut waits = learner.is_some() && matches!(setup.pace, Pace::Lockstep { .. });
    let mut pacer = match setup.pace {
        Pace::Recorded { speed } => Some(Pacer::new(speed)),
        Pace::Lockstep { .. } => None,
    };
    let (mut sent, mut late, mut ended) = (0u64, 0u64, false);
    for s in &recorded {
        if let Some(p) = pacer.as_mut() {
            if !p.wait(s.header.stamp_ns, stop) {
                break;
            }
        }
        if stop.requested() {
            break;
        }
        if run_finished(&mut trial)? {
            ended = true;
            break;
        }
        samples.send(s)?;
        sent += 1;
        // The others' acknowledgements are only read at the start, but must not pile up: in
        // lockstep a full queue blocks their publisher.
        for (i, (_, sub)) in fed.iter_mut().enumerate() {
            if !waits || Some(i) != learner {
                while sub.try_recv()?.is_some() {}
            }
        }
        let (Pace::Lockstep { timeout }, Some(l), true) = (setup.pace, learner, waits) else { continue };
        // The learner's answer: its acknowledgement stamped with the sample's stamp.
        let answered = service::recv_until(&mut fed[l].1, Instant::now() + timeout, stop, |a| {
            Ok(!is_ready(a.tick) && a.header.stamp_ns >= s.header.stamp_ns)
        })?
        .done();
        if !answered && !stop.requested() {
            if run_finished(&mut trial)? {
                ended = true;
                break;
            }
            late += 1;
            waits = still_waits(late, s.header.stamp_ns);
        }
    }
    if sent as usize == recorded.len() {
        info!(samples = sent, unanswered = late, "end of the recording");
    } else {
        info!(samples = sent, of = recorded.len(), unanswered = late, "replay stopped");
    }
    // The learner's last answer may end the run after the last sample: waited for then.
    if ended || (sent as usize == recorded.len() && await_end(&mut trial, stop)?) {
        service::run_end::acknowledge_end(&mut end_ack, me, &mut trial, stop)?;
    }
    Ok(())
}

/// Who must be listening before the first sample, each with the subscriber of its
/// acknowledgement topic: the learners and tile monitors; and which of them is the learner.
type Fed = Vec<(String, bus::Subscriber<msgs::LockstepAck, bus::Local>)>;

fn fed(ctx: &Context, local: &bus::LocalBus) -> Result<(Fed, Option<usize>)> {
    let mut fed = Vec::new();
    let mut learner = None;
    for p in &ctx.graph.processes {
        if matches!(p.kind, graph::ProcessKind::Learner | graph::ProcessKind::TileMonitor) {
            if p.kind == graph::ProcessKind::Learner && learner.is_none() {
                learner = Some(fed.len());
            }
            fed.push((p.name.get_ref().clone(), local.subscriber(topics::ack(p.name.get_ref()))?));
        }
    }
    Ok((fed, learner))
}

/// After the `late`-th sample the learner did not answer (this one stamped `stamp_ns`):
/// whether the replay still waits for its answers (not after ten).
fn still_waits(late: u64, stamp_ns: u64) -> bool {
    if late == 1 {
        warn!(stamp_ns, "the learner did not answer within the lockstep timeout; going on");
    }
    if late >= 10 {
        warn!("the learner stopped answering; the replay goes on at its own pace");
    }
    late < 10
}

/// After the recording's last sample: whether the run's end comes within [`END_WITHIN`] (the
/// learner may finish on that sample).
fn await_end(trial: &mut bus::Subscriber<TrialEvent, bus::Local>, stop: &Shutdown) -> Result<bool> {
    let end = |e: TrialEvent| Ok(e.kind() == TrialEventKind::RunFinished);
    let heard = service::recv_until(trial, Instant::now() + END_WITHIN, stop, end)?.done();
    if heard {
        info!("run finished");
    }
    Ok(heard)
}
