//! Byte ports, opening them, losing and reopening them, and reading lines from them.
//!
//! The drivers are written over [`Port`] (a `Read + Write` with a timeout) and open ports
//! through an [`Opener`], so a test can hand them a pseudo-terminal ([`crate::pty`]) and the
//! services real serial ports ([`SerialOpener`]). A [`Link`] holds one port by path: it opens
//! it when first asked, drops it when an I/O error says the device is gone, and tries again
//! after a back-off that doubles up to a maximum and resets on the first good exchange.
use std::io::{self, Read, Write};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// A byte stream to a device with a read timeout.
pub trait Port: Read + Write + Send {
    /// Sets how long one `read` waits for a first byte before failing with `TimedOut`.
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()>;
    /// Drops whatever the device sent that was not read yet.
    fn discard_input(&mut self) -> io::Result<()>;
}

/// Opens a port by path.
pub trait Opener: Send {
    /// Opens `path`.
    fn open(&self, path: &str) -> io::Result<Box<dyn Port>>;
}

/// Real serial ports, 8N1 without flow control, through the `serialport` crate.
#[derive(Debug, Clone)]
pub struct SerialOpener {
    /// Line speed, bit/s.
    pub baud: u32,
}

struct Tty(serialport::TTYPort);

impl Read for Tty {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf)
    }
}
impl Write for Tty {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}
impl Port for Tty {
    fn set_timeout(&mut self, timeout: Duration) -> io::Result<()> {
        serialport::SerialPort::set_timeout(&mut self.0, timeout).map_err(io::Error::from)
    }
    fn discard_input(&mut self) -> io::Result<()> {
        serialport::SerialPort::clear(&self.0, serialport::ClearBuffer::Input).map_err(io::Error::from)
    }
}

impl Opener for SerialOpener {
    fn open(&self, path: &str) -> io::Result<Box<dyn Port>> {
        let port = serialport::new(path, self.baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(100))
            .open_native()
            .map_err(io::Error::from)?;
        Ok(Box::new(Tty(port)))
    }
}

/// Reopen back-off: `first`, doubling on each failure up to `max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backoff {
    /// First wait.
    pub first: Duration,
    /// Longest wait.
    pub max: Duration,
}

impl Default for Backoff {
    fn default() -> Self {
        Self { first: Duration::from_millis(500), max: Duration::from_secs(8) }
    }
}

/// One device port by path, opened on demand and reopened with back-off after a loss.
pub struct Link {
    path: String,
    opener: Box<dyn Opener>,
    backoff: Backoff,
    port: Option<Box<dyn Port>>,
    wait: Duration,
    retry_at: Option<Instant>,
    opens: u64,
    losses: u64,
    failed_opens: u64,
}

impl Link {
    /// A link to `path`, not yet open.
    pub fn new(path: &str, opener: Box<dyn Opener>, backoff: Backoff) -> Link {
        Link {
            path: path.to_string(),
            opener,
            backoff,
            port: None,
            wait: backoff.first,
            retry_at: None,
            opens: 0,
            losses: 0,
            failed_opens: 0,
        }
    }
    /// The port's path.
    pub fn path(&self) -> &str {
        &self.path
    }
    /// Whether the port is open.
    pub fn is_open(&self) -> bool {
        self.port.is_some()
    }
    /// Successful opens so far (the first and every reopen).
    pub fn opens(&self) -> u64 {
        self.opens
    }
    /// Times the port was lost.
    pub fn losses(&self) -> u64 {
        self.losses
    }
    /// The open port, opening it first when it is closed and its back-off has passed;
    /// `None` while the device is away (the time to the next attempt: [`Link::retry_in`]).
    pub fn port(&mut self) -> Option<&mut Box<dyn Port>> {
        if self.port.is_none() && self.retry_at.is_none_or(|t| Instant::now() >= t) {
            match self.opener.open(&self.path) {
                Ok(p) => {
                    self.opens += 1;
                    self.retry_at = None;
                    if self.opens == 1 {
                        info!(port = %self.path, "opened");
                    } else {
                        info!(port = %self.path, reopens = self.opens - 1, "reopened");
                    }
                    self.port = Some(p);
                }
                Err(e) => {
                    // Log the first failure of a run of them, then every tenth.
                    if self.failed_opens.is_multiple_of(10) {
                        warn!(port = %self.path, retry_ms = self.wait.as_millis() as u64, "cannot open: {e}");
                    }
                    self.failed_opens += 1;
                    self.schedule_retry();
                }
            }
        }
        self.port.as_mut()
    }
    /// How long until the next attempt to open (zero when open or due).
    pub fn retry_in(&self) -> Duration {
        self.retry_at.map_or(Duration::ZERO, |t| t.saturating_duration_since(Instant::now()))
    }
    /// The device answered well: the next loss starts the back-off afresh.
    pub fn healthy(&mut self) {
        self.wait = self.backoff.first;
        self.failed_opens = 0;
    }
    /// Drops the port after an error that says the device is gone (or no longer makes
    /// sense); the next [`Link::port`] after the back-off reopens it.
    pub fn lose(&mut self, why: &dyn std::fmt::Display) {
        if self.port.take().is_some() {
            self.losses += 1;
            warn!(port = %self.path, retry_ms = self.wait.as_millis() as u64, "port lost: {why}");
        }
        self.schedule_retry();
    }
    fn schedule_retry(&mut self) {
        self.retry_at = Some(Instant::now() + self.wait);
        self.wait = (self.wait * 2).min(self.backoff.max);
    }
}

