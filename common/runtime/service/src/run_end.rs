//! The end of a run, acknowledged: the learner's `RunFinished` trial event and the answer of
//! every process that stops on it.
//!
//! The processes that end with the run ([`receivers`]: the arena, the tile monitor, a
//! replayed sensor stream) may be on another machine, behind two bridges, and the launcher
//! stops this machine's bridges as soon as the learner exits. So the learner does not leave
//! until each has answered ([`announce_end`]): it waits for their acknowledgements, sending
//! the event again every [`RESEND_EVERY`] to whoever has not answered, up to [`ANSWER_WITHIN`];
//! past that the error names who did not answer. Each receiver answers on its own
//! acknowledgement topic (`clock/ack/<name>`, a `LockstepAck` of tick [`RUN_END`]) and
//! answers every copy it hears until none has come for [`QUIET`] ([`acknowledge_end`]), so an
//! answer lost on the way is given again. Nothing in a round changes: the event is the same
//! message, sent once more only when an answer is missing, so the per-trial records of a
//! lockstep run do not move.

use crate::wait::{recv_until, WaitTimeout};
use crate::{Context, Shutdown};
use anyhow::Result;
use bus::{Flavour, Publisher, Subscriber};
use msgs::{LockstepAck, TrialEvent, TrialEventKind};
use std::time::{Duration, Instant};

/// The `tick` of the acknowledgement of the run's end (neither an answer to a round nor a
/// start-up announcement: [`crate::lockstep::is_ready`] is false for it, and no round is
/// waited for once the run has ended).
pub const RUN_END: u64 = u64::MAX - 2;

/// How long the learner waits for the missing answers before it sends the end again.
pub const RESEND_EVERY: Duration = Duration::from_millis(500);

/// How long the learner waits, in all, for every answer.
pub const ANSWER_WITHIN: Duration = Duration::from_secs(5);

/// How long a receiver keeps answering after the last copy of the end it heard: longer
/// than [`RESEND_EVERY`], so a resend for an answer lost on the way finds it still there.
pub const QUIET: Duration = Duration::from_secs(1);

/// The processes of the graph that stop at the run's end and answer it: each one's name
/// and participant id. The arena, every tile monitor, and sensors replaying a recording.
pub fn receivers(ctx: &Context) -> Vec<(String, u32)> {
    use graph::{Backend, ProcessKind};
    ctx.graph
        .processes
        .iter()
        .filter(|p| match p.kind {
            ProcessKind::Arena | ProcessKind::TileMonitor => true,
            ProcessKind::Sensors => p.backend == Backend::Replay,
            _ => false,
        })
        .map(|p| (p.name.get_ref().clone(), crate::lockstep::participant_id(ctx, p.name.get_ref())))
        .collect()
}

/// One receiver of the end, as the learner waits for it: its name, participant id and the
/// subscriber of its acknowledgement topic (opened at the start of the run, so nothing it
/// sends is missed; the learner's own, for the tile monitor it waits for every round).
pub struct Receiver<'a, F: Flavour> {
    /// The process's name.
    pub name: &'a str,
    /// Its participant id.
    pub id: u32,
    /// Its acknowledgements.
    pub acks: &'a mut Subscriber<LockstepAck, F>,
}

