//! Fake devices on pseudo-terminals, for tests and for trying a graph without hardware.
//!
//! A [`FakeDevice`] is the device's end of a pty pair (the master); the driver opens the
//! other end (the slave) by a stable path, a symbolic link in a folder of the test's own
//! ([`TempDir`]), as udev's `/dev/serial/by-id/...` links name real adapters. Unplugging
//! closes both ends and removes the link (the driver's reads fail as on a pulled USB
//! adapter); plugging makes a new pty behind the same link.
//!
//! [`FakeSupply`] and [`FakeMotorBoard`] run a device in a thread of their own, answering
//! the host as the real one would, with faults a test can switch on.
use crate::motor::{self, WheelCommand};
use std::fs::File;
use std::io::{self, Read, Write};
use std::os::fd::{AsRawFd, FromRawFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A folder removed with everything in it when dropped.
#[derive(Debug)]
pub struct TempDir(PathBuf);

impl TempDir {
    /// A new, empty folder under the system's temporary folder, named after `tag`, the
    /// process and a counter.
    pub fn new(tag: &str) -> io::Result<TempDir> {
        static N: AtomicU64 = AtomicU64::new(0);
        let n = N.fetch_add(1, Ordering::SeqCst);
        let p = std::env::temp_dir().join(format!("lcsbot-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p)?;
        Ok(TempDir(p))
    }
    /// The folder.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

struct Pair {
    master: File,
    // Held open so the pty lives while the driver reopens its end.
    _slave: File,
}

fn open_pair() -> io::Result<(Pair, PathBuf)> {
    let (mut m, mut s) = (-1, -1);
    // SAFETY: openpty writes two descriptors into the given ints; the other arguments may be
    // null (no name buffer, default termios and window size).
    let rc = unsafe { libc::openpty(&mut m, &mut s, std::ptr::null_mut(), std::ptr::null(), std::ptr::null()) };
    if rc != 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: both descriptors were just opened by openpty and are owned by nobody else.
    let (master, slave) = unsafe { (File::from_raw_fd(m), File::from_raw_fd(s)) };
    // Not inherited by the processes a test starts (openpty does not set close-on-exec): a
    // child holding the device's end would keep an unplugged device's port alive.
    for fd in [m, s] {
        // SAFETY: fcntl on a descriptor this function owns.
        unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
    }
    // Raw from the start: no echo, no line editing, before the driver sets its own modes.
    // SAFETY: a zeroed termios is a valid buffer for tcgetattr to fill.
    let mut t: libc::termios = unsafe { std::mem::zeroed() };
    // SAFETY: `slave` is an open tty descriptor and `t` a valid termios.
    unsafe {
        if libc::tcgetattr(slave.as_raw_fd(), &mut t) == 0 {
            libc::cfmakeraw(&mut t);
            libc::tcsetattr(slave.as_raw_fd(), libc::TCSANOW, &t);
        }
    }
    let path = std::fs::read_link(format!("/proc/self/fd/{}", slave.as_raw_fd()))?;
    Ok((Pair { master, _slave: slave }, path))
}

/// The device's end of a pty pair, reachable for the driver at [`FakeDevice::path`].
pub struct FakeDevice {
    link: PathBuf,
    pair: Option<Pair>,
    buf: Vec<u8>,
}

impl FakeDevice {
    /// A plugged-in device whose port is the link `dir/name`.
    pub fn new(dir: &Path, name: &str) -> io::Result<FakeDevice> {
        let mut d = FakeDevice { link: dir.join(name), pair: None, buf: Vec::new() };
        d.plug()?;
        Ok(d)
    }
    /// The path the driver opens.
    pub fn path(&self) -> &Path {
        &self.link
    }
    /// The path as a string (driver configurations take strings).
    pub fn path_str(&self) -> String {
        self.link.display().to_string()
    }
    /// Whether the device is plugged in.
    pub fn plugged(&self) -> bool {
        self.pair.is_some()
    }
    /// Pulls the device: both ends closed, the link removed.
    pub fn unplug(&mut self) {
        self.pair = None;
        self.buf.clear();
        let _ = std::fs::remove_file(&self.link);
    }
    /// Plugs a (new) device in behind the same link.
    pub fn plug(&mut self) -> io::Result<()> {
        self.unplug();
        let (pair, target) = open_pair()?;
        std::os::unix::fs::symlink(target, &self.link)?;
        self.pair = Some(pair);
        Ok(())
    }
    /// Writes bytes to the host.
    pub fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        let p = self.pair.as_mut().ok_or_else(|| io::Error::new(io::ErrorKind::NotConnected, "unplugged"))?;
        p.master.write_all(bytes)?;
        p.master.flush()
    }
    /// The next line from the host (without `\n`), or `None` at the deadline.
    pub fn read_line(&mut self, deadline: Instant) -> io::Result<Option<String>> {
        loop {
            if let Some(i) = self.buf.iter().position(|&b| b == b'\n') {
                let line: Vec<u8> = self.buf.drain(..=i).collect();
                return Ok(Some(String::from_utf8_lossy(&line[..line.len() - 1]).trim_end().to_string()));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            let p = self.pair.as_mut().ok_or_else(|| io::Error::new(io::ErrorKind::NotConnected, "unplugged"))?;
            let mut fd = libc::pollfd { fd: p.master.as_raw_fd(), events: libc::POLLIN, revents: 0 };
            let ms = left.as_millis().clamp(1, i32::MAX as u128) as i32;
            // SAFETY: one valid pollfd.
            let n = unsafe { libc::poll(&mut fd, 1, ms) };
            if n < 0 {
                let e = io::Error::last_os_error();
                if e.kind() == io::ErrorKind::Interrupted {
                    continue;
                }
                return Err(e);
            }
            if n == 0 || fd.revents & libc::POLLIN == 0 {
                continue;
            }
            let mut chunk = [0u8; 256];
            let got = p.master.read(&mut chunk)?;
            self.buf.extend_from_slice(&chunk[..got]);
        }
    }
}

impl Drop for FakeDevice {
    fn drop(&mut self) {
        self.unplug();
    }
}

/// How a [`FakeSupply`] answers.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// At once.
    Prompt,
    /// After this long.
    After(Duration),
    /// Not at all (a hung supply).
    Silent,
    /// With this line instead of the reading.
    Garbage(String),
}

#[derive(Debug)]
struct SupplyState {
    current_a: f64,
    answer: Answer,
    idn: String,
}

/// A programmable supply answering `*IDN?` and `MEAS:CURR?` on a pty, in its own thread.
pub struct FakeSupply {
    state: Arc<Mutex<SupplyState>>,
    device: Arc<Mutex<FakeDevice>>,
    queries: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    path: String,
}

impl FakeSupply {
    /// A supply at `dir/name` drawing `current_a`, naming itself `idn`.
    pub fn start(dir: &Path, name: &str, idn: &str, current_a: f64) -> io::Result<FakeSupply> {
        let device = FakeDevice::new(dir, name)?;
        let path = device.path_str();
        let device = Arc::new(Mutex::new(device));
        let state = Arc::new(Mutex::new(SupplyState { current_a, answer: Answer::Prompt, idn: idn.to_string() }));
        let (queries, stop) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicBool::new(false)));
        let (d, st, q, sp) = (device.clone(), state.clone(), queries.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            while !sp.load(Ordering::SeqCst) {
                let line = match d.lock() {
                    Ok(mut dev) if dev.plugged() => dev.read_line(Instant::now() + Duration::from_millis(10)),
                    _ => Ok(None),
                };
                let Ok(Some(line)) = line else {
                    if !d.lock().map(|dev| dev.plugged()).unwrap_or(false) {
                        std::thread::sleep(Duration::from_millis(5));
                    }
                    continue;
                };
                q.fetch_add(1, Ordering::SeqCst);
                let (reply, answer) = match st.lock() {
                    Ok(s) => {
                        let reply = match line.as_str() {
                            "*IDN?" => s.idn.clone(),
                            "MEAS:CURR?" => format!("{:.6E}", s.current_a),
                            _ => continue,
                        };
                        let reply = match &s.answer {
                            Answer::Garbage(g) if line != "*IDN?" => g.clone(),
                            _ => reply,
                        };
                        (reply, s.answer.clone())
                    }
                    Err(_) => return,
                };
                match answer {
                    Answer::Silent => continue,
                    Answer::After(t) => {
                        let until = Instant::now() + t;
                        while Instant::now() < until && !sp.load(Ordering::SeqCst) {
                            std::thread::sleep(Duration::from_millis(5));
                        }
                    }
                    Answer::Prompt | Answer::Garbage(_) => {}
                }
                if let Ok(mut dev) = d.lock() {
                    let _ = dev.write(format!("{reply}\n").as_bytes());
                }
            }
        });
        Ok(FakeSupply { state, device, queries, stop, thread: Some(thread), path })
    }
    /// The port's path.
    pub fn path(&self) -> &str {
        &self.path
    }
    /// Sets the current drawn.
    pub fn set_current(&self, a: f64) {
        if let Ok(mut s) = self.state.lock() {
            s.current_a = a;
        }
    }
    /// Sets how it answers.
    pub fn set_answer(&self, a: Answer) {
        if let Ok(mut s) = self.state.lock() {
            s.answer = a;
        }
    }
    /// Queries received so far.
    pub fn queries(&self) -> u64 {
        self.queries.load(Ordering::SeqCst)
    }
    /// Pulls the supply's adapter.
    pub fn unplug(&self) {
        if let Ok(mut d) = self.device.lock() {
            d.unplug();
        }
    }
    /// Plugs it back in.
    pub fn plug(&self) -> io::Result<()> {
        self.device.lock().map_err(|_| io::Error::other("poisoned"))?.plug()
    }
}