/// One line read from a port.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Line {
    /// A whole line, without its `\n` (and `\r`).
    Text(Vec<u8>),
    /// A line longer than the limit, dropped up to its end; `len` bytes were seen of it.
    Overlong {
        /// Bytes seen before the line was dropped.
        len: usize,
    },
    /// Nothing whole arrived before the deadline (a partial line stays buffered).
    TimedOut,
}

/// Splits a port's bytes into lines of at most `max` bytes.
#[derive(Debug)]
pub struct LineReader {
    buf: Vec<u8>,
    max: usize,
    dropping: Option<usize>,
    lines: u64,
}

impl LineReader {
    /// A reader for lines of at most `max` bytes (without the terminator).
    pub fn new(max: usize) -> LineReader {
        LineReader { buf: Vec::with_capacity(max + 2), max, dropping: None, lines: 0 }
    }
    /// Lines taken from the port so far (whole, over-long or not), the number of the last
    /// one in error messages.
    pub fn lines(&self) -> u64 {
        self.lines
    }
    /// Forgets a partial line (after the port was lost or its input discarded).
    pub fn reset(&mut self) {
        self.buf.clear();
        self.dropping = None;
    }
    /// The next line, waiting until `deadline`; an I/O error other than a timeout (or the
    /// end of the stream) means the device is gone.
    pub fn read_line(&mut self, port: &mut dyn Port, deadline: Instant) -> io::Result<Line> {
        loop {
            if let Some(line) = self.take_line() {
                return Ok(line);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(Line::TimedOut);
            }
            port.set_timeout(left)?;
            let mut chunk = [0u8; 256];
            match port.read(&mut chunk) {
                Ok(0) => return Err(io::Error::new(io::ErrorKind::UnexpectedEof, "end of stream")),
                Ok(n) => self.push(&chunk[..n]),
                Err(e) if e.kind() == io::ErrorKind::TimedOut || e.kind() == io::ErrorKind::WouldBlock => {
                    return Ok(Line::TimedOut)
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    fn take_line(&mut self) -> Option<Line> {
        loop {
            match self.buf.iter().position(|&b| b == b'\n') {
                Some(i) => {
                    let mut line: Vec<u8> = self.buf.drain(..=i).collect();
                    line.pop();
                    if line.last() == Some(&b'\r') {
                        line.pop();
                    }
                    if let Some(seen) = self.dropping.take() {
                        self.lines += 1;
                        return Some(Line::Overlong { len: seen + line.len() });
                    }
                    if line.len() > self.max {
                        self.lines += 1;
                        return Some(Line::Overlong { len: line.len() });
                    }
                    if line.is_empty() {
                        continue;
                    }
                    self.lines += 1;
                    return Some(Line::Text(line));
                }
                None if self.buf.len() > self.max + 1 => {
                    // Keep no more than the limit: the rest of this line is dropped as it comes.
                    *self.dropping.get_or_insert(0) += self.buf.len();
                    self.buf.clear();
                    return None;
                }
                None => return None,
            }
        }
    }
}

/// The machine's monotonic clock (`CLOCK_MONOTONIC`), ns: one origin for every process on
/// the machine, so the stamps of the sensor samples and of the tile reports compare.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A port that hands out scripted chunks, then times out.
    struct Script(Vec<Vec<u8>>);
    impl Read for Script {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            if self.0.is_empty() {
                return Err(io::Error::new(io::ErrorKind::TimedOut, "quiet"));
            }
            let c = self.0.remove(0);
            buf[..c.len()].copy_from_slice(&c);
            Ok(c.len())
        }
    }
    impl Write for Script {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }
    impl Port for Script {
        fn set_timeout(&mut self, _: Duration) -> io::Result<()> {
            Ok(())
        }
        fn discard_input(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn lines_split_across_reads_and_over_long_ones_are_dropped_whole() {
        let long = vec![b'x'; 30];
        let mut port =
            Script(vec![b"ab".to_vec(), b"c\r\n\nd".to_vec(), long.clone(), long.clone(), b"yy\nok\n".to_vec()]);
        let mut r = LineReader::new(16);
        let far = Instant::now() + Duration::from_secs(5);
        assert_eq!(r.read_line(&mut port, far).unwrap(), Line::Text(b"abc".to_vec()));
        assert_eq!(r.read_line(&mut port, far).unwrap(), Line::Overlong { len: 63 });
        assert_eq!(r.read_line(&mut port, far).unwrap(), Line::Text(b"ok".to_vec()));
        assert_eq!(r.read_line(&mut port, far).unwrap(), Line::TimedOut);
        assert_eq!(r.lines(), 3);
    }

    #[test]
    fn monotonic_clock_rises() {
        let a = monotonic_ns();
        assert!(a > 0 && monotonic_ns() >= a);
    }
}
