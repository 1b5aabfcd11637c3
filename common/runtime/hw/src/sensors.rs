//! The sensor board: a microcontroller streaming one framed line per reading of the three
//! LDRs, three IR proximity sensors and two bumpers, at its own rate.
//!
//! `$S,<seq>,<ldr_l>,<ldr_c>,<ldr_r>,<ir_l>,<ir_c>,<ir_r>,<bump_l>,<bump_r>*CK\n`
//! (docs/hardware.md): `seq` 0..=65535 wrapping, LDR resistances in ohms 1..=10,000,000,
//! flags 0 or 1. A line with a bad checksum, cut short, over-long (more than
//! [`MAX_LINE`] bytes) or holding a value out of range is counted, logged and dropped; a
//! frame broken off by the next `$` is counted as truncated and the frame after it is read.
//!
//! ```
//! use hw::sensors::parse;
//! let f = parse("S,7,1200,3400,56000,0,1,0,1,0").unwrap();
//! assert_eq!((f.seq, f.ldr_ohm[2], f.ir, f.bumper), (7, 56000, [0, 1, 0], [1, 0]));
//! assert!(parse("S,7,0,3400,56000,0,1,0,1,0").is_err()); // 0 ohm is out of range
//! ```
use crate::frame::{self, Reject, Rejection};
use crate::port::{Line, LineReader, Link};
use msgs::{Header, SensorSample};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Longest sensor line accepted, bytes without the `\n` (the longest valid frame is 48).
pub const MAX_LINE: usize = 64;
/// Largest LDR resistance a board may report, ohms (a dark LDR is around 1 MΩ).
pub const MAX_LDR_OHM: i64 = 10_000_000;

/// One decoded sensor frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SensorFrame {
    /// The board's frame counter.
    pub seq: u16,
    /// LDR resistances, ohms: left, centre, right.
    pub ldr_ohm: [u32; 3],
    /// IR proximity flags: left, centre, right.
    pub ir: [u8; 3],
    /// Bumper flags: left, right.
    pub bumper: [u8; 2],
}

/// The frame in a checked body (`S,...`, without `$` and checksum).
pub fn parse(body: &str) -> Result<SensorFrame, Reject> {
    let f = frame::fields(body, "S", 9)?;
    let seq = frame::int("seq", f[0], 0, 65_535)? as u16;
    let mut ldr_ohm = [0u32; 3];
    for (i, (r, name)) in ldr_ohm.iter_mut().zip(["ldr_l", "ldr_c", "ldr_r"]).enumerate() {
        *r = frame::int(name, f[1 + i], 1, MAX_LDR_OHM)? as u32;
    }
    let flag = |name, text| frame::int(name, text, 0, 1).map(|v| v as u8);
    let ir = [flag("ir_l", f[4])?, flag("ir_c", f[5])?, flag("ir_r", f[6])?];
    let bumper = [flag("bump_l", f[7])?, flag("bump_r", f[8])?];
    Ok(SensorFrame { seq, ldr_ohm, ir, bumper })
}

/// A frame as the board sends it (for fake boards and docs).
pub fn encode(f: &SensorFrame) -> String {
    let [l0, l1, l2] = f.ldr_ohm;
    let [i0, i1, i2] = f.ir;
    let [b0, b1] = f.bumper;
    frame::seal(&format!("S,{},{l0},{l1},{l2},{i0},{i1},{i2},{b0},{b1}", f.seq))
}

/// What the link has seen, by outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorCounts {
    /// Frames published.
    pub frames: u64,
    /// Lines whose checksum did not match.
    pub bad_checksum: u64,
    /// Frames cut short (no checksum, or broken off by the next frame).
    pub truncated: u64,
    /// Lines over [`MAX_LINE`].
    pub overlong: u64,
    /// Frames with a value out of range.
    pub out_of_range: u64,
    /// Other refused lines: noise, no `$`, a wrong kind or number of fields.
    pub malformed: u64,
    /// Frames the board numbered but that never arrived (gaps in `seq`).
    pub missed: u64,
    /// Times the board fell silent for longer than the stall time.
    pub stalls: u64,
    /// Times the port was lost.
    pub losses: u64,
}

