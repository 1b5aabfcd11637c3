//! `cargo bench -p lcsbot-bus`: latency and throughput of the bus between two processes,
//! beside the raw crates measured the same way in the same run.
//!
//! Ping-pong: this process sends a [`SensorSample`] (40 bytes; the raw cases a 64-byte
//! plain struct) on `<t>/ping`, the `bus-probe` peer process sends it back on `<t>/pong` with
//! the time it arrived (CLOCK_MONOTONIC, shared by both processes). Round trip = send → pong
//! back; one way = send → arrival at the peer. Warm-up samples are not counted. Throughput:
//! this process publishes as fast as a lossless (blocking) queue allows to a `bus-probe sub`
//! and the time to the last delivery is measured.
//!
//! `BENCH_N` (default 20000) sets the number of round trips per iceoryx2 case (zenoh and
//! bridge cases use a quarter).
//!
//! Load: the sensor topic at 1 kHz for `BENCH_LOAD_S` seconds (default 60; 0 skips it),
//! `bus-probe rate-pub` → `bus-probe lat-sub`, first over iceoryx2, then from iceoryx2
//! through a `bus-probe bridge` process to a zenoh subscriber over loopback: samples lost,
//! latency from the send stamp to arrival (p50 / p99 / max), and each process's CPU as a
//! share of one core over the run. The bridged case counts from the second second (the
//! zenoh subscriber's link may come up after the first samples are bridged).

use bus::{Bus, BusConfig, Transport, WhenFull};
use iceoryx2::prelude::*;
use msgs::{Header, SensorSample};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use zenoh::Wait;

#[path = "../tests/common/mod.rs"]
mod common;

const PROBE: &str = env!("CARGO_BIN_EXE_bus-probe");
const WARMUP: usize = 500;

fn mono_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

struct Peer(Child);

