//! The tile monitor's power supplies: one programmable supply per monitored tile, each on
//! its own serial port, asked for its output current with SCPI.
//!
//! Each supply is polled by a thread of its own, so a supply that answers slowly, stalls or
//! vanishes never holds up the others: `*IDN?` once after every (re)opening (the answer
//! names the supply in the log), then `MEAS:CURR?` at most every `poll`, each answer awaited
//! for `timeout`. A failed query marks the supply stale in the [`TileReport`]s
//! ([`TileReport::stale`]) until it answers again; after `fail_limit` failures in a row, or
//! at once on an I/O error (the port vanished), its port is closed and reopened with
//! back-off.
//!
//! The belief follows the simulated monitor (`arena::TileMonitorSim`): a reading above the
//! supply's calibrated threshold puts the robot on that supply's tile; a reading at or below
//! it of the believed tile clears the belief to `None`; a stale supply changes nothing.
//!
//! ```
//! assert_eq!(hw::tiles::parse_current("+5.120000E-02"), Ok(0.0512));
//! assert!(hw::tiles::parse_current("nan").is_err());
//! ```
use crate::frame::{Reject, Rejection};
use crate::port::{Backoff, Line, LineReader, Link, Opener};
use msgs::{Header, Tile, TileReport};
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// The identification query, sent after every (re)opening.
pub const IDN: &str = "*IDN?\n";
/// The current query.
pub const MEAS_CURR: &str = "MEAS:CURR?\n";
/// Longest answer accepted, bytes.
pub const MAX_LINE: usize = 128;
/// Readings accepted, amperes (a small negative offset is a real supply's zero).
pub const CURRENT_RANGE_A: (f64, f64) = (-0.1, 100.0);
/// Order of the supplies (and of [`TileReport::current_a`]): home, black, white.
pub const TILES: [Tile; 3] = [Tile::Home, Tile::Black, Tile::White];

/// An SCPI decimal number (NR1, NR2 or NR3: `12`, `0.0512`, `+5.12E-02`) in amperes within
/// [`CURRENT_RANGE_A`].
pub fn parse_current(text: &str) -> Result<f64, Reject> {
    let t = text.trim();
    let bad = || Reject::NotANumber { field: "current", text: t.chars().take(24).collect() };
    if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit() || b"+-.eE".contains(&b)) {
        return Err(bad());
    }
    let v: f64 = t.parse().map_err(|_| bad())?;
    let (min, max) = CURRENT_RANGE_A;
    if !(v.is_finite() && (min..=max).contains(&v)) {
        return Err(Reject::OutOfRange { field: "current", value: v, min, max });
    }
    Ok(v)
}

