//! The tile-monitor service's simulation back-end: robot pose → [`TileReport`], with the
//! polling latency of the power supplies.
//!
//! Model (arena.md leaves the details to us):
//! - The three supplies (home, black, white) are queried in turn, round-robin, starting at
//!   a seeded random supply. Each query lasts a seeded uniform time in
//!   [`MonitorConfig::query_s`] (0.3–0.4 s).
//! - The supply measures its current at the query's midpoint: idle level (0.05 A) plus the
//!   load step (0.40 A) when the robot's centre is on its tile, plus Gaussian noise (0.01 A).
//!   The answer arrives at the query's end; the monitor then publishes one [`TileReport`]
//!   and starts the next query. Events fall on physics ticks: a query's midpoint or end is
//!   handled at the first pose whose stamp is at or after it.
//! - Belief: a supply reading above `idle + load/2` means "the robot is on this tile"; the
//!   robot can be on one tile only, so a loaded reading makes that tile the belief, and an
//!   unloaded reading of the believed tile clears it to `None`. A stale reading of another
//!   supply therefore never contradicts a fresh one.
//! - Hence a change is reported between [`latency_bounds`]: at least half a query after it
//!   happened, at most one full cycle of three queries plus half a query (plus one tick).
use crate::geom::monitored_tile_at;
use crate::rng::{stream, Gauss};
use msgs::{Header, RobotPose, Tile, TileReport};
use rand::Rng;

pub use robot::config::{latency_bounds, MonitorConfig, SUPPLIES};

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Query {
    supply: usize,
    mid_ns: u64,
    end_ns: u64,
    reading: Option<f32>,
}

/// The round-robin power-supply monitor.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TileMonitorSim {
    cfg: MonitorConfig,
    gauss: Gauss,
    query: Option<Query>,
    next_supply: usize,
    currents: [f32; 3],
    belief: Tile,
    seq: u64,
}

impl TileMonitorSim {
    /// A monitor whose jitter and noise stream is derived from `run_seed`. The first query
    /// starts at the first pose it sees.
    pub fn new(cfg: MonitorConfig, run_seed: u64) -> Self {
        let mut gauss = Gauss::new(stream(run_seed, "monitor"));
        let next_supply = gauss.rng().random_range(0..3);
        let idle = cfg.idle_a as f32;
        Self { cfg, gauss, query: None, next_supply, currents: [idle; 3], belief: Tile::None, seq: 0 }
    }

    /// The tile the monitor currently believes the robot is on.
    pub fn belief(&self) -> Tile {
        self.belief
    }

    fn start_query(&mut self, now_ns: u64) {
        let [lo, hi] = self.cfg.query_s;
        let d = lo + (hi - lo) * self.gauss.rng().random::<f64>();
        let d_ns = (d * 1e9).round() as u64;
        self.query =
            Some(Query { supply: self.next_supply, mid_ns: now_ns + d_ns / 2, end_ns: now_ns + d_ns, reading: None });
        self.next_supply = (self.next_supply + 1) % 3;
    }