impl Peer {
    fn spawn(mode: &str, topic: &str, count: usize, cfg: &BusConfig, env: &[(&str, &str)]) -> Self {
        let mut c = Command::new(PROBE);
        c.args([mode, topic, &count.to_string(), &toml::to_string(cfg).expect("config")])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        for (k, v) in env {
            c.env(k, v);
        }
        let mut child = c.spawn().expect("spawn bus-probe");
        let out = child.stdout.take().expect("stdout");
        let mut lines = BufReader::new(out).lines();
        loop {
            match lines.next() {
                Some(Ok(l)) if l == "READY" => break,
                Some(Ok(_)) => {}
                _ => panic!("probe {mode} did not start"),
            }
        }
        // Keep draining stdout so the probe never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines.by_ref() {});
        Peer(child)
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[derive(Clone, Copy)]
struct Summary {
    p50: f64,
    p99: f64,
    max: f64,
}

fn summarise(mut v: Vec<u64>) -> Summary {
    v.sort_unstable();
    let at = |q: f64| v[((v.len() as f64 - 1.0) * q).round() as usize] as f64 / 1000.0;
    Summary { p50: at(0.5), p99: at(0.99), max: *v.last().unwrap_or(&0) as f64 / 1000.0 }
}

struct Row {
    name: String,
    rt: Summary,
    ow: Summary,
}

fn print_rows(rows: &[Row]) {
    println!(
        "{:<50} {:>9} {:>9} {:>10} | {:>9} {:>9} {:>10}",
        "case (µs)", "rt p50", "rt p99", "rt max", "1way p50", "1way p99", "1way max"
    );
    for r in rows {
        println!(
            "{:<50} {:>9.2} {:>9.2} {:>10.1} | {:>9.2} {:>9.2} {:>10.1}",
            r.name, r.rt.p50, r.rt.p99, r.rt.max, r.ow.p50, r.ow.p99, r.ow.max
        );
    }
}

fn sample(i: u64) -> SensorSample {
    SensorSample { header: Header::new(i, 0), ldr_ohm: [i as f32, 1.0, 2.0], ..Default::default() }
}

/// Ping-pong over our API (`Shared` ports); `spin`: poll with `try_recv` instead of sleeping.
fn ours(name: &str, bus: &Bus, topic: &str, n: usize, spin: bool) -> Row {
    let tx = bus.publisher::<SensorSample>(&format!("{topic}/ping")).unwrap();
    let rx = bus.subscriber::<SensorSample>(&format!("{topic}/pong")).unwrap();
    ping_pong(name, tx, rx, n, spin)
}

/// As [`ours`] with `Local` ports (the single-thread flavour).
fn ours_local(name: &str, bus: &Bus, topic: &str, n: usize, spin: bool) -> Row {
    let local = bus.local();
    let tx = local.publisher::<SensorSample>(&format!("{topic}/ping")).unwrap();
    let rx = local.subscriber::<SensorSample>(&format!("{topic}/pong")).unwrap();
    ping_pong(name, tx, rx, n, spin)
}

fn ping_pong<F: bus::Flavour>(
    name: &str,
    mut tx: bus::Publisher<SensorSample, F>,
    mut rx: bus::Subscriber<SensorSample, F>,
    n: usize,
    spin: bool,
) -> Row {
    assert!(tx.wait_for_subscribers(Duration::from_secs(30)), "{name}: no peer");
    let (mut rt, mut ow) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..(n + WARMUP) as u64 {
        let t0 = mono_ns();
        tx.send(&sample(i)).unwrap();
        let back = loop {
            let r = if spin { rx.try_recv().unwrap() } else { rx.recv_timeout(Duration::from_secs(10)).unwrap() };
            match r {
                Some(m) => break m,
                None if spin => std::hint::spin_loop(),
                None => panic!("{name}: no pong for ping {i}"),
            }
        };
        let t1 = mono_ns();
        if i as usize >= WARMUP {
            rt.push(t1 - t0);
            ow.push(back.header.stamp_ns.saturating_sub(t0));
        }
    }
    Row { name: name.to_string(), rt: summarise(rt), ow: summarise(ow) }
}

#[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("bench::Raw64")]
struct Raw64 {
    data: [u64; 8],
}

fn raw_iox(name: &str, prefix: &str, topic: &str, n: usize, events: bool) -> Row {
    let mut config = iceoryx2::config::Config::default();
    config.global.prefix = FileName::new(prefix.as_bytes()).unwrap();
    let node = NodeBuilder::new()
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let ps = |s: String| {
        node.service_builder(&ServiceName::new(&s).unwrap()).publish_subscribe::<Raw64>().open_or_create().unwrap()
    };
    let ev = |s: String| node.service_builder(&ServiceName::new(&s).unwrap()).event().open_or_create().unwrap();
    let (ping, pong) = (ps(format!("{topic}/ping")), ps(format!("{topic}/pong")));
    let (ping_ev, pong_ev) = (ev(format!("{topic}/ping/ev")), ev(format!("{topic}/pong/ev")));
    let tx = ping.publisher_builder().create().unwrap();
    let rx = pong.subscriber_builder().create().unwrap();
    let notifier = ping_ev.notifier_builder().create().unwrap();
    let listener = pong_ev.listener_builder().create().unwrap();
    let t = Instant::now();
    while ping.dynamic_config().number_of_subscribers() == 0 {
        assert!(t.elapsed() < Duration::from_secs(30), "{name}: no peer");
        std::thread::sleep(Duration::from_millis(1));
    }
    let _ = rx.receive();
    std::thread::sleep(Duration::from_millis(50));
    let (mut rt, mut ow) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..(n + WARMUP) as u64 {
        let t0 = mono_ns();
        let mut v = Raw64::default();
        v.data[0] = i;
        tx.send_copy(v).unwrap();
        if events {
            notifier.notify().unwrap();
        }
        let back = loop {
            if let Some(s) = rx.receive().unwrap() {
                break *s.payload();
            }
            if events {
                listener.timed_wait(|_| {}, Duration::from_secs(10)).unwrap();
            } else {
                std::hint::spin_loop();
            }
        };
        let t1 = mono_ns();
        if i as usize >= WARMUP {
            rt.push(t1 - t0);
            ow.push(back.data[2].saturating_sub(t0));
        }
    }
    Row { name: name.to_string(), rt: summarise(rt), ow: summarise(ow) }
}

fn raw_zenoh(name: &str, key_prefix: &str, topic: &str, connect: &str, n: usize) -> Row {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{connect}\"]")).unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    let session = zenoh::open(c).wait().unwrap();
    let tx = session
        .declare_publisher(format!("{key_prefix}/{topic}/ping"))
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .express(true)
        .wait()
        .unwrap();
    let rx = session.declare_subscriber(format!("{key_prefix}/{topic}/pong")).wait().unwrap();
    let t = Instant::now();
    while !tx.matching_status().wait().unwrap().matching() {
        assert!(t.elapsed() < Duration::from_secs(30), "{name}: no peer");
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(100));
    let (mut rt, mut ow) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for i in 0..(n + WARMUP) as u64 {
        let t0 = mono_ns();
        let mut b = vec![0u8; 64];
        b[..8].copy_from_slice(&i.to_le_bytes());
        tx.put(b).wait().unwrap();
        let back = rx.recv_timeout(Duration::from_secs(10)).unwrap().expect("raw zenoh pong");
        let t1 = mono_ns();
        let bytes = back.payload().to_bytes();
        let stamp = u64::from_le_bytes(bytes[16..24].try_into().unwrap());
        if i as usize >= WARMUP {
            rt.push(t1 - t0);
            ow.push(stamp.saturating_sub(t0));
        }
    }
    drop((tx, rx));
    session.close().wait().unwrap();
    Row { name: name.to_string(), rt: summarise(rt), ow: summarise(ow) }
}

