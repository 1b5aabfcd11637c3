//! The motor board: wheel commands out, acknowledgements back.
//!
//! Host → board: `$M,<seq>,<action>,<left_mm_s>,<right_mm_s>*CK\n`, `action` one of
//! `L F R S W` (left, forward, right, stop, free wheel speeds), speeds signed integers in
//! mm/s within ±[`MAX_MM_S`]. Board → host: `$A,<seq>*CK\n` once the command is applied
//! (docs/hardware.md). A command not acknowledged within the ack timeout is sent again with
//! the same `seq`, up to `retries` times, then reported ([`MotorError::Unacked`]); an
//! acknowledgement of another `seq` (late, after a retry) is counted and ignored.
//!
//! ```
//! use hw::motor::{encode, parse_command, WheelCommand};
//! use msgs::Action;
//! let c = WheelCommand::from_mps(Action::Left, 0.1, 0.3, 0.5);
//! let line = encode(12, &c);
//! assert!(line.starts_with("$M,12,L,100,300*"));
//! let body = hw::frame::unseal(line.trim_end().as_bytes()).unwrap();
//! assert_eq!(parse_command(body), Ok((12, c)));
//! ```
use crate::frame::{self, Reject, Rejection};
use crate::port::{Line, LineReader, Link};
use msgs::Action;
use std::io::Write;
use std::time::{Duration, Instant};
use tracing::warn;

/// Largest wheel speed on the wire, mm/s.
pub const MAX_MM_S: i32 = 2000;
/// Longest line from the board accepted, bytes.
pub const MAX_LINE: usize = 32;

/// What the board is told to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WheelCommand {
    /// The action (for the board's display and its own fail-safe).
    pub action: Action,
    /// Left wheel, mm/s, positive forward.
    pub left_mm_s: i32,
    /// Right wheel, mm/s, positive forward.
    pub right_mm_s: i32,
}

impl WheelCommand {
    /// Both wheels stopped.
    pub const STOP: WheelCommand = WheelCommand { action: Action::Stop, left_mm_s: 0, right_mm_s: 0 };

    /// From wheel speeds in m/s, clamped to ±`max_mps` and rounded to mm/s; a stop action
    /// stops both wheels whatever the speeds say.
    pub fn from_mps(action: Action, left_mps: f32, right_mps: f32, max_mps: f32) -> WheelCommand {
        if action == Action::Stop {
            return WheelCommand::STOP;
        }
        let m = max_mps.clamp(0.0, MAX_MM_S as f32 / 1000.0);
        // NaN (never from a decoded command) would round to 0: a stop, the safe side.
        let mm = |v: f32| (v.clamp(-m, m) * 1000.0).round() as i32;
        WheelCommand { action, left_mm_s: mm(left_mps), right_mm_s: mm(right_mps) }
    }
}

fn letter(a: Action) -> char {
    match a {
        Action::Left => 'L',
        Action::Forward => 'F',
        Action::Right => 'R',
        Action::Stop => 'S',
        Action::Wheels => 'W',
    }
}

/// The command line for `seq`.
pub fn encode(seq: u16, c: &WheelCommand) -> String {
    frame::seal(&format!("M,{seq},{},{},{}", letter(c.action), c.left_mm_s, c.right_mm_s))
}

/// A command body (`M,...`), as a board reads it (fake boards, docs).
pub fn parse_command(body: &str) -> Result<(u16, WheelCommand), Reject> {
    let f = frame::fields(body, "M", 4)?;
    let seq = frame::int("seq", f[0], 0, 65_535)? as u16;
    let action = match f[1] {
        "L" => Action::Left,
        "F" => Action::Forward,
        "R" => Action::Right,
        "S" => Action::Stop,
        "W" => Action::Wheels,
        other => return Err(Reject::NotANumber { field: "action", text: other.chars().take(8).collect() }),
    };
    let left_mm_s = frame::int("left_mm_s", f[2], -i64::from(MAX_MM_S), i64::from(MAX_MM_S))? as i32;
    let right_mm_s = frame::int("right_mm_s", f[3], -i64::from(MAX_MM_S), i64::from(MAX_MM_S))? as i32;
    Ok((seq, WheelCommand { action, left_mm_s, right_mm_s }))
}

/// An acknowledgement body (`A,<seq>`).
pub fn parse_ack(body: &str) -> Result<u16, Reject> {
    let f = frame::fields(body, "A", 1)?;
    Ok(frame::int("seq", f[0], 0, 65_535)? as u16)
}

/// The acknowledgement line for `seq` (fake boards, docs).
pub fn encode_ack(seq: u16) -> String {
    frame::seal(&format!("A,{seq}"))
}

