//! Tests with real separate processes: the `bus-probe` helper binary of this crate talks to
//! another probe or to this test process. Every test has its own iceoryx2 prefix, zenoh key
//! prefix and loopback ports, a watchdog on every wait (a hung peer fails the test instead of
//! hanging CI), no maximum-runtime assertion, and kills and cleans what it started.

use bus::{Bus, BusConfig, PeerEvent, Transport};
use msgs::{Header, SensorSample};
use rand::{Rng, SeedableRng};
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

mod common;

const WATCHDOG: Duration = Duration::from_secs(90);

/// Same definition as the probe's: every field derived from `i`.
fn sample(i: u64) -> SensorSample {
    SensorSample {
        header: Header::new(i, 1_000 + i),
        ldr_ohm: [i as f32, (2 * i) as f32 + 0.5, (i % 977) as f32 * 3.0],
        ir: [(i % 2) as u8, ((i / 2) % 2) as u8, ((i / 4) % 2) as u8],
        bumper: [((i / 8) % 2) as u8, ((i / 16) % 2) as u8],
        _pad: [0; 3],
    }
}

/// Isolation for one test: prefixes from the test name and pid, a free loopback endpoint.
struct Iso {
    tag: String,
    endpoint: String,
}

impl Iso {
    fn new(name: &str) -> Self {
        Self { tag: format!("pt{}{name}", std::process::id()), endpoint: systest::free_endpoint() }
    }
    fn prefix(&self) -> String {
        format!("{}_", self.tag)
    }
    fn config(&self, node: &str, backend: Transport) -> BusConfig {
        let mut c = BusConfig::with_backend(backend);
        c.node_name = node.to_string();
        c.iceoryx2.prefix = self.prefix();
        c.zenoh.key_prefix = format!("lcsbot/{}", self.tag);
        // Lossless for the counting tests: a full queue blocks the publisher.
        c.when_full = bus::WhenFull::Block;
        c.queue_depth = 256;
        c
    }
}

impl Drop for Iso {
    fn drop(&mut self) {
        // Remove what killed probes left behind.
        common::purge_prefix(&self.prefix());
    }
}