impl SensorCounts {
    /// Every refused line.
    pub fn rejected(&self) -> u64 {
        self.bad_checksum + self.truncated + self.overlong + self.out_of_range + self.malformed
    }
}

/// Rejections logged one by one before the log thins to one in [`LOG_EVERY`].
pub const LOG_FIRST: u64 = 20;
/// After [`LOG_FIRST`], one rejection in this many is logged (with the counts).
pub const LOG_EVERY: u64 = 100;

/// The sensor board driver: lines in, [`SensorSample`]s out.
pub struct SensorLink {
    link: Link,
    reader: LineReader,
    stall: Duration,
    counts: SensorCounts,
    seq: u64,
    board_seq: Option<u16>,
    last_frame: Instant,
    stalled: bool,
    opens_seen: u64,
    last_rejection: Option<Rejection>,
}

impl SensorLink {
    /// A driver on `link`; a silence longer than `stall` is reported (once per silence).
    pub fn new(link: Link, stall: Duration) -> SensorLink {
        SensorLink {
            link,
            reader: LineReader::new(MAX_LINE),
            stall,
            counts: SensorCounts::default(),
            seq: 0,
            board_seq: None,
            last_frame: Instant::now(),
            stalled: false,
            opens_seen: 0,
            last_rejection: None,
        }
    }
    /// The counts so far.
    pub fn counts(&self) -> SensorCounts {
        SensorCounts { losses: self.link.losses(), ..self.counts }
    }
    /// The newest refused line.
    pub fn last_rejection(&self) -> Option<&Rejection> {
        self.last_rejection.as_ref()
    }
    /// The port.
    pub fn link(&self) -> &Link {
        &self.link
    }

    /// The next good frame as a sample stamped `now_ns()` when it arrived, or `None` when none
    /// came within `wait` (the port may be away meanwhile: it is reopened with back-off).
    pub fn next(&mut self, wait: Duration, now_ns: &dyn Fn() -> u64) -> Option<SensorSample> {
        let deadline = Instant::now() + wait;
        loop {
            self.check_stall();
            if self.link.port().is_none() {
                let nap = self.link.retry_in().min(deadline.saturating_duration_since(Instant::now()));
                if nap.is_zero() && Instant::now() >= deadline {
                    return None;
                }
                std::thread::sleep(nap.max(Duration::from_millis(1)));
                continue;
            }
            if self.link.opens() != self.opens_seen {
                // A silence counts from the (re)opening of the port.
                self.opens_seen = self.link.opens();
                self.last_frame = Instant::now();
            }
            // Wake at the stall time too, to report it while the board is silent.
            let until = if self.stalled { deadline } else { deadline.min(self.last_frame + self.stall) };
            let Some(port) = self.link.port() else { continue };
            match self.reader.read_line(port.as_mut(), until) {
                Ok(Line::Text(bytes)) => {
                    if let Some(s) = self.take(&bytes, now_ns) {
                        return Some(s);
                    }
                }
                Ok(Line::Overlong { len }) => {
                    let n = self.reader.lines();
                    self.reject(Rejection::new(self.link.path(), n, Reject::Overlong { len, max: MAX_LINE }, b""));
                }
                Ok(Line::TimedOut) => {
                    if Instant::now() >= deadline {
                        self.check_stall();
                        return None;
                    }
                }
                Err(e) => {
                    self.link.lose(&e);
                    self.reader.reset();
                    self.board_seq = None;
                }
            }
        }
    }

    fn check_stall(&mut self) {
        let quiet = self.last_frame.elapsed();
        if !self.stalled && quiet >= self.stall {
            self.stalled = true;
            self.counts.stalls += 1;
            warn!(port = %self.link.path(), silent_ms = quiet.as_millis() as u64, counts = ?self.counts(), "sensor board silent");
        }
    }