/// Every iceoryx2 prefix [`cfg`] handed out, purged at the end (killed peers leave files).
static PREFIXES: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

fn cfg(tag: &str, backend: Transport) -> BusConfig {
    let mut c = BusConfig::with_backend(backend);
    c.node_name = format!("bench{tag}");
    c.iceoryx2.prefix = format!("bench{}{tag}_", std::process::id());
    c.zenoh.key_prefix = format!("lcsbot/bench{}{tag}", std::process::id());
    c.when_full = WhenFull::Block;
    if let Ok(mut p) = PREFIXES.lock() {
        if !p.contains(&c.iceoryx2.prefix) {
            p.push(c.iceoryx2.prefix.clone());
        }
    }
    c
}

fn throughput(name: &str, mut pc: BusConfig, mut sc: BusConfig, n: usize) -> String {
    pc.queue_depth = 1024;
    sc.queue_depth = 1024;
    let mut c = Command::new(PROBE);
    c.args(["sub", "sensors", &n.to_string(), &toml::to_string(&sc).unwrap()]).stdout(Stdio::piped());
    let mut child = c.spawn().unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "READY");
    let bus = Bus::new(pc).unwrap();
    let mut tx = bus.publisher::<SensorSample>("sensors").unwrap();
    assert!(tx.wait_for_subscribers(Duration::from_secs(30)));
    let t0 = Instant::now();
    for i in 0..n as u64 {
        tx.send(&sample(i)).unwrap();
    }
    let result = lines.next().unwrap().unwrap();
    let dt = t0.elapsed().as_secs_f64();
    let _ = child.wait();
    assert!(result.contains(&format!("received={n} ")), "{name}: {result}");
    format!("{name:<50} {:>10.0} msg/s ({n} samples, none lost)", n as f64 / dt)
}

/// A probe whose output lines arrive on a channel.
struct Lined {
    child: Child,
    lines: std::sync::mpsc::Receiver<String>,
}

impl Lined {
    fn spawn(mode: &str, topic: &str, count: usize, cfg: &BusConfig, env: &[(&str, &str)]) -> Self {
        let mut c = Command::new(PROBE);
        c.args([mode, topic, &count.to_string(), &toml::to_string(cfg).expect("config")])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        for (k, v) in env {
            c.env(k, v);
        }
        let mut child = c.spawn().expect("spawn bus-probe");
        let out = child.stdout.take().expect("stdout");
        let (tx, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let me = Lined { child, lines };
        me.line_starting("READY", Duration::from_secs(60));
        me
    }

    fn line_starting(&self, prefix: &str, limit: Duration) -> String {
        let end = Instant::now() + limit;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) if l.starts_with(prefix) => return l,
                Ok(_) => {}
                Err(_) => panic!("probe: no {prefix} line within {limit:?}"),
            }
        }
    }

    fn close_stdin(&mut self) {
        drop(self.child.stdin.take());
    }
}

