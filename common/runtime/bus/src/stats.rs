//! What a subscriber saw: counts of samples, sequence gaps, duplicates, reordering and
//! payloads that failed to decode.
//!
//! Sequence numbers are per publisher, so the counts are meaningful for a topic with one
//! publisher (the graphs have exactly one per topic). On iceoryx2 a sample from a different
//! publisher than the previous one (a restarted process) restarts the tracker; on every
//! back-end a sequence number far behind the highest seen (more than [`WINDOW`] back), or a
//! 0 after a higher number, is also taken as a restart (the only sign of one for a stream
//! that came over zenoh or through a bridge, where a restarted remote publisher keeps the
//! same origin). A stream over two transports at once ("both") can deliver each message
//! twice, so there a 0 counts as a restart only once the stream has passed
//! [`RESTART_AFTER`]. A restart is counted in `resets`, not as duplicates.

use serde::Serialize;

/// How far back (in sequence numbers) duplicates and late arrivals are told apart.
pub const WINDOW: u64 = 1024;

/// On a stream over two transports, a sequence number 0 once the stream has passed this is
/// a restarted publisher's first message, not a late second copy of the old one's first.
pub const RESTART_AFTER: u64 = 64;

/// Counts kept by every subscriber.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct ReceiverStats {
    /// Samples delivered to the caller.
    pub received: u64,
    /// Sequence numbers skipped and not (yet) seen: samples presumed lost.
    pub gaps: u64,
    /// Samples whose sequence number had already been seen (not delivered again).
    pub duplicates: u64,
    /// Samples that arrived after a higher sequence number (delivered; they fill a gap).
    pub reordered: u64,
    /// Payloads that failed to decode or validate (dropped, logged).
    pub decode_errors: u64,
    /// Times the publisher seemed to restart (sequence number jumped far back).
    pub resets: u64,
}

/// Verdict on one incoming sequence number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqVerdict {
    /// Deliver it.
    Deliver,
    /// Already seen: drop it.
    Duplicate,
}

/// Tracks the sequence numbers of one publisher's stream.
#[derive(Debug, Clone, Default)]
pub struct SeqTracker {
    /// The stream arrives over two transports (a "both" subscriber): a 0 may be the late
    /// second copy of the first message, so only a 0 past [`RESTART_AFTER`] is a restart.
    two_transports: bool,
    stats: ReceiverStats,
    /// Highest sequence number seen, if any.
    max: Option<u64>,
    /// Bit i set ⇔ `max - i` was seen, for i < WINDOW.
    seen: [u64; (WINDOW / 64) as usize],
}

impl SeqTracker {
    /// A fresh tracker for a stream over one transport, where nothing is delivered twice:
    /// a 0 after any higher number is a restarted publisher.
    pub fn new() -> Self {
        Self::default()
    }

    /// A fresh tracker for a stream that arrives over two transports (each message possibly
    /// twice): a 0 is a restart only once the stream has passed [`RESTART_AFTER`].
    pub fn for_two_transports() -> Self {
        Self { two_transports: true, ..Self::default() }
    }

    /// The counts so far.
    pub fn stats(&self) -> ReceiverStats {
        self.stats
    }

    /// Starts over for a new publisher (its sequence numbers begin again); counts a reset.
    pub fn restart(&mut self) {
        self.stats.resets += 1;
        self.max = None;
        self.seen = [0; (WINDOW / 64) as usize];
    }

    /// Counts a payload that failed to decode.
    pub fn decode_error(&mut self) {
        self.stats.decode_errors += 1;
    }

    fn bit(&self, back: u64) -> bool {
        self.seen[(back / 64) as usize] & (1 << (back % 64)) != 0
    }

    fn set_bit(&mut self, back: u64) {
        self.seen[(back / 64) as usize] |= 1 << (back % 64);
    }

    /// Shifts the window so that `max` grows by `by`.
    fn shift(&mut self, by: u64) {
        if by >= WINDOW {
            self.seen = [0; (WINDOW / 64) as usize];
            return;
        }
        let words = (by / 64) as usize;
        let bits = by % 64;
        let n = self.seen.len();
        for i in (0..n).rev() {
            let lo = i.checked_sub(words).map(|j| self.seen[j]).unwrap_or(0);
            let lower = i.checked_sub(words + 1).map(|j| self.seen[j]).unwrap_or(0);
            self.seen[i] = if bits == 0 { lo } else { (lo << bits) | (lower >> (64 - bits)) };
        }
    }

