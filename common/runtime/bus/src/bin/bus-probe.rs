//! `bus-probe`: a small process for the bus's process tests and benchmark.
//!
//! `bus-probe <mode> <topic> <count> <bus config as TOML>`; prints `READY` when its ports are
//! open and one `RESULT key=value ...` line at the end. Modes:
//! - `pub`: waits for a subscriber, sends `count` [`SensorSample`]s made by [`sample`];
//! - `sub`: receives `count` samples (or until 30 s of silence) and checks each against
//!   [`sample`]: reports received, stats, out-of-order and content mismatches;
//! - `echo`: sends every sample received on `<topic>/ping` back on `<topic>/pong`, `count`
//!   times (benchmark peer);
//! - `alive`: declares a liveliness token and waits to be killed;
//! - `hold`: opens a publisher on `topic`, sends `count` samples, then waits to be killed;
//! - `bridge`: bridges `topic` (comma-separated names) both ways until stdin closes;
//! - `bridge-spinning`: the same with a lockstep graph's bridge (one polling thread per
//!   direction, `Bridge::spinning` with a 5 ms spin);
//! - `raw-iox-echo` / `raw-zenoh-echo`: the echo peer written directly against iceoryx2 /
//!   zenoh, 64-byte payloads, for the benchmark's raw baseline;
//! - `rate-pub`: waits for a subscriber, then sends `count` samples paced at `RATE_HZ`
//!   (default 1000) on an absolute schedule, each stamped with its send time
//!   (CLOCK_MONOTONIC); reports how late the pacing ran and its CPU time;
//! - `lat-sub`: receives until `count` samples or 5 s of silence; reports received, lost
//!   (sequence numbers from `WARMUP` (default 0) up to `count` that never came), latency
//!   percentiles (arrival − stamp) and its CPU time.

use bus::bridge::{Bridge, BridgeTopic, Direction};
use bus::{Bus, BusConfig};
use msgs::{Header, SensorSample};
use std::io::{BufRead, Write};
use std::process::ExitCode;
use std::time::Duration;

/// The `i`-th sample of a test stream: every field derived from `i`, so a receiver can
/// check content without being told it.
fn sample(i: u64) -> SensorSample {
    SensorSample {
        header: Header::new(i, 1_000 + i),
        ldr_ohm: [i as f32, (2 * i) as f32 + 0.5, (i % 977) as f32 * 3.0],
        ir: [(i % 2) as u8, ((i / 2) % 2) as u8, ((i / 4) % 2) as u8],
        bumper: [((i / 8) % 2) as u8, ((i / 16) % 2) as u8],
        _pad: [0; 3],
    }
}

/// CLOCK_MONOTONIC in nanoseconds: the same clock in every process of the machine.
fn mono_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn say(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn,zenoh::net::routing::hat=error")),
        )
        .with_writer(std::io::stderr)
        .init();
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Warn);
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 {
        eprintln!("usage: bus-probe <mode> <topic> <count> <bus config TOML>");
        return ExitCode::from(2);
    }
    let (mode, topic) = (args[1].as_str(), args[2].as_str());
    let Ok(count) = args[3].parse::<u64>() else {
        eprintln!("count {:?} is not a number", args[3]);
        return ExitCode::from(2);
    };
    let cfg: BusConfig = match toml::from_str(&args[4]) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("bad config: {e}");
            return ExitCode::from(2);
        }
    };
    let r = match mode {
        "raw-iox-echo" => raw::iox_echo(&cfg.iceoryx2.prefix, topic, count),
        "raw-zenoh-echo" => raw::zenoh_echo(&cfg, topic, count),
        _ => run(mode, topic, count, cfg),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bus-probe {mode}: {e}");
            ExitCode::FAILURE
        }
    }
}

type Res = Result<(), Box<dyn std::error::Error>>;