impl Drop for FakeSupply {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A motor board on a pty, in its own thread: acknowledges each valid command (unless told
/// to ignore some) and reports every command line it received.
pub struct FakeMotorBoard {
    ignore: Arc<AtomicU64>,
    delay_ms: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    received: Receiver<(u16, WheelCommand)>,
    path: String,
    _device: Arc<Mutex<FakeDevice>>,
}

impl FakeMotorBoard {
    /// A board at `dir/name`.
    pub fn start(dir: &Path, name: &str) -> io::Result<FakeMotorBoard> {
        let device = FakeDevice::new(dir, name)?;
        let path = device.path_str();
        let device = Arc::new(Mutex::new(device));
        let (ignore, stop) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicBool::new(false)));
        let delay_ms = Arc::new(AtomicU64::new(0));
        let (tx, received): (Sender<(u16, WheelCommand)>, _) = mpsc::channel();
        let (d, ig, sp, dl) = (device.clone(), ignore.clone(), stop.clone(), delay_ms.clone());
        let thread = std::thread::spawn(move || {
            while !sp.load(Ordering::SeqCst) {
                let line = match d.lock() {
                    Ok(mut dev) => dev.read_line(Instant::now() + Duration::from_millis(10)),
                    Err(_) => return,
                };
                let Ok(Some(line)) = line else { continue };
                let Ok((seq, cmd)) = crate::frame::unseal(line.as_bytes()).and_then(motor::parse_command) else {
                    continue;
                };
                let _ = tx.send((seq, cmd));
                if ig.load(Ordering::SeqCst) > 0 {
                    ig.fetch_sub(1, Ordering::SeqCst);
                    continue;
                }
                // A slow board: the delay is read as it goes, so shortening it ends a wait.
                let t0 = Instant::now();
                while t0.elapsed() < Duration::from_millis(dl.load(Ordering::SeqCst)) && !sp.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(5));
                }
                if let Ok(mut dev) = d.lock() {
                    let _ = dev.write(motor::encode_ack(seq).as_bytes());
                }
            }
        });
        Ok(FakeMotorBoard { ignore, delay_ms, stop, thread: Some(thread), received, path, _device: device })
    }
    /// The port's path.
    pub fn path(&self) -> &str {
        &self.path
    }
    /// Leaves the next `n` commands unacknowledged.
    pub fn ignore(&self, n: u64) {
        self.ignore.store(n, Ordering::SeqCst);
    }
    /// Acknowledges each command only after `d` (from the next one on, and the one waiting).
    pub fn set_delay(&self, d: Duration) {
        self.delay_ms.store(d.as_millis() as u64, Ordering::SeqCst);
    }
    /// The next command received, waiting until `deadline`.
    pub fn next_command(&self, deadline: Instant) -> Option<(u16, WheelCommand)> {
        self.received.recv_timeout(deadline.saturating_duration_since(Instant::now())).ok()
    }
}

impl Drop for FakeMotorBoard {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
