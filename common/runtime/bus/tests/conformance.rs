//! One conformance suite, run against every back-end: each test is a function taking a
//! [`Transport`] and a fresh, isolated [`BusConfig`]; the macro at the end instantiates it per
//! back-end. Publisher and subscriber live in this one process here (the process tests are
//! in `processes.rs`).

use bus::{Bus, BusConfig, Transport, WhenFull};
use msgs::{Header, MotorCommand, SensorSample};
use std::sync::atomic::{AtomicU16, Ordering};
use std::time::{Duration, Instant};

mod common;

const PATIENCE: Duration = Duration::from_secs(10);

/// A config of its own for every test: own iceoryx2 prefix, zenoh key prefix and loopback
/// port (a free one from the OS).
fn isolated(backend: Transport, name: &str) -> BusConfig {
    static NEXT: AtomicU16 = AtomicU16::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let port = systest::free_port();
    let mut c = BusConfig::with_backend(backend);
    let tag = format!("conf{}_{}_{n}", std::process::id(), name);
    c.node_name = tag.clone();
    c.iceoryx2.prefix = format!("{tag}_");
    c.zenoh.key_prefix = format!("lcsbot/{tag}");
    // One session both listens and (being alone) talks to itself; zenoh delivers locally.
    c.zenoh.listen = vec![format!("tcp/127.0.0.1:{port}")];
    c
}

fn sample(i: u64) -> SensorSample {
    SensorSample {
        header: Header::new(i, 10 * i),
        ldr_ohm: [i as f32, 1.0, 2.0],
        ir: [(i % 2) as u8, 0, 1],
        bumper: [0, (i % 2) as u8],
        _pad: [0; 3],
    }
}

/// zenoh delivers to a new subscriber only once its declaration is known; wait for it.
fn connect(p: &bus::Publisher<SensorSample>) {
    assert!(p.wait_for_subscribers(PATIENCE), "subscriber never matched");
}

fn delivers_in_order_and_stamps_sequence(cfg: &BusConfig) {
    let bus = Bus::new(cfg.clone()).unwrap();
    let mut rx = bus.subscriber::<SensorSample>("sensors").unwrap();
    let mut tx = bus.publisher::<SensorSample>("sensors").unwrap();
    connect(&tx);
    for i in 0..20 {
        // The caller's seq (1000 + i) is overwritten by the publisher's count.
        let mut s = sample(i);
        s.header.seq = 1000 + i;
        tx.send(&s).unwrap();
    }
    for i in 0..20 {
        let got = rx.recv_timeout(PATIENCE).unwrap().expect("sample");
        assert_eq!(got, sample(i), "sample {i}");
    }
    assert_eq!(tx.next_seq(), 20);
    let st = rx.stats();
    assert_eq!((st.received, st.gaps, st.duplicates, st.reordered, st.decode_errors), (20, 0, 0, 0, 0));
}

fn recv_timeout_times_out_when_silent(cfg: &BusConfig) {
    let bus = Bus::new(cfg.clone()).unwrap();
    let mut rx = bus.subscriber::<SensorSample>("sensors").unwrap();
    let t = Instant::now();
    assert_eq!(rx.recv_timeout(Duration::from_millis(150)).unwrap(), None);
    assert!(t.elapsed() >= Duration::from_millis(150));
    assert_eq!(rx.try_recv().unwrap(), None);
}

/// A wait shorter than the back-end's clock resolution (iceoryx2 0.10 rounds socket timeouts
/// down to whole microseconds, and zero means "forever") still returns.
fn a_sub_microsecond_wait_returns(cfg: &BusConfig) {
    let bus = Bus::new(cfg.clone()).unwrap();
    let mut rx = bus.subscriber::<SensorSample>("sensors").unwrap();
    let tx = bus.publisher::<SensorSample>("sensors").unwrap();
    connect(&tx);
    let (done_tx, done_rx) = std::sync::mpsc::channel();
    let h = std::thread::spawn(move || {
        for ns in [1, 400, 999] {
            assert_eq!(rx.recv_timeout(Duration::from_nanos(ns)).unwrap(), None);
        }
        let _ = done_tx.send(());
    });
    // Generous bound: the waits take microseconds; a hang is what this catches.
    assert!(done_rx.recv_timeout(Duration::from_secs(10)).is_ok(), "a sub-microsecond wait did not return");
    h.join().unwrap();
    drop(tx);
}

/// The kernel's id of the calling thread.
fn this_thread() -> libc::pid_t {
    // SAFETY: gettid(2) has no arguments and cannot fail.
    unsafe { libc::gettid() }
}

