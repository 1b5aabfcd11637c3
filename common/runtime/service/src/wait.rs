//! Bounded waits: receive until a message settles the wait, a deadline passes or a stop is
//! asked for ([`recv_until`]), and the error a wait that must not time out turns into
//! ([`WaitTimeout`]); and the start-up wait for every lockstep participant's announcement
//! ([`await_ready`]).

use crate::Shutdown;
use anyhow::Result;
use std::time::{Duration, Instant};

/// The longest one receive of a bounded wait sleeps before it looks at the stop flag again.
pub const STOP_CHECK: Duration = Duration::from_millis(20);

/// How a bounded wait ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waited {
    /// A message settled it.
    Done,
    /// The deadline passed first (every message that had arrived by then was looked at).
    TimedOut,
    /// A stop was asked for first.
    Stopped,
}

impl Waited {
    /// Whether a message settled the wait.
    pub fn done(self) -> bool {
        self == Waited::Done
    }

    /// The wait as a result for a wait that must not time out: `Ok(true)` when done,
    /// `Ok(false)` on a stop, and on a timeout a [`WaitTimeout`] saying what (`what`) did not
    /// come within `after`.
    pub fn or_timeout(self, what: impl FnOnce() -> String, after: Duration) -> Result<bool> {
        match self {
            Waited::Done => Ok(true),
            Waited::Stopped => Ok(false),
            Waited::TimedOut => Err(WaitTimeout { what: what(), after }.into()),
        }
    }
}

/// A bounded wait that ran out: what was waited for and for how long.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WaitTimeout {
    /// What did not come (for example "the acknowledgement of RunFinished from arena").
    pub what: String,
    /// How long it was waited for.
    pub after: Duration,
}

impl std::fmt::Display for WaitTimeout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "timed out after {:?} waiting for {}", self.after, self.what)
    }
}

impl std::error::Error for WaitTimeout {}

/// Receives on `sub` until `take` says a message settles the wait (`Ok(true)`), `deadline`
/// passes or `stop` is requested, whichever comes first. Each message that arrives is handed
/// to `take`, in order. Each receive is [`crate::recv`] (spinning first), bounded by
/// [`STOP_CHECK`] so a stop is seen in time; once the deadline has passed, what is already
/// queued is still handed over before the wait gives up.
///
/// ```
/// use service::{recv_until, Shutdown, Waited};
/// use std::time::{Duration, Instant};
/// let bus = bus::Bus::new(bus::BusConfig::default()).unwrap();
/// let mut rx = bus.subscriber(msgs::topics::SENSORS).unwrap();
/// let mut tx = bus.publisher(msgs::topics::SENSORS).unwrap();
/// for stamp in [1, 2, 3] {
///     tx.send(&msgs::SensorSample { header: msgs::Header::new(0, stamp), ..Default::default() }).unwrap();
/// }
/// let deadline = Instant::now() + Duration::from_secs(1);
/// let mut seen = Vec::new();
/// let w = recv_until(&mut rx, deadline, &Shutdown::never(), |s| {
///     seen.push(s.header.stamp_ns);
///     Ok(s.header.stamp_ns >= 2)
/// });
/// assert_eq!((w.unwrap(), seen), (Waited::Done, vec![1, 2]));
/// let soon = Instant::now() + Duration::from_millis(30);
/// let w = recv_until(&mut rx, soon, &Shutdown::never(), |s| Ok(s.header.stamp_ns > 9)).unwrap();
/// assert_eq!(w, Waited::TimedOut); // 3 came, and nothing after it
/// ```
pub fn recv_until<M: bus::Payload, F: bus::Flavour>(
    sub: &mut bus::Subscriber<M, F>,
    deadline: Instant,
    stop: &Shutdown,
    mut take: impl FnMut(M) -> Result<bool>,
) -> Result<Waited> {
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let m = if left.is_zero() { sub.try_recv()? } else { crate::recv(sub, left.min(STOP_CHECK))? };
        let Some(m) = m else {
            if left.is_zero() {
                return Ok(Waited::TimedOut);
            }
            if stop.requested() {
                return Ok(Waited::Stopped);
            }
            continue;
        };
        if take(m)? {
            return Ok(Waited::Done);
        }
    }
}

/// Waits until each of `subs` (a participant's name and the subscriber of its
/// acknowledgement topic) has announced that it is ready ([`crate::lockstep::is_ready`]),
/// polling every 2 ms. `Ok(false)` on a stop; an error naming those still silent after
/// `within`. Acknowledgements other than announcements are read and dropped.
pub fn await_ready<F: bus::Flavour>(
    subs: &mut [(String, bus::Subscriber<msgs::LockstepAck, F>)],
    within: Duration,
    stop: &Shutdown,
) -> Result<bool> {
    let mut waiting: std::collections::BTreeSet<usize> = (0..subs.len()).collect();
    let t0 = Instant::now();
    while !waiting.is_empty() {
        if stop.requested() {
            return Ok(false);
        }
        for (i, (_, sub)) in subs.iter_mut().enumerate() {
            while let Some(a) = sub.try_recv()? {
                if crate::lockstep::is_ready(a.tick) {
                    waiting.remove(&i);
                }
            }
        }
        if t0.elapsed() > within {
            let names: Vec<&str> = waiting.iter().map(|&i| subs[i].0.as_str()).collect();
            anyhow::bail!("{} did not become ready within {within:?}", names.join(", "));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::{Header, SensorSample};

    fn bus_pair() -> (bus::Publisher<SensorSample>, bus::Subscriber<SensorSample>) {
        let bus = bus::Bus::new(bus::BusConfig::default()).expect("in-process bus");
        let rx = bus.subscriber(msgs::topics::SENSORS).expect("subscriber");
        (bus.publisher(msgs::topics::SENSORS).expect("publisher"), rx)
    }

    #[test]
    fn a_stop_ends_the_wait_before_its_deadline() {
        let (_tx, mut rx) = bus_pair();
        let stop = Shutdown::never();
        stop.request();
        let t0 = Instant::now();
        let w = recv_until(&mut rx, t0 + Duration::from_secs(30), &stop, |_| Ok(true)).expect("wait");
        assert_eq!(w, Waited::Stopped);
        assert!(t0.elapsed() < Duration::from_secs(30));
    }

    #[test]
    fn what_is_queued_at_the_deadline_is_still_handed_over() {
        let (mut tx, mut rx) = bus_pair();
        tx.send(&SensorSample { header: Header::new(0, 7), ..Default::default() }).expect("send");
        let past = Instant::now() - Duration::from_millis(1);
        let w = recv_until(&mut rx, past, &Shutdown::never(), |s| Ok(s.header.stamp_ns == 7)).expect("wait");
        assert_eq!(w, Waited::Done);
    }

    #[test]
    fn a_timeout_error_says_what_did_not_come() {
        let e = Waited::TimedOut.or_timeout(|| "the ack of X from arena".into(), Duration::from_secs(2)).unwrap_err();
        assert_eq!(e.to_string(), "timed out after 2s waiting for the ack of X from arena");
        assert!(e.downcast_ref::<WaitTimeout>().is_some());
        assert!(!Waited::Stopped.or_timeout(String::new, Duration::ZERO).expect("a stop is no error"));
        assert!(Waited::Done.or_timeout(String::new, Duration::ZERO).expect("done"));
    }
}