/// The sending side: `end` (the `RunFinished` already sent once) is acknowledged by every
/// one of `receivers`, sending it again every [`RESEND_EVERY`] while an answer is missing.
/// `Ok(())` once all have answered (or on a stop); after `within` ([`ANSWER_WITHIN`] in the
/// learner) an error ([`WaitTimeout`]) naming those that did not.
pub fn announce_end<F: Flavour>(
    events: &mut Publisher<TrialEvent, F>,
    end: &TrialEvent,
    receivers: &mut [Receiver<'_, F>],
    within: Duration,
    stop: &Shutdown,
) -> Result<()> {
    let deadline = Instant::now() + within;
    let mut missing: Vec<usize> = (0..receivers.len()).collect();
    loop {
        let round_end = (Instant::now() + RESEND_EVERY).min(deadline);
        let mut i = 0;
        while i < missing.len() {
            let r = &mut receivers[missing[i]];
            let id = r.id;
            let answered = |a: LockstepAck| Ok(a.participant == id && a.tick == RUN_END);
            if recv_until(r.acks, round_end, stop, answered)?.done() {
                missing.swap_remove(i);
            } else {
                i += 1;
            }
        }
        if missing.is_empty() || stop.requested() {
            return Ok(());
        }
        if Instant::now() >= deadline {
            missing.sort_unstable();
            let names: Vec<&str> = missing.iter().map(|&i| receivers[i].name).collect();
            let what = format!("the acknowledgement of the run's end (RunFinished) from {}", names.join(", "));
            return Err(WaitTimeout { what, after: within }.into());
        }
        events.send(end)?;
    }
}

/// The receiving side, on hearing the run's end: answers it as participant `me` on `acks`,
/// and every copy heard on `trial` after it, until none has come for [`QUIET`] or a stop.
pub fn acknowledge_end<F: Flavour>(
    acks: &mut Publisher<LockstepAck, F>,
    me: u32,
    trial: &mut Subscriber<TrialEvent, F>,
    stop: &Shutdown,
) -> Result<()> {
    loop {
        acks.send(&LockstepAck::new(me, RUN_END, 0, 0))?;
        let again = |e: TrialEvent| Ok(e.kind() == TrialEventKind::RunFinished);
        if !recv_until(trial, Instant::now() + QUIET, stop, again)?.done() {
            return Ok(());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::{topics, Header};

    fn end_event() -> TrialEvent {
        TrialEvent { header: Header::new(0, 7), kind: TrialEventKind::RunFinished as u8, ..Default::default() }
    }

    #[test]
    fn the_end_is_sent_again_until_acknowledged_then_the_sender_leaves() {
        let bus = bus::Bus::new(bus::BusConfig::default()).expect("in-process bus");
        let mut acks = bus.subscriber(topics::ack("arena")).expect("subscriber");
        let mut events = bus.publisher(topics::TRIAL).expect("publisher");
        // The receiver misses the first copy (it subscribes after it), answers the resend.
        let receiver = {
            let bus = bus.clone();
            std::thread::spawn(move || -> Result<u32> {
                let mut trial = bus.subscriber(topics::TRIAL)?;
                let mut out = bus.publisher(topics::ack("arena"))?;
                let stop = Shutdown::never();
                let heard = |e: TrialEvent| Ok(e.kind() == TrialEventKind::RunFinished);
                assert!(recv_until(&mut trial, Instant::now() + Duration::from_secs(10), &stop, heard)?.done());
                acknowledge_end(&mut out, 3, &mut trial, &stop)?;
                Ok(3)
            })
        };
        let t0 = Instant::now();
        events.send(&end_event()).expect("first copy");
        let mut rs = [Receiver { name: "arena", id: 3, acks: &mut acks }];
        announce_end(&mut events, &end_event(), &mut rs, Duration::from_secs(10), &Shutdown::never())
            .expect("acknowledged");
        assert!(t0.elapsed() < Duration::from_secs(10));
        assert_eq!(receiver.join().expect("receiver thread").expect("receiver"), 3);
    }

    #[test]
    fn a_receiver_that_never_answers_is_named_in_the_error() {
        let bus = bus::Bus::new(bus::BusConfig::default()).expect("in-process bus");
        let mut a = bus.subscriber(topics::ack("arena")).expect("subscriber");
        let mut b = bus.subscriber(topics::ack("tile-monitor")).expect("subscriber");
        let mut answer = bus.publisher(topics::ack("arena")).expect("publisher");
        answer.send(&LockstepAck::new(1, RUN_END, 0, 0)).expect("the arena's answer");
        let mut events = bus.publisher(topics::TRIAL).expect("publisher");
        let mut rs =
            [Receiver { name: "arena", id: 1, acks: &mut a }, Receiver { name: "tile-monitor", id: 2, acks: &mut b }];
        let e = announce_end(&mut events, &end_event(), &mut rs, Duration::from_millis(300), &Shutdown::never())
            .expect_err("the tile monitor never answers");
        let w = e.downcast_ref::<WaitTimeout>().expect("a WaitTimeout");
        assert_eq!(w.what, "the acknowledgement of the run's end (RunFinished) from tile-monitor");
    }
}