/// A running probe; killed on drop.
struct Probe {
    name: String,
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Probe {
    fn spawn(mode: &str, topic: &str, count: u64, cfg: &BusConfig) -> Self {
        Self::spawn_with_env(mode, topic, count, cfg, &[])
    }

    fn spawn_with_env(mode: &str, topic: &str, count: u64, cfg: &BusConfig, env: &[(&str, &str)]) -> Self {
        let text = toml::to_string(cfg).expect("config serialises");
        let mut child = Command::new(env!("CARGO_BIN_EXE_bus-probe"))
            .args([mode, topic, &count.to_string(), &text])
            .envs(env.iter().copied())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn bus-probe");
        let out = child.stdout.take().expect("stdout");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut p = Self { name: format!("{mode} {topic}"), child, lines: rx };
        p.expect_line("READY");
        p
    }

    /// Waits (watchdog) for a line starting with `prefix`.
    fn expect_line(&mut self, prefix: &str) -> String {
        loop {
            match self.lines.recv_timeout(WATCHDOG) {
                Ok(l) if l.starts_with(prefix) => return l,
                Ok(_) => {}
                Err(e) => panic!("probe {}: no {prefix:?} line ({e:?})", self.name),
            }
        }
    }

    /// The probe's `RESULT` line as key=value pairs.
    fn result(&mut self) -> std::collections::BTreeMap<String, i64> {
        let line = self.expect_line("RESULT");
        line.split_whitespace()
            .skip(1)
            .filter_map(|kv| {
                let (k, v) = kv.split_once('=')?;
                Some((k.to_string(), v.parse().ok()?))
            })
            .collect()
    }

    fn close_stdin(&mut self) {
        drop(self.child.stdin.take());
    }

    fn kill(&mut self) {
        let _ = self.child.kill(); // SIGKILL
        let _ = self.child.wait();
    }
}

impl Drop for Probe {
    fn drop(&mut self) {
        self.kill();
    }
}

fn assert_clean_stream(r: &std::collections::BTreeMap<String, i64>, n: i64) {
    let want = |k: &str, v: i64| assert_eq!(r.get(k), Some(&v), "{k} in {r:?}");
    want("received", n);
    want("gaps", 0);
    want("duplicates", 0);
    want("reordered", 0);
    want("decode_errors", 0);
    want("mismatches", 0);
    want("out_of_order", 0);
    want("last", n - 1);
}

#[test]
fn ten_thousand_samples_over_iceoryx2() {
    let iso = Iso::new("iox10k");
    let cfg = iso.config("a", Transport::Iceoryx2);
    let mut sub = Probe::spawn("sub", "sensors", 10_000, &cfg);
    let mut publ = Probe::spawn("pub", "sensors", 10_000, &cfg);
    assert_eq!(publ.result().get("sent"), Some(&10_000));
    assert_clean_stream(&sub.result(), 10_000);
}

/// Single-thread (`Local`) ports in two processes: 2000 pings echoed back, each pong the
/// ping it answers, in order, none lost.
#[test]
fn local_ports_echo_between_processes() {
    let iso = Iso::new("ioxlocal");
    let cfg = iso.config("a", Transport::Iceoryx2);
    let n = 2000;
    let mut echo = Probe::spawn_with_env("echo", "bench", n, &cfg, &[("BUS_LOCAL", "1")]);
    let bus = bus::Bus::new(iso.config("b", Transport::Iceoryx2)).unwrap();
    let local = bus.local();
    let mut tx = local.publisher::<SensorSample>("bench/ping").unwrap();
    let mut rx = local.subscriber::<SensorSample>("bench/pong").unwrap();
    assert!(tx.wait_for_subscribers(Duration::from_secs(30)), "the echo never subscribed");
    for i in 0..n {
        tx.send(&sample(i)).unwrap();
        let back = rx.recv_timeout(Duration::from_secs(10)).unwrap().expect("pong");
        assert_eq!((back.header.seq, back.ldr_ohm), (i, sample(i).ldr_ohm), "pong {i}");
    }
    assert_eq!(echo.result().get("echoed"), Some(&(n as i64)));
    let st = rx.stats();
    assert_eq!((st.received, st.gaps, st.duplicates, st.decode_errors), (n, 0, 0, 0));
}

#[test]
fn ten_thousand_samples_over_zenoh_loopback() {
    let iso = Iso::new("z10k");
    let ep = iso.endpoint.clone();
    let mut sc = iso.config("sub", Transport::Zenoh);
    sc.zenoh.listen = vec![ep.clone()];
    let mut pc = iso.config("pub", Transport::Zenoh);
    pc.zenoh.connect = vec![ep];
    let mut sub = Probe::spawn("sub", "sensors", 10_000, &sc);
    let mut publ = Probe::spawn("pub", "sensors", 10_000, &pc);
    assert_eq!(publ.result().get("sent"), Some(&10_000));
    assert_clean_stream(&sub.result(), 10_000);
}

/// A bridge probe in `mode` on `topics`, listening on the test's endpoint, and the configs
/// of a zenoh peer connecting to it and of a local iceoryx2 peer.
fn bridged(iso: &Iso, mode: &str, topics: &str) -> (Probe, BusConfig, BusConfig) {
    let mut bc = iso.config("bridge", Transport::Iceoryx2);
    bc.zenoh.listen = vec![iso.endpoint.clone()];
    let bridge = Probe::spawn(mode, topics, 0, &bc);
    let mut zc = iso.config("remote", Transport::Zenoh);
    zc.zenoh.connect = vec![iso.endpoint.clone()];
    (bridge, zc, iso.config("local", Transport::Iceoryx2))
}

/// Stops the bridge and checks it forwarded `n` samples each way, without an error.
fn assert_crossings(mut bridge: Probe, n: i64) {
    bridge.close_stdin();
    let r = bridge.result();
    assert_eq!(r.get("to_zenoh"), Some(&n), "{r:?}");
    assert_eq!(r.get("from_zenoh"), Some(&n), "{r:?}");
    assert_eq!(r.get("errors"), Some(&0), "{r:?}");
}

#[test]
fn bridge_carries_samples_both_ways_without_echo() {
    let iso = Iso::new("bridge");
    let (bridge, zc, ic) = bridged(&iso, "bridge", "sensors");

    // iceoryx2 publisher → bridge → zenoh subscriber.
    let mut zsub = Probe::spawn("sub", "sensors", 1000, &zc);
    let mut ipub = Probe::spawn("pub", "sensors", 1000, &ic);
    ipub.result();
    assert_clean_stream(&zsub.result(), 1000);
    drop((zsub, ipub));

    // zenoh publisher → bridge → iceoryx2 subscriber.
    let mut isub = Probe::spawn("sub", "sensors", 1000, &ic);
    let mut zpub = Probe::spawn("pub", "sensors", 1000, &zc);
    zpub.result();
    assert_clean_stream(&isub.result(), 1000);
    drop((isub, zpub));

    // Exactly one crossing per sample and direction: nothing came back as an echo.
    assert_crossings(bridge, 1000);
}

#[test]
fn a_lockstep_bridge_carries_two_topics_each_way_at_once_on_one_thread_per_direction() {
    let iso = Iso::new("bridgespin");
    let (bridge, zc, ic) = bridged(&iso, "bridge-spinning", "sensors,bench/two");

    // Both directions and both topics at once: iceoryx2 → zenoh on "sensors" and on
    // "bench/two", zenoh → iceoryx2 on both too.
    let mut subs = vec![Probe::spawn("sub", "sensors", 1000, &zc), Probe::spawn("sub", "bench/two", 1000, &ic)];
    let mut pubs = vec![Probe::spawn("pub", "sensors", 1000, &ic), Probe::spawn("pub", "bench/two", 1000, &zc)];
    for p in &mut pubs {
        assert_eq!(p.result().get("sent"), Some(&1000));
    }
    for s in &mut subs {
        assert_clean_stream(&s.result(), 1000);
    }
    drop((subs, pubs));

    assert_crossings(bridge, 1000);
}

#[test]
fn garbage_on_a_zenoh_topic_is_counted_and_later_samples_arrive() {
    let iso = Iso::new("garbage");
    let ep = iso.endpoint.clone();
    let mut sc = iso.config("sub", Transport::Zenoh);
    sc.zenoh.listen = vec![ep.clone()];
    let mut sub = Probe::spawn("sub", "sensors", 100, &sc);

    // A raw zenoh session of this test process injects bytes on the topic.
    use zenoh::Wait;
    let mut zc = zenoh::Config::default();
    zc.insert_json5("mode", "\"peer\"").unwrap();
    zc.insert_json5("connect/endpoints", &format!("[\"{ep}\"]")).unwrap();
    zc.insert_json5("listen/endpoints", "[]").unwrap();
    zc.insert_json5("scouting/multicast/enabled", "false").unwrap();
    let session = zenoh::open(zc).wait().unwrap();
    let key = format!("lcsbot/{}/sensors", iso.tag);
    let publ = session.declare_publisher(key).congestion_control(zenoh::qos::CongestionControl::Block).wait().unwrap();
    let t0 = std::time::Instant::now();
    while !publ.matching_status().wait().unwrap().matching() {
        assert!(t0.elapsed() < WATCHDOG, "subscriber never matched");
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
    // 40 random payloads of 0..=20 bytes: shorter than any encoded SensorSample (22+).
    for _ in 0..40 {
        let len = rng.random_range(0..=20);
        let bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        publ.put(bytes).wait().unwrap();
    }
    // 30 truncated and 30 over-long encodings of valid samples.
    for i in 0..30u64 {
        let full = msgs::encode(&sample(500 + i)).unwrap();
        let cut = rng.random_range(0..full.len());
        publ.put(full[..cut].to_vec()).wait().unwrap();
        let mut long = full.clone();
        long.push(rng.random());
        publ.put(long).wait().unwrap();
    }
    // Then 100 valid samples.
    for i in 0..100 {
        publ.put(msgs::encode(&sample(i)).unwrap()).wait().unwrap();
    }
    let r = sub.result();
    assert_eq!(r.get("decode_errors"), Some(&100), "{r:?}");
    assert_eq!(r.get("received"), Some(&100), "{r:?}");
    assert_eq!(r.get("mismatches"), Some(&0), "{r:?}");
    assert_eq!(r.get("out_of_order"), Some(&0), "{r:?}");
    session.close().wait().unwrap();
}

#[test]
fn a_publisher_killed_with_sigkill_is_replaced_cleanly() {
    let iso = Iso::new("sigkill");
    let mut cfg = iso.config("holder", Transport::Iceoryx2);
    // One publisher slot: the dead publisher must be cleaned before a new one fits.
    cfg.iceoryx2.max_publishers = 1;
    cfg.when_full = bus::WhenFull::DropOldest;
    let bus = Bus::new({
        let mut c = cfg.clone();
        c.node_name = "reader".into();
        c
    })
    .unwrap();
    let mut rx = bus.subscriber::<SensorSample>("sensors").unwrap();

    let mut first = Probe::spawn("hold", "sensors", 3, &cfg);
    let mut got = Vec::new();
    while got.len() < 3 {
        let m = rx.recv_timeout(WATCHDOG).unwrap().expect("sample from the first");
        got.push(m.header.seq);
    }
    assert_eq!(got, vec![0, 1, 2]);
    first.kill();

    // The next process cleans the dead node at start and takes the one publisher slot.
    let _second = Probe::spawn("hold", "sensors", 5, &cfg);
    let mut seqs = Vec::new();
    while seqs.len() < 5 {
        let m = rx.recv_timeout(WATCHDOG).unwrap().expect("sample from the second");
        assert_eq!(m, sample(m.header.seq));
        seqs.push(m.header.seq);
    }
    assert_eq!(seqs, vec![0, 1, 2, 3, 4]);
    // Sequence restarted at 0 from a new publisher: a reset, not duplicates.
    let st = rx.stats();
    assert_eq!((st.resets, st.duplicates, st.received), (1, 0, 8), "{st:?}");
}

#[test]
fn a_killed_peers_liveliness_vanishes() {
    let iso = Iso::new("alive");
    let ep = iso.endpoint.clone();
    let mut me = iso.config("watcher", Transport::Zenoh);
    me.zenoh.listen = vec![ep.clone()];
    me.zenoh.lease_ms = 1000;
    let bus = Bus::new(me).unwrap();
    let live = bus.liveliness().unwrap();
    let mut pc = iso.config("learner", Transport::Zenoh);
    pc.zenoh.connect = vec![ep];
    pc.zenoh.lease_ms = 1000;
    let mut peer = Probe::spawn("alive", "-", 0, &pc);
    let wait_for = |want: PeerEvent| loop {
        match live.event_timeout(WATCHDOG) {
            Some(e) if e == want => return,
            Some(_) => {}
            None => panic!("no {want:?} within the watchdog"),
        }
    };
    wait_for(PeerEvent::Appeared("learner".into()));
    assert!(live.peer_alive("learner"));
    assert!(live.peer_alive("watcher"));
    let t = std::time::Instant::now();
    peer.kill();
    wait_for(PeerEvent::Vanished("learner".into()));
    assert!(!live.peer_alive("learner"));
    eprintln!("liveliness vanished {:?} after SIGKILL", t.elapsed());
    let _ = std::io::stderr().flush();
}