    /// Records one sequence number and says whether to deliver the sample.
    pub fn observe(&mut self, seq: u64) -> SeqVerdict {
        let Some(max) = self.max else {
            self.max = Some(seq);
            self.set_bit(0);
            self.stats.received += 1;
            return SeqVerdict::Deliver;
        };
        if seq > max {
            self.stats.gaps += seq - max - 1;
            self.shift(seq - max);
            self.set_bit(0);
            self.max = Some(seq);
            self.stats.received += 1;
            return SeqVerdict::Deliver;
        }
        let back = max - seq;
        let zero_restarts = if self.two_transports { max >= RESTART_AFTER } else { max > 0 };
        if back >= WINDOW || (seq == 0 && zero_restarts) {
            // A restarted publisher counts from 0 again (through a bridge, or over zenoh,
            // nothing else tells a new publisher from the old one).
            self.stats.resets += 1;
            self.max = Some(seq);
            self.seen = [0; (WINDOW / 64) as usize];
            self.set_bit(0);
            self.stats.received += 1;
            return SeqVerdict::Deliver;
        }
        if self.bit(back) {
            self.stats.duplicates += 1;
            return SeqVerdict::Duplicate;
        }
        self.set_bit(back);
        self.stats.reordered += 1;
        self.stats.gaps = self.stats.gaps.saturating_sub(1);
        self.stats.received += 1;
        SeqVerdict::Deliver
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(seqs: &[u64]) -> (ReceiverStats, Vec<SeqVerdict>) {
        let mut t = SeqTracker::new();
        let v = seqs.iter().map(|&s| t.observe(s)).collect();
        (t.stats(), v)
    }

    #[test]
    fn in_order_stream_has_no_anomalies() {
        let seqs: Vec<u64> = (5..2005).collect();
        let (s, _) = run(&seqs);
        assert_eq!(s, ReceiverStats { received: 2000, ..Default::default() });
    }

    #[test]
    fn gap_duplicate_and_late_arrival() {
        // 0 1 [2 missing] 3 4 4(dup) 2(late, fills the gap) 7 (5 and 6 missing) 1(dup)
        let (s, v) = run(&[0, 1, 3, 4, 4, 2, 7, 1]);
        assert_eq!(s.received, 6);
        assert_eq!(s.duplicates, 2);
        assert_eq!(s.reordered, 1);
        assert_eq!(s.gaps, 2);
        assert_eq!(v[4], SeqVerdict::Duplicate);
        assert_eq!(v[5], SeqVerdict::Deliver);
        assert_eq!(v[7], SeqVerdict::Duplicate);
    }

    #[test]
    fn window_shift_keeps_bits_across_words() {
        let mut t = SeqTracker::new();
        for s in (3..303).step_by(3) {
            t.observe(s);
        }
        // 300 is max; 300-99*3 = 3 seen 297 back: inside the window.
        assert_eq!(t.observe(3), SeqVerdict::Duplicate);
        assert_eq!(t.observe(150), SeqVerdict::Duplicate);
        assert_eq!(t.observe(151), SeqVerdict::Deliver);
        assert_eq!(t.stats().reordered, 1);
        assert_eq!(t.stats().gaps, 99 * 2 - 1);
    }

    #[test]
    fn a_zero_after_a_higher_number_is_a_restart() {
        // One transport: nothing comes twice, so a 0 is a new publisher's first message
        // (a learner restarted behind a bridge, its trial events at seq 3 -> 0).
        let (s, v) = run(&[0, 1, 2, 3, 0, 1]);
        assert_eq!(
            (v[4], v[5], s.duplicates, s.resets, s.received),
            (SeqVerdict::Deliver, SeqVerdict::Deliver, 0, 1, 6)
        );
        // The very first message twice is still a duplicate.
        let (s, v) = run(&[0, 0, 1]);
        assert_eq!((v[1], s.duplicates, s.resets), (SeqVerdict::Duplicate, 1, 0));
    }

    #[test]
    fn over_two_transports_a_zero_is_a_restart_only_past_restart_after() {
        // Early on a 0 is the second copy of the first message; past RESTART_AFTER it is a
        // new publisher's first (seq 300 -> 0).
        let mut t = SeqTracker::for_two_transports();
        let v: Vec<SeqVerdict> = [0, 1, 0].iter().map(|&s| t.observe(s)).collect();
        assert_eq!((v[2], t.stats().duplicates, t.stats().resets), (SeqVerdict::Duplicate, 1, 0));
        let mut t = SeqTracker::for_two_transports();
        for s in 0..=300 {
            t.observe(s);
        }
        assert_eq!(t.observe(0), SeqVerdict::Deliver);
        assert_eq!(t.observe(1), SeqVerdict::Deliver);
        assert_eq!(t.observe(1), SeqVerdict::Duplicate);
        let s = t.stats();
        assert_eq!((s.resets, s.duplicates, s.gaps, s.received), (1, 1, 0, 303));
    }

    #[test]
    fn far_backwards_jump_is_a_restart() {
        let mut t = SeqTracker::new();
        for s in 0..5000 {
            t.observe(s);
        }
        assert_eq!(t.observe(0), SeqVerdict::Deliver);
        assert_eq!(t.observe(1), SeqVerdict::Deliver);
        let s = t.stats();
        assert_eq!((s.resets, s.duplicates, s.gaps, s.received), (1, 0, 0, 5002));
    }
}