/// Why a query of a supply failed.
#[derive(Debug, thiserror::Error)]
pub enum SupplyError {
    /// The port is away (lost, being reopened after a back-off).
    #[error("{port}: port not open (retrying in {retry_ms} ms)")]
    Away {
        /// The port.
        port: String,
        /// Time to the next attempt.
        retry_ms: u64,
    },
    /// No answer within the timeout.
    #[error("{port}: no answer to {query} within {timeout_ms} ms")]
    Timeout {
        /// The port.
        port: String,
        /// The query.
        query: &'static str,
        /// The timeout.
        timeout_ms: u64,
    },
    /// The answer was refused.
    #[error("{0}")]
    Rejected(Rejection),
    /// The port failed.
    #[error("{port}: {source}")]
    Io {
        /// The port.
        port: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// One supply on its port.
pub struct Supply {
    link: Link,
    reader: LineReader,
    timeout: Duration,
}

impl Supply {
    /// A supply on `link`, each answer awaited for `timeout`.
    pub fn new(link: Link, timeout: Duration) -> Supply {
        Supply { link, reader: LineReader::new(MAX_LINE), timeout }
    }
    /// The port.
    pub fn link(&self) -> &Link {
        &self.link
    }
    /// Closes the port (it reopens after the back-off).
    pub fn lose(&mut self, why: &dyn std::fmt::Display) {
        self.link.lose(why);
        self.reader.reset();
    }

    /// Sends `query` and returns the one-line answer.
    pub fn query(&mut self, query: &'static str) -> Result<String, SupplyError> {
        let port_name = self.link.path().to_string();
        let Some(port) = self.link.port() else {
            return Err(SupplyError::Away { port: port_name, retry_ms: self.link.retry_in().as_millis() as u64 });
        };
        // A late answer to an earlier query must not pass for this one's.
        self.reader.reset();
        let sent = port.discard_input().and_then(|_| port.write_all(query.as_bytes())).and_then(|_| port.flush());
        let got = sent.and_then(|_| self.reader.read_line(port.as_mut(), Instant::now() + self.timeout));
        let name = query.trim_end();
        match got {
            Ok(Line::Text(bytes)) => {
                let n = self.reader.lines();
                if !bytes.iter().all(|b| (0x20..0x7f).contains(b)) {
                    return Err(SupplyError::Rejected(Rejection::new(&port_name, n, Reject::NotAscii, &bytes)));
                }
                Ok(String::from_utf8_lossy(&bytes).trim().to_string())
            }
            Ok(Line::Overlong { len }) => Err(SupplyError::Rejected(Rejection::new(
                &port_name,
                self.reader.lines(),
                Reject::Overlong { len, max: MAX_LINE },
                b"",
            ))),
            Ok(Line::TimedOut) => Err(SupplyError::Timeout {
                port: port_name,
                query: if name == IDN.trim_end() { "*IDN?" } else { "MEAS:CURR?" },
                timeout_ms: self.timeout.as_millis() as u64,
            }),
            Err(e) => {
                self.lose(&e);
                Err(SupplyError::Io { port: port_name, source: e })
            }
        }
    }

    /// `*IDN?`: the supply's identification.
    pub fn identify(&mut self) -> Result<String, SupplyError> {
        self.query(IDN)
    }

    /// `MEAS:CURR?`: the output current, amperes.
    pub fn measure(&mut self) -> Result<f64, SupplyError> {
        let text = self.query(MEAS_CURR)?;
        parse_current(&text).map_err(|why| {
            SupplyError::Rejected(Rejection::new(self.link.path(), self.reader.lines(), why, text.as_bytes()))
        })
    }
}

/// One supply of the monitor.
pub struct SupplySetup {
    /// Its tile.
    pub tile: Tile,
    /// Its port.
    pub port: String,
    /// Opens the port.
    pub opener: Box<dyn Opener>,
    /// Above this reading (A) the robot is on the tile.
    pub threshold_a: f64,
    /// The idle reading (A): the current reported before the first answer.
    pub idle_a: f64,
}

/// Timing of the monitor.
#[derive(Debug, Clone, Copy)]
pub struct MonitorSettings {
    /// The wait for one answer.
    pub timeout: Duration,
    /// Shortest time between two queries of one supply.
    pub poll: Duration,
    /// Failed queries in a row before the port is reopened.
    pub fail_limit: u32,
    /// Reopen back-off.
    pub backoff: Backoff,
}

/// Per-supply counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SupplyCounts {
    /// Good readings.
    pub readings: u64,
    /// Queries without an answer in time.
    pub timeouts: u64,
    /// Answers refused (not a number, out of range, noise, over-long).
    pub rejected: u64,
    /// Times the port was lost or closed after failures.
    pub losses: u64,
    /// Successful (re)openings.
    pub opens: u64,
}

enum Event {
    Reading(usize, f64),
    Failed(usize),
}

/// The serial tile monitor: three supply threads, one belief.
pub struct TileMonitorSerial {
    rx: Receiver<Event>,
    stop: Arc<AtomicBool>,
    workers: Vec<JoinHandle<()>>,
    thresholds: [f64; 3],
    currents: [f32; 3],
    stale: u8,
    belief: Tile,
    seq: u64,
    counts: Arc<Mutex<[SupplyCounts; 3]>>,
}

impl TileMonitorSerial {
    /// Starts polling the supplies (in [`TILES`] order).
    pub fn start(supplies: [SupplySetup; 3], s: MonitorSettings) -> TileMonitorSerial {
        let (tx, rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let counts = Arc::new(Mutex::new([SupplyCounts::default(); 3]));
        let thresholds = [supplies[0].threshold_a, supplies[1].threshold_a, supplies[2].threshold_a];
        let currents = [supplies[0].idle_a as f32, supplies[1].idle_a as f32, supplies[2].idle_a as f32];
        let workers = supplies
            .into_iter()
            .enumerate()
            .map(|(i, setup)| {
                let (tx, stop, counts) = (tx.clone(), stop.clone(), counts.clone());
                std::thread::Builder::new()
                    .name(format!("supply-{}", setup.tile.name()))
                    .spawn(move || poll_supply(i, setup, s, tx, stop, counts))
            })
            .filter_map(|r| r.map_err(|e| warn!("cannot start a supply thread: {e}")).ok())
            .collect();
        TileMonitorSerial { rx, stop, workers, thresholds, currents, stale: 0b111, belief: Tile::None, seq: 0, counts }
    }

    /// The next report: one per answered or failed query, stamped `now_ns()`; `None` when
    /// nothing happened within `wait`.
    pub fn next_report(&mut self, wait: Duration, now_ns: &dyn Fn() -> u64) -> Option<TileReport> {
        let ev = match self.rx.recv_timeout(wait) {
            Ok(ev) => ev,
            Err(RecvTimeoutError::Timeout) => return None,
            Err(RecvTimeoutError::Disconnected) => {
                // No supply thread left (none could be started): wait as promised, not spin.
                std::thread::sleep(wait);
                return None;
            }
        };
        match ev {
            Event::Reading(i, a) => {
                self.currents[i] = a as f32;
                self.stale &= !(1 << i);
                if a > self.thresholds[i] {
                    self.belief = TILES[i];
                } else if self.belief == TILES[i] {
                    self.belief = Tile::None;
                }
            }
            Event::Failed(i) => self.stale |= 1 << i,
        }
        let r = TileReport {
            header: Header::new(self.seq, now_ns()),
            tile: self.belief as u8,
            stale: self.stale,
            _pad: [0; 2],
            current_a: self.currents,
        };
        self.seq += 1;
        Some(r)
    }

    /// The supplies' counts, in [`TILES`] order.
    pub fn counts(&self) -> [SupplyCounts; 3] {
        self.counts.lock().map(|c| *c).unwrap_or_default()
    }

    /// Bit `i` set: supply `i` has not answered its last query.
    pub fn stale(&self) -> u8 {
        self.stale
    }
}

impl Drop for TileMonitorSerial {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

/// Sleeps until `until` or a stop, in slices short enough to notice the stop.
fn nap(until: Instant, stop: &AtomicBool) {
    while !stop.load(Ordering::SeqCst) {
        let left = until.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return;
        }
        std::thread::sleep(left.min(Duration::from_millis(20)));
    }
}

fn poll_supply(
    i: usize,
    setup: SupplySetup,
    s: MonitorSettings,
    tx: Sender<Event>,
    stop: Arc<AtomicBool>,
    counts: Arc<Mutex<[SupplyCounts; 3]>>,
) {
    let tile = setup.tile.name();
    let mut supply = Supply::new(Link::new(&setup.port, setup.opener, s.backoff), s.timeout);
    let (mut named, mut fails, mut away_reported) = (false, 0u32, false);
    let count = |f: &dyn Fn(&mut SupplyCounts)| {
        if let Ok(mut c) = counts.lock() {
            f(&mut c[i]);
        }
    };
    while !stop.load(Ordering::SeqCst) {
        let started = Instant::now();
        let opens = supply.link().opens();
        let r = if named {
            supply.measure().map(Some)
        } else {
            supply.identify().map(|idn| {
                info!(tile, port = %setup.port, idn = %idn, "supply identified");
                named = true;
                None
            })
        };
        if supply.link().opens() != opens {
            count(&|c| c.opens += 1);
        }
        match r {
            Ok(Some(a)) => {
                fails = 0;
                away_reported = false;
                supply.link.healthy();
                count(&|c| c.readings += 1);
                if tx.send(Event::Reading(i, a)).is_err() {
                    return;
                }
                nap(started + s.poll, &stop);
            }
            Ok(None) => {}
            Err(SupplyError::Away { retry_ms, .. }) => {
                if !away_reported {
                    away_reported = true;
                    let _ = tx.send(Event::Failed(i));
                }
                nap(Instant::now() + Duration::from_millis(retry_ms.clamp(1, 50)), &stop);
            }
            Err(e) => {
                warn!(tile, "supply query failed: {e}");
                fails += 1;
                let lost = matches!(e, SupplyError::Io { .. });
                count(&|c| match &e {
                    SupplyError::Timeout { .. } => c.timeouts += 1,
                    SupplyError::Rejected(_) => c.rejected += 1,
                    _ => {}
                });
                if tx.send(Event::Failed(i)).is_err() {
                    return;
                }
                if lost || fails >= s.fail_limit {
                    if !lost {
                        supply.lose(&format!("{fails} queries failed in a row"));
                    }
                    count(&|c| c.losses += 1);
                    named = false;
                    fails = 0;
                    away_reported = true;
                }
                nap(started + s.poll, &stop);
            }
        }
    }
}
