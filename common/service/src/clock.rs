//! Clocks: services read time from one of these, never from the wall clock directly.
//!
//! In simulation time is the stamp of the messages the arena drives ([`SimClock`], advanced by
//! the service as it receives them); on hardware it is the monotonic clock
//! ([`MonotonicClock`]).

use std::time::Instant;

/// A source of the graph's time, in nanoseconds.
pub trait Clock {
    /// Now, in nanoseconds since the clock's origin.
    fn now_ns(&self) -> u64;
}

/// Simulated time: the newest stamp seen (it never goes back).
#[derive(Debug, Default, Clone)]
pub struct SimClock {
    now: u64,
}

impl SimClock {
    /// Advances to `stamp_ns` if it is later than the current time.
    pub fn observe(&mut self, stamp_ns: u64) {
        self.now = self.now.max(stamp_ns);
    }
}

impl Clock for SimClock {
    fn now_ns(&self) -> u64 {
        self.now
    }
}

/// The monotonic clock, from the moment it was made.
#[derive(Debug, Clone)]
pub struct MonotonicClock {
    origin: Instant,
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self { origin: Instant::now() }
    }
}

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        self.origin.elapsed().as_nanos() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_never_goes_back() {
        let mut c = SimClock::default();
        c.observe(10);
        c.observe(5);
        assert_eq!(c.now_ns(), 10);
        c.observe(12);
        assert_eq!(c.now_ns(), 12);
    }

    /// Nanoseconds since the clock was made: a 20 ms sleep shows as at least 20 ms and at
    /// most what an `Instant` taken before the clock saw; a clone keeps the origin.
    #[test]
    fn monotonic_clock_counts_nanoseconds_from_its_making() {
        let before = Instant::now();
        let c = MonotonicClock::default();
        std::thread::sleep(std::time::Duration::from_millis(20));
        let n = c.now_ns();
        let outer = before.elapsed().as_nanos() as u64;
        assert!((20_000_000..=outer).contains(&n), "now_ns {n} after a 20 ms sleep (outer watch {outer} ns)");
        assert!(c.clone().now_ns() >= n, "a clone must keep the origin");
    }
}