impl Drop for Lined {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `key=value` of a RESULT line.
fn field(line: &str, key: &str) -> f64 {
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

/// The 1 kHz load cases (see the module docs).
fn load(seconds: u64, port: u16) {
    let n = (seconds * 1000) as usize;
    let limit = Duration::from_secs(seconds + 60);
    let row = |name: &str, publ: &str, sub: &str, bridge: Option<&str>| {
        let wall = field(publ, "wall_s");
        let share = |l: &str| format!("{:.1}%", 100.0 * field(l, "cpu_s") / wall);
        println!(
            "{name:<44} lost {:>3.0} of {:>6.0}  latency p50 {:>5.0} µs  p99 {:>6.0} µs  max {:>6.0} µs  CPU pub {} sub {}{}",
            field(sub, "lost"),
            field(sub, "counted"),
            field(sub, "p50_us"),
            field(sub, "p99_us"),
            field(sub, "max_us"),
            share(publ),
            share(sub),
            bridge.map(|b| format!(" bridge {}", share(b))).unwrap_or_default()
        );
    };
    println!();
    println!("load: sensor topic at 1 kHz for {seconds} s");
    {
        let c = cfg("l1", Transport::Iceoryx2);
        let sub = Lined::spawn("lat-sub", "load", n, &c, &[]);
        let publ = Lined::spawn("rate-pub", "load", n, &c, &[("RATE_HZ", "1000")]);
        let (p, s) = (publ.line_starting("RESULT", limit), sub.line_starting("RESULT", limit));
        row("iceoryx2 (process → process)", &p, &s, None);
    }
    {
        let mut bc = cfg("l2", Transport::Iceoryx2);
        bc.zenoh.listen = vec![format!("tcp/127.0.0.1:{port}")];
        let mut bridge = Lined::spawn("bridge", "load", 0, &bc, &[]);
        let mut zc = bc.clone();
        zc.default_backend = Transport::Zenoh;
        zc.zenoh.listen.clear();
        zc.zenoh.connect = vec![format!("tcp/127.0.0.1:{port}")];
        zc.node_name = "remote".into();
        let sub = Lined::spawn("lat-sub", "load", n, &zc, &[("WARMUP", "1000")]);
        let mut pc = bc.clone();
        pc.zenoh.listen.clear();
        pc.node_name = "sensors".into();
        let publ = Lined::spawn("rate-pub", "load", n, &pc, &[("RATE_HZ", "1000")]);
        let (p, s) = (publ.line_starting("RESULT", limit), sub.line_starting("RESULT", limit));
        bridge.close_stdin();
        let b = bridge.line_starting("RESULT", Duration::from_secs(30));
        row("iceoryx2 → bridge → zenoh (loopback)", &p, &s, Some(&b));
    }
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else to parse.
    let n: usize = std::env::var("BENCH_N").ok().and_then(|v| v.parse().ok()).unwrap_or(20_000);
    let nz = (n / 4).max(1000);
    let mut rows = Vec::new();
    // Free loopback ports from the OS, one per zenoh link below.
    let port: [u16; 5] = std::array::from_fn(|_| systest::free_port());

    // iceoryx2, busy-poll.
    {
        let c = cfg("a", Transport::Iceoryx2);
        let _peer = Peer::spawn("raw-iox-echo", "raw", n + WARMUP, &c, &[("RAW_EVENTS", "0")]);
        rows.push(raw_iox("raw iceoryx2, busy-poll (64 B)", &c.iceoryx2.prefix, "raw", n, false));
    }
    {
        let c = cfg("b", Transport::Iceoryx2);
        let _peer = Peer::spawn("echo-spin", "bench", n + WARMUP, &c, &[("BUS_LOCAL", "1")]);
        rows.push(ours_local("bus iceoryx2 local, busy-poll (SensorSample)", &Bus::new(c).unwrap(), "bench", n, true));
    }
    {
        let c = cfg("b2", Transport::Iceoryx2);
        let _peer = Peer::spawn("echo-spin", "bench", n + WARMUP, &c, &[]);
        rows.push(ours("bus iceoryx2 shared, busy-poll (SensorSample)", &Bus::new(c).unwrap(), "bench", n, true));
    }
    // iceoryx2, event wake-up.
    {
        let c = cfg("c", Transport::Iceoryx2);
        let _peer = Peer::spawn("raw-iox-echo", "raw", n + WARMUP, &c, &[("RAW_EVENTS", "1")]);
        rows.push(raw_iox("raw iceoryx2, event wake-up (64 B)", &c.iceoryx2.prefix, "raw", n, true));
    }
    {
        let c = cfg("d", Transport::Iceoryx2);
        let _peer = Peer::spawn("echo", "bench", n + WARMUP, &c, &[("BUS_LOCAL", "1")]);
        rows.push(ours_local(
            "bus iceoryx2 local, event wake-up (SensorSample)",
            &Bus::new(c).unwrap(),
            "bench",
            n,
            false,
        ));
    }
    {
        let c = cfg("d2", Transport::Iceoryx2);
        let _peer = Peer::spawn("echo", "bench", n + WARMUP, &c, &[]);
        rows.push(ours("bus iceoryx2 shared, event wake-up (SensorSample)", &Bus::new(c).unwrap(), "bench", n, false));
    }
    // zenoh, peer to peer over loopback TCP.
    {
        let mut c = cfg("e", Transport::Zenoh);
        c.zenoh.listen = vec![format!("tcp/127.0.0.1:{}", port[0])];
        let _peer = Peer::spawn("raw-zenoh-echo", "raw", nz + WARMUP, &c, &[]);
        let ep = format!("tcp/127.0.0.1:{}", port[0]);
        rows.push(raw_zenoh("raw zenoh, loopback TCP (64 B)", &c.zenoh.key_prefix, "raw", &ep, nz));
    }
    {
        let mut c = cfg("f", Transport::Zenoh);
        c.zenoh.listen = vec![format!("tcp/127.0.0.1:{}", port[1])];
        let _peer = Peer::spawn("echo", "bench", nz + WARMUP, &c, &[]);
        let mut me = c.clone();
        me.zenoh.listen.clear();
        me.zenoh.connect = vec![format!("tcp/127.0.0.1:{}", port[1])];
        me.node_name = "pinger".into();
        rows.push(ours("bus zenoh, loopback TCP (SensorSample)", &Bus::new(me).unwrap(), "bench", nz, false));
    }
    // Through the bridge: iceoryx2 here ⇄ bridge ⇄ zenoh peer.
    {
        let mut bc = cfg("g", Transport::Iceoryx2);
        bc.zenoh.listen = vec![format!("tcp/127.0.0.1:{}", port[2])];
        let _bridge = Peer::spawn("bridge", "bench/ping,bench/pong", 0, &bc, &[]);
        let mut zc = bc.clone();
        zc.default_backend = Transport::Zenoh;
        zc.zenoh.listen.clear();
        zc.zenoh.connect = vec![format!("tcp/127.0.0.1:{}", port[2])];
        zc.node_name = "remote".into();
        let _peer = Peer::spawn("echo", "bench", nz + WARMUP, &zc, &[]);
        let mut me = bc.clone();
        me.zenoh.listen.clear();
        me.node_name = "local".into();
        rows.push(ours("bus iceoryx2 → bridge → zenoh peer and back", &Bus::new(me).unwrap(), "bench", nz, false));
    }
    println!();
    print_rows(&rows);
    let by = |s: &str| rows.iter().find(|r| r.name.starts_with(s)).map(|r| r.rt.p50);
    let ratio = |a: &str, b: &str| match (by(a), by(b)) {
        (Some(x), Some(y)) => format!("{:+.0}%", (x / y - 1.0) * 100.0),
        _ => "-".into(),
    };
    println!();
    println!(
        "overhead of our API at rt p50: iceoryx2 busy-poll {} (local ports; shared {}), iceoryx2 event {} \
         (local; shared {}), zenoh {}",
        ratio("bus iceoryx2 local, busy", "raw iceoryx2, busy"),
        ratio("bus iceoryx2 shared, busy", "raw iceoryx2, busy"),
        ratio("bus iceoryx2 local, event", "raw iceoryx2, event"),
        ratio("bus iceoryx2 shared, event", "raw iceoryx2, event"),
        ratio("bus zenoh", "raw zenoh")
    );
    if let (Some(b), Some(z)) = (by("bus iceoryx2 → bridge"), by("bus zenoh")) {
        println!("bridge adds about {:.1} µs per crossing at p50 ((bridged rt - zenoh rt) / 2)", (b - z) / 2.0);
    }
    println!();
    let tn = n * 5;
    let c = cfg("h", Transport::Iceoryx2);
    println!("{}", throughput("bus iceoryx2 throughput", c.clone(), c, tn));
    let mut sc = cfg("i", Transport::Zenoh);
    sc.zenoh.listen = vec![format!("tcp/127.0.0.1:{}", port[3])];
    let mut pc = sc.clone();
    pc.zenoh.listen.clear();
    pc.zenoh.connect = vec![format!("tcp/127.0.0.1:{}", port[3])];
    println!("{}", throughput("bus zenoh throughput (loopback TCP)", pc, sc, tn));
    let load_s: u64 = std::env::var("BENCH_LOAD_S").ok().and_then(|v| v.parse().ok()).unwrap_or(60);
    if load_s > 0 {
        load(load_s, port[4]);
    }
    for prefix in PREFIXES.lock().map(|p| p.clone()).unwrap_or_default() {
        common::purge_prefix(&prefix);
    }
}
