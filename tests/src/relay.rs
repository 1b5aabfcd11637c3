//! A fault-injecting TCP relay for the tests: it stands between two zenoh endpoints on
//! loopback and delays every chunk it forwards by a base delay plus seeded jitter, with
//! occasional stalls — a wireless-like link, which this kernel cannot make (no netem).
//!
//! Each accepted connection gets a connection to the target and two pumps (one per
//! direction). A pump's reader stamps every chunk it reads with a release time — now +
//! delay + jitter, plus a stall now and then — never earlier than the chunk before it, so
//! bytes stay in order; its writer sends each chunk at its release time. Every random draw
//! comes from a generator seeded by [`Faults::seed`] and the connection's number.
use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the relay does to the traffic.
#[derive(Debug, Clone, Copy)]
pub struct Faults {
    /// Added to every chunk.
    pub delay: Duration,
    /// Uniform extra delay in [0, jitter) per chunk.
    pub jitter: Duration,
    /// Chance per chunk of a stall.
    pub stall_chance: f64,
    /// How long a stall holds the direction.
    pub stall: Duration,
    /// Seed of the draws.
    pub seed: u64,
}

impl Faults {
    /// No faults: a plain relay.
    pub fn none() -> Self {
        Faults { delay: Duration::ZERO, jitter: Duration::ZERO, stall_chance: 0.0, stall: Duration::ZERO, seed: 1 }
    }
}

/// A small seeded generator (SplitMix64): enough for jitter, no dependency.
struct Draw(u64);

impl Draw {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A running relay; stopped (every connection closed) on drop.
pub struct Relay {
    /// The port it listens on (127.0.0.1).
    pub port: u16,
    stop: Arc<AtomicBool>,
    /// Bytes forwarded so far, both directions.
    pub bytes: Arc<AtomicU64>,
    /// Stalls injected so far.
    pub stalls: Arc<AtomicU64>,
    accept: Option<JoinHandle<()>>,
}

impl Relay {
    /// Listens on a free loopback port and forwards every connection to `127.0.0.1:target`.
    pub fn start(target: u16, faults: Faults) -> Relay {
        let listener = TcpListener::bind("127.0.0.1:0").expect("relay: bind");
        let port = listener.local_addr().expect("relay: address").port();
        listener.set_nonblocking(true).expect("relay: nonblocking");
        let stop = Arc::new(AtomicBool::new(false));
        let bytes = Arc::new(AtomicU64::new(0));
        let stalls = Arc::new(AtomicU64::new(0));
        let (s, b, st) = (stop.clone(), bytes.clone(), stalls.clone());
        let accept = std::thread::spawn(move || {
            let mut n = 0u64;
            while !s.load(Ordering::Relaxed) {
                match listener.accept() {
                    Ok((client, _)) => {
                        n += 1;
                        let Ok(server) = TcpStream::connect(("127.0.0.1", target)) else {
                            let _ = client.shutdown(Shutdown::Both);
                            continue;
                        };
                        // As zenoh does on its own sockets: without it, Nagle's algorithm
                        // and delayed acknowledgements hold each small message for up to 40 ms.
                        let _ = client.set_nodelay(true);
                        let _ = server.set_nodelay(true);
                        for (from, to, k) in [
                            (client.try_clone(), server.try_clone(), 2 * n),
                            (server.try_clone(), client.try_clone(), 2 * n + 1),
                        ] {
                            if let (Ok(from), Ok(to)) = (from, to) {
                                let mut f = faults;
                                f.seed = faults.seed.wrapping_mul(1_000_003).wrapping_add(k);
                                pump(from, to, f, s.clone(), b.clone(), st.clone());
                            }
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        std::thread::sleep(Duration::from_millis(5));
                    }
                    Err(_) => break,
                }
            }
        });
        Relay { port, stop, bytes, stalls, accept: Some(accept) }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(a) = self.accept.take() {
            let _ = a.join();
        }
    }
}

/// One direction: a reader stamping chunks with release times, a writer keeping them.
fn pump(
    mut from: TcpStream,
    mut to: TcpStream,
    faults: Faults,
    stop: Arc<AtomicBool>,
    bytes: Arc<AtomicU64>,
    stalls: Arc<AtomicU64>,
) {
    let (tx, rx) = mpsc::channel::<(Instant, Vec<u8>)>();
    let _ = from.set_read_timeout(Some(Duration::from_millis(100)));
    let stop_r = stop.clone();
    std::thread::spawn(move || {
        let mut draw = Draw(faults.seed);
        let mut last = Instant::now();
        let mut buf = vec![0u8; 64 * 1024];
        while !stop_r.load(Ordering::Relaxed) {
            match from.read(&mut buf) {
                Ok(0) => break,
                Ok(k) => {
                    let mut hold = faults.delay + faults.jitter.mul_f64(draw.unit());
                    if faults.stall_chance > 0.0 && draw.unit() < faults.stall_chance {
                        hold += faults.stall;
                        stalls.fetch_add(1, Ordering::Relaxed);
                    }
                    let release = (Instant::now() + hold).max(last);
                    last = release;
                    if tx.send((release, buf[..k].to_vec())).is_err() {
                        break;
                    }
                }
                Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
                Err(_) => break,
            }
        }
        let _ = from.shutdown(Shutdown::Read);
    });
    std::thread::spawn(move || {
        while let Ok((release, chunk)) = rx.recv() {
            let now = Instant::now();
            if release > now {
                std::thread::sleep(release - now);
            }
            if stop.load(Ordering::Relaxed) || to.write_all(&chunk).is_err() {
                break;
            }
            bytes.fetch_add(chunk.len() as u64, Ordering::Relaxed);
        }
        let _ = to.shutdown(Shutdown::Write);
    });
}