/// Echoes `count` pings back as pongs stamped with their arrival time; returns how many.
fn echo<F: bus::Flavour>(
    s: &mut bus::Subscriber<SensorSample, F>,
    p: &mut bus::Publisher<SensorSample, F>,
    spin: bool,
    count: u64,
) -> Result<u64, Box<dyn std::error::Error>> {
    say("READY");
    let mut n = 0;
    while n < count {
        let got = if spin {
            let t = std::time::Instant::now();
            loop {
                if let Some(m) = s.try_recv()? {
                    break Some(m);
                }
                if t.elapsed() > Duration::from_secs(30) {
                    break None;
                }
                std::hint::spin_loop();
            }
        } else {
            s.recv_timeout(Duration::from_secs(30))?
        };
        let Some(mut m) = got else {
            return Err(format!("echo: silence after {n} samples").into());
        };
        // The pong carries the time the ping arrived (one-way latency).
        m.header.stamp_ns = mono_ns();
        p.send(&m)?;
        n += 1;
    }
    Ok(n)
}

/// User + system CPU seconds of this process so far.
fn cpu_s() -> f64 {
    // SAFETY: getrusage writes into the struct we own.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// `rate-pub`: `count` samples at `RATE_HZ`, stamped when sent.
fn rate_pub(bus: &Bus, topic: &str, count: u64) -> Res {
    let hz = env_u64("RATE_HZ", 1000).max(1);
    let mut p = bus.publisher::<SensorSample>(topic)?;
    say("READY");
    if !p.wait_for_subscribers(Duration::from_secs(30)) {
        return Err("no subscriber within 30 s".into());
    }
    let period_ns = 1_000_000_000 / hz;
    let t0 = mono_ns();
    let mut late_max_ns = 0;
    for i in 0..count {
        let due = t0 + i * period_ns;
        let now = mono_ns();
        if now < due {
            std::thread::sleep(Duration::from_nanos(due - now));
        }
        let mut m = sample(i);
        m.header.stamp_ns = mono_ns();
        late_max_ns = late_max_ns.max(m.header.stamp_ns.saturating_sub(due));
        p.send(&m)?;
    }
    let wall_s = (mono_ns() - t0) as f64 * 1e-9;
    std::thread::sleep(Duration::from_millis(300));
    say(&format!("RESULT sent={count} wall_s={wall_s:.3} late_max_us={} cpu_s={:.3}", late_max_ns / 1000, cpu_s()));
    Ok(())
}

/// `lat-sub`: latency and loss of a paced stream.
fn lat_sub(bus: &Bus, topic: &str, count: u64) -> Res {
    let warmup = env_u64("WARMUP", 0);
    let mut s = bus.subscriber::<SensorSample>(topic)?;
    say("READY");
    let mut lat: Vec<u64> = Vec::with_capacity(count as usize);
    let mut seen = vec![false; count as usize];
    let mut got = 0u64;
    while let Some(m) = s.recv_timeout(Duration::from_secs(5))? {
        let now = mono_ns();
        let seq = m.header.seq;
        if seq >= warmup && seq < count {
            seen[seq as usize] = true;
            lat.push(now.saturating_sub(m.header.stamp_ns));
        }
        got += 1;
        if seq + 1 >= count {
            break;
        }
    }
    let lost = seen[warmup.min(count) as usize..].iter().filter(|s| !**s).count();
    lat.sort_unstable();
    let at = |q: f64| if lat.is_empty() { 0 } else { lat[((lat.len() as f64 - 1.0) * q).round() as usize] / 1000 };
    let st = s.stats();
    say(&format!(
        "RESULT received={got} counted={} lost={lost} p50_us={} p99_us={} max_us={} gaps={} cpu_s={:.3}",
        lat.len(),
        at(0.5),
        at(0.99),
        lat.last().copied().unwrap_or(0) / 1000,
        st.gaps,
        cpu_s()
    ));
    Ok(())
}

/// `pub`: waits for a subscriber, sends `count` samples, reports.
fn plain_pub(bus: &Bus, topic: &str, count: u64) -> Res {
    let mut p = bus.publisher::<SensorSample>(topic)?;
    say("READY");
    if !p.wait_for_subscribers(Duration::from_secs(30)) {
        return Err("no subscriber within 30 s".into());
    }
    for i in 0..count {
        p.send(&sample(i))?;
    }
    // Let zenoh flush before the session closes.
    std::thread::sleep(Duration::from_millis(300));
    say(&format!("RESULT sent={count}"));
    Ok(())
}

/// `sub`: receives up to `count` samples (30 s patience each), checks them, reports.
fn plain_sub(bus: &Bus, topic: &str, count: u64) -> Res {
    let mut s = bus.subscriber::<SensorSample>(topic)?;
    say("READY");
    let (mut got, mut mismatches, mut out_of_order) = (0u64, 0u64, 0u64);
    let mut last: Option<u64> = None;
    while got < count {
        let Some(m) = s.recv_timeout(Duration::from_secs(30))? else {
            break;
        };
        let seq = m.header.seq;
        if m != sample(seq) {
            mismatches += 1;
        }
        if last.is_some_and(|l| seq != l + 1) {
            out_of_order += 1;
        }
        last = Some(seq);
        got += 1;
    }
    let st = s.stats();
    say(&format!(
        "RESULT received={got} gaps={} duplicates={} reordered={} decode_errors={} mismatches={mismatches} out_of_order={out_of_order} last={}",
        st.gaps,
        st.duplicates,
        st.reordered,
        st.decode_errors,
        last.map_or(-1, |l| l as i64)
    ));
    Ok(())
}

fn run(mode: &str, topic: &str, count: u64, cfg: BusConfig) -> Res {
    let bus = Bus::new(cfg)?;
    match mode {
        "rate-pub" => rate_pub(&bus, topic, count)?,
        "lat-sub" => lat_sub(&bus, topic, count)?,
        "pub" => plain_pub(&bus, topic, count)?,
        "sub" => plain_sub(&bus, topic, count)?,
        "echo" | "echo-spin" => {
            let spin = mode == "echo-spin";
            // BUS_LOCAL=1: the single-thread (`Local`) iceoryx2 flavour.
            let n = if std::env::var("BUS_LOCAL").is_ok_and(|v| v == "1") {
                let local = bus.local();
                let mut s = local.subscriber::<SensorSample>(&format!("{topic}/ping"))?;
                let mut p = local.publisher::<SensorSample>(&format!("{topic}/pong"))?;
                echo(&mut s, &mut p, spin, count)?
            } else {
                let mut s = bus.subscriber::<SensorSample>(&format!("{topic}/ping"))?;
                let mut p = bus.publisher::<SensorSample>(&format!("{topic}/pong"))?;
                echo(&mut s, &mut p, spin, count)?
            };
            std::thread::sleep(Duration::from_millis(200));
            say(&format!("RESULT echoed={n}"));
        }
        "alive" => {
            let _l = bus.liveliness()?;
            say("READY");
            loop {
                std::thread::sleep(Duration::from_secs(1));
            }
        }
        "hold" => {
            let mut p = bus.publisher::<SensorSample>(topic)?;
            for i in 0..count {
                p.send(&sample(i))?;
            }
            say("READY");
            loop {
                std::thread::sleep(Duration::from_secs(1));
            }
        }
        "bridge" | "bridge-spinning" => {
            let topics: Vec<BridgeTopic> =
                topic.split(',').map(|t| BridgeTopic::typed(t, Direction::Both, "lcsbot::SensorSample")).collect();
            let spin = if mode == "bridge" { Duration::ZERO } else { Duration::from_millis(5) };
            let b = Bridge::spinning(&bus, &topics, spin)?;
            say("READY");
            // Runs until the parent closes stdin (or kills it).
            let mut line = String::new();
            let _ = std::io::stdin().lock().read_line(&mut line);
            let st = b.stats();
            b.stop();
            say(&format!(
                "RESULT to_zenoh={} from_zenoh={} errors={} cpu_s={:.3}",
                st.to_zenoh,
                st.from_zenoh,
                st.errors,
                cpu_s()
            ));
        }
        other => return Err(format!("unknown mode {other:?}").into()),
    }
    Ok(())
}

mod raw {
    //! Echo peers written straight against iceoryx2 and zenoh (no bus), for the baseline.
    use super::{say, Res};
    use iceoryx2::prelude::*;
    use std::time::Duration;
    use zenoh::Wait;

    /// 64 bytes of plain data, the size the reference figures were measured at.
    #[derive(Debug, Clone, Copy, Default, ZeroCopySend)]
    #[repr(C)]
    #[type_name("bench::Raw64")]
    pub struct Raw64 {
        pub data: [u64; 8],
    }

    pub fn iox_echo(prefix: &str, topic: &str, count: u64) -> Res {
        let mut config = iceoryx2::config::Config::default();
        config.global.prefix = FileName::new(prefix.as_bytes())?;
        let node = NodeBuilder::new()
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()?;
        let open = |name: &str| {
            node.service_builder(&ServiceName::new(name).expect("valid")).publish_subscribe::<Raw64>().open_or_create()
        };
        let ping = open(&format!("{topic}/ping"))?;
        let pong = open(&format!("{topic}/pong"))?;
        let ev = |name: &str| node.service_builder(&ServiceName::new(name).expect("valid")).event().open_or_create();
        let ping_ev = ev(&format!("{topic}/ping/ev"))?;
        let pong_ev = ev(&format!("{topic}/pong/ev"))?;
        let sub = ping.subscriber_builder().create()?;
        let publ = pong.publisher_builder().create()?;
        let listener = ping_ev.listener_builder().create()?;
        let notifier = pong_ev.notifier_builder().create()?;
        say("READY");
        // RAW_EVENTS=1: the pinger notifies and waits by events; otherwise both sides spin.
        let events = std::env::var("RAW_EVENTS").is_ok_and(|v| v == "1");
        let mut n = 0;
        while n < count {
            match sub.receive()? {
                Some(s) => {
                    let mut v = *s.payload();
                    drop(s);
                    v.data[2] = super::mono_ns();
                    publ.send_copy(v)?;
                    if events {
                        notifier.notify()?;
                    }
                    n += 1;
                }
                None => {
                    if events {
                        listener.timed_wait(|_| {}, Duration::from_millis(100))?;
                    } else {
                        core::hint::spin_loop();
                    }
                }
            }
        }
        std::thread::sleep(Duration::from_millis(200));
        say(&format!("RESULT echoed={n}"));
        Ok(())
    }

    pub fn zenoh_echo(cfg: &bus::BusConfig, topic: &str, count: u64) -> Res {
        let mut c = zenoh::Config::default();
        let set = |c: &mut zenoh::Config, k: &str, v: serde_json::Value| {
            c.insert_json5(k, &v.to_string()).map_err(|e| format!("{k}: {e}"))
        };
        set(&mut c, "mode", serde_json::json!("peer"))?;
        set(&mut c, "listen/endpoints", serde_json::json!(cfg.zenoh.listen))?;
        set(&mut c, "connect/endpoints", serde_json::json!(cfg.zenoh.connect))?;
        set(&mut c, "scouting/multicast/enabled", serde_json::json!(false))?;
        set(&mut c, "scouting/gossip/enabled", serde_json::json!(false))?;
        let session = zenoh::open(c).wait().map_err(|e| e.to_string())?;
        let key = &cfg.zenoh.key_prefix;
        let publ = session
            .declare_publisher(format!("{key}/{topic}/pong"))
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(|e| e.to_string())?;
        let sub = session.declare_subscriber(format!("{key}/{topic}/ping")).wait().map_err(|e| e.to_string())?;
        say("READY");
        let mut n = 0;
        while n < count {
            match sub.recv_timeout(Duration::from_secs(30)) {
                Ok(Some(s)) => {
                    let mut b = s.payload().to_bytes().into_owned();
                    if b.len() >= 24 {
                        b[16..24].copy_from_slice(&super::mono_ns().to_le_bytes());
                    }
                    publ.put(b).wait().map_err(|e| e.to_string())?;
                    n += 1;
                }
                Ok(None) => return Err(format!("raw zenoh echo: silence after {n}").into()),
                Err(e) => return Err(e.to_string().into()),
            }
        }
        std::thread::sleep(Duration::from_millis(200));
        say(&format!("RESULT echoed={n}"));
        Ok(())
    }
}
