//! Back-end `replay`: the `SensorSample`s of a recording (`lcsbot record`), in lockstep with
//! the learner or at their recorded pace (`rec::replay` says how a replay graph is built).
use anyhow::Result;
use msgs::{topics, SensorSample};
use rec::replay::{run_finished, Pace, Pacer, ReplaySetup};
use service::lockstep::is_ready;
use service::{Context, Shutdown};
use std::collections::BTreeSet;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How long the processes fed are waited for at the start.
const READY_WITHIN: Duration = Duration::from_secs(60);

/// Plays the recording's samples until it ends, the run ends or a stop is requested.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    let setup = ReplaySetup::load(ctx)?;
    let recorded: Vec<SensorSample> = setup.recording.messages(topics::SENSORS)?;
    let local = ctx.bus.local();
    let mut samples = local.publisher(topics::SENSORS)?;
    let mut trial = local.subscriber(topics::TRIAL)?;
    // Who must be listening before the first sample: the learners and tile monitors.
    let mut fed = Vec::new();
    for p in &ctx.graph.processes {
        if matches!(p.kind, graph::ProcessKind::Learner | graph::ProcessKind::TileMonitor) {
            fed.push((p.name.get_ref().clone(), p.kind, local.subscriber(topics::ack(p.name.get_ref()))?));
        }
    }
    let mut waiting: BTreeSet<usize> = (0..fed.len()).collect();
    let t0 = Instant::now();
    while !waiting.is_empty() {
        if stop.requested() {
            return Ok(());
        }
        for (i, (_, _, sub)) in fed.iter_mut().enumerate() {
            while let Some(a) = sub.try_recv()? {
                if is_ready(a.tick) {
                    waiting.remove(&i);
                }
            }
        }
        if t0.elapsed() > READY_WITHIN {
            let names: Vec<&str> = waiting.iter().map(|&i| fed[i].0.as_str()).collect();
            anyhow::bail!("{} did not become ready within {READY_WITHIN:?}", names.join(", "));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    info!(samples = recorded.len(), "graph ready; replay starts");
    let learner = fed.iter().position(|(_, k, _)| *k == graph::ProcessKind::Learner);
    // Whether each sample waits for the learner's answer (not once it has stopped answering).
    let mut waits = learner.is_some() && matches!(setup.pace, Pace::Lockstep { .. });
    let mut pacer = match setup.pace {
        Pace::Recorded { speed } => Some(Pacer::new(speed)),
        Pace::Lockstep { .. } => None,
    };
    let (mut sent, mut late) = (0u64, 0u64);
    for s in &recorded {
        if let Some(p) = pacer.as_mut() {
            if !p.wait(s.header.stamp_ns, stop) {
                break;
            }
        }
        if stop.requested() || run_finished(&mut trial)? {
            break;
        }
        samples.send(s)?;
        sent += 1;
        // The others' acknowledgements are only read at the start, but must not pile up: in
        // lockstep a full queue blocks their publisher.
        for (i, (_, _, sub)) in fed.iter_mut().enumerate() {
            if !waits || Some(i) != learner {
                while sub.try_recv()?.is_some() {}
            }
        }
        let (Pace::Lockstep { timeout }, Some(l), true) = (setup.pace, learner, waits) else { continue };
        // The learner's answer: its acknowledgement stamped with the sample's stamp.
        let deadline = Instant::now() + timeout;
        let mut answered = false;
        while !answered && !stop.requested() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            if let Some(a) = service::recv(&mut fed[l].2, left.min(Duration::from_millis(50)))? {
                answered = !is_ready(a.tick) && a.header.stamp_ns >= s.header.stamp_ns;
            }
        }
        if !answered && !stop.requested() {
            if run_finished(&mut trial)? {
                break;
            }
            late += 1;
            if late == 1 {
                warn!(stamp_ns = s.header.stamp_ns, "the learner did not answer within the lockstep timeout; going on");
            }
            if late >= 10 {
                warn!("the learner stopped answering; the replay goes on at its own pace");
                waits = false;
            }
        }
    }
    if sent as usize == recorded.len() {
        info!(samples = sent, unanswered = late, "end of the recording");
    } else {
        info!(samples = sent, of = recorded.len(), unanswered = late, "replay stopped");
    }
    Ok(())
}