    /// Offers the robot's pose at its stamp; returns a report when a query completes.
    /// Poses must come in stamp order, one per physics tick.
    pub fn poll(&mut self, pose: &RobotPose) -> Option<TileReport> {
        let now = pose.header.stamp_ns;
        if self.query.is_none() {
            self.start_query(now);
        }
        let (idle, load, sd) = (self.cfg.idle_a, self.cfg.load_a, self.cfg.noise_a);
        let measure = matches!(&self.query, Some(q) if q.reading.is_none() && now >= q.mid_ns);
        if measure {
            let on = monitored_tile_at(f64::from(pose.x_m), f64::from(pose.y_m));
            let noise = sd * self.gauss.sample();
            if let Some(q) = self.query.as_mut() {
                let loaded = on == SUPPLIES[q.supply];
                q.reading = Some((idle + if loaded { load } else { 0.0 } + noise) as f32);
            }
        }
        let q = self.query.as_mut()?;
        if now < q.end_ns {
            return None;
        }
        let supply = q.supply;
        let reading = q.reading.unwrap_or(idle as f32);
        self.currents[supply] = reading;
        let tile = SUPPLIES[supply];
        if f64::from(reading) > idle + 0.5 * load {
            self.belief = tile;
        } else if self.belief == tile {
            self.belief = Tile::None;
        }
        let report = TileReport {
            header: Header::new(self.seq, now),
            tile: self.belief as u8,
            stale: 0,
            _pad: [0; 2],
            current_a: self.currents,
        };
        self.seq += 1;
        self.start_query(now);
        Some(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(t_ns: u64, x: f64, y: f64) -> RobotPose {
        RobotPose {
            header: Header::new(t_ns / 10_000_000, t_ns),
            x_m: x as f32,
            y_m: y as f32,
            heading_rad: 0.0,
            _pad: 0,
        }
    }

    /// Robot off the tiles until `enter_ns`, then on the black tile; returns the latency of
    /// the first report saying black.
    fn latency(seed: u64, enter_ns: u64) -> f64 {
        let cfg = MonitorConfig::default();
        let mut m = TileMonitorSim::new(cfg, seed);
        let dt = 10_000_000;
        let mut t = dt;
        loop {
            let (x, y) = if t >= enter_ns { (0.81, 2.43) } else { (0.81, 1.6) };
            if let Some(r) = m.poll(&pose(t, x, y)) {
                if t < enter_ns {
                    assert_eq!(r.tile(), Tile::None, "black reported before the robot got there");
                } else if r.tile() == Tile::Black {
                    assert!(r.current_a[1] > 0.3, "black supply loaded");
                    return (t - enter_ns) as f64 / 1e9;
                }
            }
            t += dt;
            assert!(t < enter_ns + 5_000_000_000, "never reported");
        }
    }

    #[test]
    fn a_tile_change_is_reported_within_the_model_latency() {
        let (lo, hi) = latency_bounds(&MonitorConfig::default());
        assert!((lo - 0.15).abs() < 1e-12 && (hi - 1.4).abs() < 1e-12, "{lo} {hi}");
        let dt = 0.01;
        let mut seen = Vec::new();
        for seed in 0..300u64 {
            // Entry times spread over a few polling cycles, on the 10 ms grid.
            let enter_ns = 3_000_000_000 + (seed * 37 % 150) * 10_000_000;
            let l = latency(seed, enter_ns);
            assert!(l >= lo - dt, "seed {seed}: reported after {l} s, earlier than {lo}");
            assert!(l <= hi + 4.0 * dt, "seed {seed}: reported after {l} s, later than {hi}");
            seen.push(l);
        }
        let min = seen.iter().cloned().fold(f64::INFINITY, f64::min);
        let max = seen.iter().cloned().fold(0.0, f64::max);
        // The polling spreads the latency over most of its range.
        assert!(min < 0.35 && max > 1.0, "latencies {min}..{max}");
    }

    #[test]
    fn leaving_clears_the_belief_and_queries_take_their_time() {
        let mut m = TileMonitorSim::new(MonitorConfig::default(), 4);
        let dt = 10_000_000;
        let mut reports = Vec::new();
        for k in 1..=1000u64 {
            let t = k * dt;
            let on = (200..500).contains(&k);
            let (x, y) = if on { (1.35, 0.3) } else { (1.35, 1.5) };
            if let Some(r) = m.poll(&pose(t, x, y)) {
                reports.push(r);
            }
        }
        // Queries of 0.3–0.4 s: over 10 s, 25 to 34 reports.
        assert!((25..=34).contains(&reports.len()), "{}", reports.len());
        for w in reports.windows(2) {
            let gap = w[1].header.stamp_ns - w[0].header.stamp_ns;
            assert!((300_000_000..=410_000_000).contains(&gap), "gap {gap}");
        }
        assert!(reports.iter().any(|r| r.tile() == Tile::Home));
        assert_eq!(reports.last().map(|r| r.tile()), Some(Tile::None));
    }
}