/// Waits until thread `tid` of this process sleeps in the kernel (state S in /proc), so
/// that what is sent next has to wake it rather than be found by its first poll.
fn until_asleep(tid: libc::pid_t) {
    let path = format!("/proc/self/task/{tid}/stat");
    let deadline = Instant::now() + PATIENCE;
    loop {
        let stat = std::fs::read_to_string(&path).expect("the receiving thread's stat");
        if stat.rsplit_once(')').and_then(|(_, r)| r.split_whitespace().next()) == Some("S") {
            return;
        }
        assert!(Instant::now() < deadline, "the receiving thread never went to sleep");
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn wakes_a_sleeping_subscriber(cfg: &BusConfig) {
    let bus = Bus::new(cfg.clone()).unwrap();
    let mut rx = bus.subscriber::<SensorSample>("sensors").unwrap();
    let mut tx = bus.publisher::<SensorSample>("sensors").unwrap();
    connect(&tx);
    let me = this_thread();
    let h = std::thread::spawn(move || {
        until_asleep(me);
        tx.send(&sample(0)).unwrap();
        tx
    });
    let t = Instant::now();
    let got = rx.recv_timeout(Duration::from_secs(30)).unwrap();
    assert_eq!(got, Some(sample(0)));
    // Woken by the sample, not by the 30 s timeout (generous bound: not a timing test).
    assert!(t.elapsed() < Duration::from_secs(20), "{:?}", t.elapsed());
    drop(h.join().unwrap());
}

fn send_with_builds_in_place(cfg: &BusConfig) {
    let bus = Bus::new(cfg.clone()).unwrap();
    let mut rx = bus.subscriber::<MotorCommand>("motor/cmd").unwrap();
    let mut tx = bus.publisher::<MotorCommand>("motor/cmd").unwrap();
    assert!(tx.wait_for_subscribers(PATIENCE));
    tx.send_with(|m| {
        m.header.stamp_ns = 77;
        m.action = msgs::Action::Left as u8;
        m.left_mps = -0.2;
        m.right_mps = 0.2;
    })
    .unwrap();
    let got = rx.recv_timeout(PATIENCE).unwrap().unwrap();
    assert_eq!(got, MotorCommand::new(Header::new(0, 77), msgs::Action::Left, -0.2, 0.2));
}

fn fan_out_to_two_subscribers(cfg: &BusConfig) {
    let bus = Bus::new(cfg.clone()).unwrap();
    let mut a = bus.subscriber::<SensorSample>("sensors").unwrap();
    let mut b = bus.clone().subscriber::<SensorSample>("sensors").unwrap();
    let mut tx = bus.publisher::<SensorSample>("sensors").unwrap();
    connect(&tx);
    for i in 0..5 {
        tx.send(&sample(i)).unwrap();
    }
    for rx in [&mut a, &mut b] {
        for i in 0..5 {
            assert_eq!(rx.recv_timeout(PATIENCE).unwrap(), Some(sample(i)));
        }
    }
}

fn overflow_drops_oldest_and_counts_the_gap(cfg: &BusConfig) {
    let mut cfg = cfg.clone();
    cfg.queue_depth = 4;
    cfg.when_full = WhenFull::DropOldest;
    let bus = Bus::new(cfg).unwrap();
    let mut rx = bus.subscriber::<SensorSample>("sensors").unwrap();
    let mut tx = bus.publisher::<SensorSample>("sensors").unwrap();
    connect(&tx);
    let mut marker_rx = bus.subscriber::<MotorCommand>("motor/cmd").unwrap();
    let mut marker_tx = bus.publisher::<MotorCommand>("motor/cmd").unwrap();
    assert!(marker_tx.wait_for_subscribers(PATIENCE), "marker subscriber never matched");
    // Let the subscriber connect (iceoryx2 subscribers connect on their first receive).
    assert_eq!(rx.try_recv().unwrap(), None);
    assert_eq!(marker_rx.try_recv().unwrap(), None);
    // Everything sent before the marker has been delivered once the marker is in: each
    // back-end delivers one thread's sends in order (in-process and iceoryx2 within `send`,
    // zenoh to its own session's subscribers within the put). Then the queue is read
    // without waiting, so nothing delivered later could refill it.
    let mut settle_and_drain = |rx: &mut bus::Subscriber<SensorSample>| {
        marker_tx.send_with(|m| m.action = msgs::Action::Left as u8).unwrap();
        assert!(marker_rx.recv_timeout(PATIENCE).unwrap().is_some(), "the marker never arrived");
        let mut got = Vec::new();
        while let Some(m) = rx.try_recv().unwrap() {
            got.push(m.header.seq);
        }
        got
    };
    for i in 0..10 {
        tx.send(&sample(i)).unwrap();
    }
    assert_eq!(settle_and_drain(&mut rx), vec![6, 7, 8, 9], "the newest four survive");
    let st = rx.stats();
    assert_eq!((st.received, st.gaps), (4, 0), "gaps count only after the first seen");
    // Ten more while nobody reads: the four newest survive and the six before them are a gap.
    for i in 10..20 {
        tx.send(&sample(i)).unwrap();
    }
    assert_eq!(settle_and_drain(&mut rx), vec![16, 17, 18, 19]);
    let st = rx.stats();
    assert_eq!((st.received, st.gaps, st.duplicates), (8, 6, 0));
}

/// Ports of a [`bus::LocalBus`] (the single-thread iceoryx2 flavour) and of the bus itself
/// (the shared flavour) talk to each other both ways, and a sleeping local subscriber wakes.
fn local_and_shared_ports_talk_both_ways(cfg: &BusConfig) {
    let bus = Bus::new(cfg.clone()).unwrap();
    let local = bus.local();
    let mut local_rx = local.subscriber::<SensorSample>("sensors").unwrap();
    let mut shared_rx = bus.subscriber::<MotorCommand>("motor/cmd").unwrap();
    let mut local_tx = local.publisher::<MotorCommand>("motor/cmd").unwrap();
    let mut shared_tx = bus.publisher::<SensorSample>("sensors").unwrap();
    connect(&shared_tx);
    assert!(local_tx.wait_for_subscribers(PATIENCE), "local publisher never matched");
    for i in 0..10 {
        shared_tx.send(&sample(i)).unwrap();
        local_tx.send_with(|m| m.header.stamp_ns = i).unwrap();
    }
    for i in 0..10 {
        assert_eq!(local_rx.recv_timeout(PATIENCE).unwrap(), Some(sample(i)), "shared -> local {i}");
        let got = shared_rx.recv_timeout(PATIENCE).unwrap().expect("local -> shared");
        assert_eq!((got.header.seq, got.header.stamp_ns), (i, i));
    }
    assert_eq!(local_rx.stats().received, 10);
    // A local subscriber asleep is woken by a shared publisher on another thread.
    let me = this_thread();
    let h = std::thread::spawn(move || {
        until_asleep(me);
        shared_tx.send(&sample(10)).unwrap();
        shared_tx
    });
    let t = Instant::now();
    assert_eq!(local_rx.recv_timeout(Duration::from_secs(30)).unwrap(), Some(sample(10)));
    assert!(t.elapsed() < Duration::from_secs(20), "{:?}", t.elapsed());
    drop(h.join().unwrap());
}

/// Runs one conformance test, then removes its iceoryx2 files (even when it failed).
fn run(test: fn(&BusConfig), backend: Transport, name: &str) {
    let cfg = isolated(backend, name);
    let r = std::panic::catch_unwind(|| test(&cfg));
    common::purge_prefix(&cfg.iceoryx2.prefix);
    if let Err(e) = r {
        std::panic::resume_unwind(e);
    }
}

macro_rules! conformance {
    ($($backend:ident => $modname:ident),*) => {$(
        mod $modname {
            use super::*;
            #[test] fn delivers_in_order() { run(delivers_in_order_and_stamps_sequence, Transport::$backend, "order") }
            #[test] fn times_out() { run(recv_timeout_times_out_when_silent, Transport::$backend, "silent") }
            #[test] fn tiny_wait() { run(a_sub_microsecond_wait_returns, Transport::$backend, "tiny") }
            #[test] fn wakes() { run(wakes_a_sleeping_subscriber, Transport::$backend, "wake") }
            #[test] fn in_place() { run(send_with_builds_in_place, Transport::$backend, "inplace") }
            #[test] fn fan_out() { run(fan_out_to_two_subscribers, Transport::$backend, "fanout") }
            #[test] fn overflow() { run(overflow_drops_oldest_and_counts_the_gap, Transport::$backend, "overflow") }
            #[test] fn local_ports() { run(local_and_shared_ports_talk_both_ways, Transport::$backend, "local") }
        }
    )*};
}

conformance!(InProcess => in_process, Iceoryx2 => iceoryx2, Zenoh => zenoh);