/// Why a command did not get through.
#[derive(Debug, thiserror::Error)]
pub enum MotorError {
    /// Sent `attempts` times, never acknowledged.
    #[error("{port}: command {seq} not acknowledged after {attempts} sends")]
    Unacked {
        /// The port.
        port: String,
        /// The command's number.
        seq: u16,
        /// Sends made.
        attempts: u32,
    },
    /// The port is away (lost, reopened after a back-off).
    #[error("{port}: port not open (retrying in {retry_ms} ms)")]
    Away {
        /// The port.
        port: String,
        /// Time to the next attempt to reopen it.
        retry_ms: u64,
    },
    /// The port failed while sending or waiting.
    #[error("{port}: {source}")]
    Io {
        /// The port.
        port: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// What the link has done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MotorCounts {
    /// Commands given to [`MotorLink::send`].
    pub commands: u64,
    /// Commands acknowledged.
    pub acked: u64,
    /// Sends after the first of a command.
    pub retries: u64,
    /// Commands never acknowledged.
    pub unacked: u64,
    /// Lines from the board that were not the awaited acknowledgement (late acks, noise).
    pub stray: u64,
    /// Times the port was lost.
    pub losses: u64,
}

/// The motor board driver.
pub struct MotorLink {
    link: Link,
    reader: LineReader,
    ack_timeout: Duration,
    retries: u32,
    seq: u16,
    counts: MotorCounts,
    last_rejection: Option<Rejection>,
}

impl MotorLink {
    /// A driver on `link` waiting `ack_timeout` per send and sending `retries` more times.
    pub fn new(link: Link, ack_timeout: Duration, retries: u32) -> MotorLink {
        MotorLink {
            link,
            reader: LineReader::new(MAX_LINE),
            ack_timeout,
            retries,
            seq: 0,
            counts: MotorCounts::default(),
            last_rejection: None,
        }
    }
    /// The counts so far.
    pub fn counts(&self) -> MotorCounts {
        MotorCounts { losses: self.link.losses(), ..self.counts }
    }
    /// The newest refused line from the board.
    pub fn last_rejection(&self) -> Option<&Rejection> {
        self.last_rejection.as_ref()
    }
    /// The port.
    pub fn link(&self) -> &Link {
        &self.link
    }

    /// Sends a command and waits for its acknowledgement, resending it on silence; the
    /// number of sends it took.
    pub fn send(&mut self, c: &WheelCommand) -> Result<u32, MotorError> {
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        self.counts.commands += 1;
        let line = encode(seq, c);
        let port_name = self.link.path().to_string();
        for attempt in 1..=1 + self.retries {
            if attempt > 1 {
                self.counts.retries += 1;
            }
            let Some(port) = self.link.port() else {
                return Err(MotorError::Away { port: port_name, retry_ms: self.link.retry_in().as_millis() as u64 });
            };
            if let Err(e) = port.write_all(line.as_bytes()).and_then(|_| port.flush()) {
                self.link.lose(&e);
                self.reader.reset();
                return Err(MotorError::Io { port: port_name, source: e });
            }
            let deadline = Instant::now() + self.ack_timeout;
            while let Some(port) = self.link.port() {
                match self.reader.read_line(port.as_mut(), deadline) {
                    Ok(Line::Text(bytes)) => match frame::unseal(&bytes).and_then(parse_ack) {
                        Ok(s) if s == seq => {
                            self.counts.acked += 1;
                            self.link.healthy();
                            return Ok(attempt);
                        }
                        Ok(_) => self.counts.stray += 1,
                        Err(why) => self.reject(Rejection::new(&port_name, self.reader.lines(), why, &bytes)),
                    },
                    Ok(Line::Overlong { len }) => {
                        let why = Reject::Overlong { len, max: MAX_LINE };
                        self.reject(Rejection::new(&port_name, self.reader.lines(), why, b""));
                    }
                    Ok(Line::TimedOut) => break,
                    Err(e) => {
                        self.link.lose(&e);
                        self.reader.reset();
                        return Err(MotorError::Io { port: port_name, source: e });
                    }
                }
            }
        }
        self.counts.unacked += 1;
        Err(MotorError::Unacked { port: port_name, seq, attempts: 1 + self.retries })
    }

    fn reject(&mut self, r: Rejection) {
        self.counts.stray += 1;
        if self.counts.stray <= crate::sensors::LOG_FIRST || self.counts.stray.is_multiple_of(crate::sensors::LOG_EVERY)
        {
            warn!(counts = ?self.counts(), "motor board: dropped: {r}");
        }
        self.last_rejection = Some(r);
    }
}