    fn take(&mut self, bytes: &[u8], now_ns: &dyn Fn() -> u64) -> Option<SensorSample> {
        let n = self.reader.lines();
        let port = self.link.path().to_string();
        // A frame broken off by the next one: count the piece, read the frame that follows.
        let start = bytes.iter().rposition(|&b| b == b'$').unwrap_or(0);
        if start > 0 {
            let why = Reject::Truncated("a new frame starts before this one ends");
            self.reject(Rejection::new(&port, n, why, &bytes[..start]));
        }
        let tail = &bytes[start..];
        let f = match frame::unseal(tail).and_then(parse) {
            Ok(f) => f,
            Err(why) => {
                self.reject(Rejection::new(&port, n, why, tail));
                return None;
            }
        };
        if let Some(prev) = self.board_seq {
            let gap = f.seq.wrapping_sub(prev.wrapping_add(1));
            if gap > 1000 {
                info!(port = %port, from = prev, to = f.seq, "sensor board renumbered its frames (restarted?)");
            } else {
                self.counts.missed += u64::from(gap);
            }
        }
        self.board_seq = Some(f.seq);
        if self.stalled {
            info!(port = %port, silent_ms = self.last_frame.elapsed().as_millis() as u64, "sensor board speaking again");
            self.stalled = false;
        }
        self.last_frame = Instant::now();
        self.link.healthy();
        self.counts.frames += 1;
        let s = SensorSample {
            header: Header::new(self.seq, now_ns()),
            ldr_ohm: f.ldr_ohm.map(|r| r as f32),
            ir: f.ir,
            bumper: f.bumper,
            _pad: [0; 3],
        };
        self.seq += 1;
        Some(s)
    }

    fn reject(&mut self, r: Rejection) {
        let c = &mut self.counts;
        match r.reason {
            Reject::BadChecksum { .. } => c.bad_checksum += 1,
            Reject::Truncated(_) => c.truncated += 1,
            Reject::Overlong { .. } => c.overlong += 1,
            Reject::OutOfRange { .. } => c.out_of_range += 1,
            _ => c.malformed += 1,
        }
        let k = c.rejected();
        if k <= LOG_FIRST || k.is_multiple_of(LOG_EVERY) {
            warn!(counts = ?self.counts(), "dropped: {r}");
        }
        self.last_rejection = Some(r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_and_every_field_is_range_checked() {
        let f = SensorFrame { seq: 65_535, ldr_ohm: [1, 10_000_000, 4_321], ir: [1, 0, 1], bumper: [0, 1] };
        let line = encode(&f);
        assert!(line.len() - 1 <= MAX_LINE, "{line}");
        assert_eq!(frame::unseal(line.trim_end().as_bytes()).and_then(parse), Ok(f));
        let longest = encode(&SensorFrame { seq: 65_535, ldr_ohm: [10_000_000; 3], ir: [1; 3], bumper: [1; 2] });
        assert_eq!(longest.len() - 1, 48);
        for (body, field) in [
            ("S,65536,1,1,1,0,0,0,0,0", "seq"),
            ("S,1,10000001,1,1,0,0,0,0,0", "ldr_l"),
            ("S,1,1,0,1,0,0,0,0,0", "ldr_c"),
            ("S,1,1,1,-5,0,0,0,0,0", "ldr_r"),
            ("S,1,1,1,1,2,0,0,0,0", "ir_l"),
            ("S,1,1,1,1,0,0,0,0,9", "bump_r"),
        ] {
            assert!(matches!(parse(body), Err(Reject::OutOfRange { field: f, .. }) if f == field), "{body}");
        }
        assert_eq!(parse("S,1,1,1,1,0,0,0,0"), Err(Reject::Fields { got: 8, want: 9 }));
        assert_eq!(parse("M,1,1,1,1,0,0,0,0,0"), Err(Reject::Kind("M".into())));
        assert!(matches!(parse("S,1,1.5,1,1,0,0,0,0,0"), Err(Reject::NotANumber { field: "ldr_l", .. })));
    }
}
