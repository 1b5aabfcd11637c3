//! The drivers against fake devices on pseudo-terminals: normal exchanges, slow answers, a
//! one-second stall, garbage and torn lines, a port pulled and plugged back in.
//!
//! Every wait is bounded by a deadline (30 s, generous: the machine may be loaded); nothing sleeps
//! to synchronise — the tests wait on what the driver returns.
use hw::frame::{seal, Reject};
use hw::motor::{MotorError, MotorLink, WheelCommand};
use hw::port::{Backoff, Link, SerialOpener};
use hw::pty::{Answer, FakeDevice, FakeMotorBoard, FakeSupply, TempDir};
use hw::sensors::{encode, SensorFrame, SensorLink};
use hw::tiles::{MonitorSettings, SupplySetup, TileMonitorSerial};
use msgs::{Action, Tile, TileReport};
use std::time::{Duration, Instant};

const FAST: Backoff = Backoff { first: Duration::from_millis(20), max: Duration::from_millis(200) };

fn opener() -> Box<SerialOpener> {
    Box::new(SerialOpener { baud: 115_200 })
}

fn deadline(s: u64) -> Instant {
    Instant::now() + Duration::from_secs(s)
}

fn frame(seq: u16) -> SensorFrame {
    SensorFrame { seq, ldr_ohm: [1000 + u32::from(seq), 20_000, 300_000], ir: [0, 1, 0], bumper: [1, 0] }
}

/// A sensor link on a fresh board, its port opened before the board speaks.
fn sensor_rig(tag: &str, stall: Duration) -> (TempDir, FakeDevice, SensorLink) {
    let dir = TempDir::new(tag).unwrap();
    let board = FakeDevice::new(dir.path(), "sensors").unwrap();
    let mut link = SensorLink::new(Link::new(&board.path_str(), opener(), FAST), stall);
    assert!(link.next(Duration::from_millis(1), &|| 0).is_none());
    assert!(link.link().is_open());
    (dir, board, link)
}

/// The next sample within the deadline.
fn sample(link: &mut SensorLink, by: Instant) -> msgs::SensorSample {
    while Instant::now() < by {
        if let Some(s) = link.next(Duration::from_millis(200), &hw::port::monotonic_ns) {
            return s;
        }
    }
    panic!("no sample by the deadline; counts {:?}", link.counts());
}

#[test]
fn sensor_frames_become_samples_in_order() {
    let (_dir, mut board, mut link) = sensor_rig("sens-normal", Duration::from_secs(5));
    for k in 0..5 {
        board.write(encode(&frame(100 + k)).as_bytes()).unwrap();
    }
    for k in 0..5u16 {
        let s = sample(&mut link, deadline(30));
        assert_eq!(s.header.seq, u64::from(k));
        assert_eq!(s.ldr_ohm, [1000.0 + f32::from(100 + k), 20_000.0, 300_000.0]);
        assert_eq!((s.ir, s.bumper, s._pad), ([0, 1, 0], [1, 0], [0; 3]));
    }
    let c = link.counts();
    assert_eq!((c.frames, c.rejected(), c.missed, c.stalls), (5, 0, 0, 0));
}

#[test]
fn garbage_and_torn_sensor_lines_are_counted_and_never_published() {
    let (_dir, mut board, mut link) = sensor_rig("sens-garbage", Duration::from_secs(5));
    let good = |k| encode(&frame(k));
    let body = "S,1,1001,20000,300000,0,1,0,1,0";
    let bad_ck = format!("${body}*{:02X}", hw::frame::checksum(body.as_bytes()) ^ 0x5A);
    let mut flipped = good(1).into_bytes();
    flipped[5] ^= 0x01; // one bit of a digit flipped on the line: the checksum catches it
    let torn = format!("{}{}", &good(2)[..20], good(3));
    let lines: Vec<Vec<u8>> = vec![
        flipped,
        format!("{bad_ck}\n").into_bytes(),
        b"$S,4,1000,20000,300000,0,1,0,1,0\n".to_vec(), // no checksum: truncated
        b"$S,4,1000,20000\n".to_vec(),                  // cut short
        torn.into_bytes(),                              // piece counted, frame 3 read
        format!("{}\n", "9".repeat(200)).into_bytes(),  // over-long
        seal("S,5,0,20000,300000,0,1,0,1,0").into_bytes(), // 0 ohm: out of range
        seal("S,6,1000,20000,300000,0,2,0,1,0").into_bytes(), // IR flag 2: out of range
        b"\xff\xfe\x00noise\n".to_vec(),
        seal("S,7,1,2").into_bytes(), // checksum holds, fields missing: malformed
        good(8).into_bytes(),
    ];
    for l in &lines {
        board.write(l).unwrap();
    }
    let a = sample(&mut link, deadline(30));
    let b = sample(&mut link, deadline(30));
    assert_eq!((a.header.seq, a.ldr_ohm[0]), (0, 1003.0));
    assert_eq!((b.header.seq, b.ldr_ohm[0]), (1, 1008.0));
    let c = link.counts();
    assert_eq!(c.frames, 2);
    assert_eq!(c.bad_checksum, 2, "{c:?}");
    assert_eq!(c.truncated, 3, "{c:?}");
    assert_eq!(c.overlong, 1, "{c:?}");
    assert_eq!(c.out_of_range, 2, "{c:?}");
    assert_eq!(c.malformed, 2, "{c:?}");
    // Frames 4 to 7 were numbered by the board but never arrived whole.
    assert_eq!(c.missed, 4, "{c:?}");
    // Every rejection names the port and the line.
    let r = link.last_rejection().unwrap();
    assert_eq!(r.port, board.path_str());
    assert_eq!(r.line, 10);
    assert!(matches!(r.reason, Reject::Fields { got: 3, want: 9 }), "{r}");
    assert!(r.to_string().starts_with(&format!("{}: line 10: ", board.path_str())), "{r}");
}

#[test]
fn a_slow_frame_and_a_one_second_stall_are_waited_out_and_reported_once() {
    let (_dir, mut board, mut link) = sensor_rig("sens-stall", Duration::from_millis(300));
    // A frame arriving in two pieces: nothing until its end, then the whole.
    let line = encode(&frame(1));
    board.write(&line.as_bytes()[..10]).unwrap();
    assert!(link.next(Duration::from_millis(50), &|| 0).is_none());
    board.write(&line.as_bytes()[10..]).unwrap();
    assert_eq!(sample(&mut link, deadline(30)).ldr_ohm[0], 1001.0);
    // One second of silence: one stall, however the waits fall.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(1) {
        assert!(link.next(Duration::from_millis(100), &|| 0).is_none());
    }
    assert_eq!(link.counts().stalls, 1);
    board.write(encode(&frame(2)).as_bytes()).unwrap();
    assert_eq!(sample(&mut link, deadline(30)).header.seq, 1);
    assert_eq!(link.counts().stalls, 1);
    assert_eq!(link.counts().missed, 0);
}

#[test]
fn a_pulled_sensor_board_is_reopened_with_back_off() {
    let (_dir, mut board, mut link) = sensor_rig("sens-unplug", Duration::from_secs(5));
    board.write(encode(&frame(1)).as_bytes()).unwrap();
    sample(&mut link, deadline(30));
    board.unplug();
    // The driver notices the loss and keeps trying to reopen while the board is away.
    let by = deadline(30);
    while link.counts().losses == 0 {
        assert!(Instant::now() < by, "loss not noticed");
        assert!(link.next(Duration::from_millis(50), &|| 0).is_none());
    }
    assert!(!link.link().is_open());
    board.plug().unwrap();
    board.write(encode(&frame(2)).as_bytes()).unwrap();
    let s = sample(&mut link, deadline(30));
    assert_eq!((s.header.seq, s.ldr_ohm[0]), (1, 1002.0));
    assert_eq!((link.link().opens(), link.counts().losses), (2, 1));
}

fn motor_rig(tag: &str, retries: u32) -> (TempDir, FakeMotorBoard, MotorLink) {
    let dir = TempDir::new(tag).unwrap();
    let board = FakeMotorBoard::start(dir.path(), "motor").unwrap();
    let link = MotorLink::new(Link::new(board.path(), opener(), FAST), Duration::from_millis(300), retries);
    (dir, board, link)
}

#[test]
fn motor_commands_are_acknowledged_retried_then_reported() {
    let (_dir, board, mut link) = motor_rig("motor", 2);
    let fwd = WheelCommand::from_mps(Action::Forward, 0.3, 0.3, 0.5);
    assert_eq!(link.send(&fwd).unwrap(), 1);
    assert_eq!(board.next_command(deadline(30)), Some((0, fwd)));
    // One lost acknowledgement: the same command (same number) again.
    board.ignore(1);
    let left = WheelCommand::from_mps(Action::Left, 0.1, 0.3, 0.5);
    assert_eq!(link.send(&left).unwrap(), 2);
    assert_eq!(board.next_command(deadline(30)), Some((1, left)));
    assert_eq!(board.next_command(deadline(30)), Some((1, left)));
    // A board that never answers: three sends, then an error naming port and command.
    board.ignore(3);
    match link.send(&WheelCommand::STOP) {
        Err(MotorError::Unacked { port, seq: 2, attempts: 3 }) => assert_eq!(port, board.path()),
        other => panic!("{other:?}"),
    }
    for _ in 0..3 {
        assert_eq!(board.next_command(deadline(30)), Some((2, WheelCommand::STOP)));
    }
    assert_eq!(link.send(&WheelCommand::STOP).unwrap(), 1);
    let c = link.counts();
    assert_eq!((c.commands, c.acked, c.retries, c.unacked), (4, 3, 3, 1), "{c:?}");
    // Speeds are clamped to the limit and a stop is a stop whatever its speeds.
    assert_eq!(WheelCommand::from_mps(Action::Wheels, 9.0, -9.0, 0.5).left_mm_s, 500);
    assert_eq!(WheelCommand::from_mps(Action::Stop, 0.3, 0.3, 0.5), WheelCommand::STOP);
}

#[test]
fn slow_acks_are_waited_for_and_a_one_second_stall_is_reported_then_survived() {
    let (_dir, board, mut link) = motor_rig("motor-slow", 2);
    board.set_delay(Duration::from_millis(150));
    assert_eq!(link.send(&WheelCommand::from_mps(Action::Forward, 0.3, 0.3, 0.5)).unwrap(), 1);
    // The board stalls for a second: three sends of 300 ms each go unanswered in time.
    board.set_delay(Duration::from_secs(1));
    let left = WheelCommand::from_mps(Action::Left, 0.1, 0.3, 0.5);
    assert!(matches!(link.send(&left), Err(MotorError::Unacked { seq: 1, attempts: 3, .. })));
    // Back to speed: the next command gets through; the stalled one's late acks are skipped.
    board.set_delay(Duration::ZERO);
    let by = deadline(30);
    while link.send(&WheelCommand::STOP).is_err() {
        assert!(Instant::now() < by, "{:?}", link.counts());
    }
    let c = link.counts();
    assert_eq!(c.unacked, 1, "{c:?}");
    assert!(c.stray >= 1, "the late acknowledgements of command 1 were not seen: {c:?}");
}

#[test]
fn garbage_and_late_acks_from_the_motor_board_are_skipped() {
    let dir = TempDir::new("motor-garbage").unwrap();
    let mut board = FakeDevice::new(dir.path(), "motor").unwrap();
    let mut link = MotorLink::new(Link::new(&board.path_str(), opener(), FAST), Duration::from_secs(2), 0);
    let t = std::thread::spawn(move || {
        let line = board.read_line(deadline(30)).unwrap().unwrap();
        assert!(line.starts_with("$M,0,F,200,200*"), "{line}");
        // Noise, a bad checksum, a torn ack, an ack of another command, then the real one.
        board.write(b"\x01\x02garbage\n$A,0*00\n$A,\n").unwrap();
        board.write(hw::motor::encode_ack(7).as_bytes()).unwrap();
        board.write(hw::motor::encode_ack(0).as_bytes()).unwrap();
        board
    });
    assert_eq!(link.send(&WheelCommand::from_mps(Action::Forward, 0.2, 0.2, 0.5)).unwrap(), 1);
    let _board = t.join().unwrap();
    assert_eq!(link.counts().stray, 4);
    assert!(matches!(link.last_rejection().map(|r| &r.reason), Some(Reject::Truncated(_))));
}

#[test]
fn a_pulled_motor_board_is_reported_and_reopened() {
    let dir = TempDir::new("motor-unplug").unwrap();
    let mut board = FakeDevice::new(dir.path(), "motor").unwrap();
    let mut link = MotorLink::new(Link::new(&board.path_str(), opener(), FAST), Duration::from_millis(200), 0);
    assert!(matches!(link.send(&WheelCommand::STOP), Err(MotorError::Unacked { .. })));
    board.unplug();
    let by = deadline(30);
    loop {
        match link.send(&WheelCommand::STOP) {
            Err(MotorError::Io { .. } | MotorError::Away { .. }) => break,
            Err(MotorError::Unacked { .. }) => assert!(Instant::now() < by, "loss never noticed"),
            Ok(n) => panic!("acknowledged by a pulled board ({n})"),
        }
    }
    board.plug().unwrap();
    // Answer the first command that reaches the new board.
    let t = std::thread::spawn(move || {
        let line = board.read_line(deadline(30)).unwrap().unwrap();
        let body = hw::frame::unseal(line.as_bytes()).unwrap();
        let (seq, _) = hw::motor::parse_command(body).unwrap();
        board.write(hw::motor::encode_ack(seq).as_bytes()).unwrap();
        board
    });
    let by = deadline(30);
    while link.send(&WheelCommand::STOP).is_err() {
        assert!(Instant::now() < by, "never reopened");
        std::thread::yield_now();
    }
    let _board = t.join().unwrap();
    assert!(link.link().opens() >= 2 && link.counts().losses >= 1, "{:?}", link.counts());
}

struct Supplies {
    _dir: TempDir,
    s: Vec<FakeSupply>,
    m: TileMonitorSerial,
}

fn supplies(tag: &str, timeout_ms: u64) -> Supplies {
    let dir = TempDir::new(tag).unwrap();
    let names = ["home", "black", "white"];
    let s: Vec<FakeSupply> =
        names.iter().map(|n| FakeSupply::start(dir.path(), n, &format!("FAKE,PSU-{n},0,1"), 0.05).unwrap()).collect();
    let setup = |i: usize| SupplySetup {
        tile: hw::tiles::TILES[i],
        port: s[i].path().to_string(),
        opener: opener(),
        threshold_a: 0.25,
        idle_a: 0.05,
    };
    let settings = MonitorSettings {
        timeout: Duration::from_millis(timeout_ms),
        poll: Duration::from_millis(20),
        fail_limit: 3,
        backoff: FAST,
    };
    let m = TileMonitorSerial::start([setup(0), setup(1), setup(2)], settings);
    Supplies { _dir: dir, s, m }
}

/// Reports until one satisfies `want`, within the deadline.
fn report_until(m: &mut TileMonitorSerial, by: Instant, want: impl Fn(&TileReport) -> bool) -> TileReport {
    while Instant::now() < by {
        if let Some(r) = m.next_report(Duration::from_millis(100), &hw::port::monotonic_ns) {
            if want(&r) {
                return r;
            }
        }
    }
    panic!("no such report by the deadline; counts {:?}", m.counts());
}

#[test]
fn the_monitor_follows_the_supplies_currents() {
    let mut t = supplies("tiles-normal", 1000);
    let r = report_until(&mut t.m, deadline(30), |r| r.stale == 0);
    assert_eq!(r.tile(), Tile::None);
    t.s[1].set_current(0.45);
    let r = report_until(&mut t.m, deadline(30), |r| r.tile() == Tile::Black);
    assert!((r.current_a[1] - 0.45).abs() < 1e-6 && r.stale == 0, "{r:?}");
    t.s[1].set_current(0.05);
    t.s[2].set_current(0.5);
    report_until(&mut t.m, deadline(30), |r| r.tile() == Tile::White);
    t.s[2].set_current(0.05);
    report_until(&mut t.m, deadline(30), |r| r.tile() == Tile::None && r.current_a[2] < 0.1);
    // Reports are numbered from 0 without gaps; each supply was identified once.
    let c = t.m.counts();
    assert!(c.iter().all(|c| c.opens == 1 && c.timeouts == 0 && c.rejected == 0), "{c:?}");
}

#[test]
fn slow_answers_are_waited_for_and_a_stalled_supply_goes_stale_alone() {
    let mut t = supplies("tiles-stall", 1000);
    t.s[0].set_answer(Answer::After(Duration::from_millis(300)));
    report_until(&mut t.m, deadline(30), |r| r.stale == 0);
    let home_readings = t.m.counts()[0].readings;
    report_until(&mut t.m, deadline(30), |_| true);
    // Slow but in time: readings, no timeouts.
    let by = deadline(30);
    while t.m.counts()[0].readings < home_readings + 2 {
        assert!(Instant::now() < by, "{:?} queries {}", t.m.counts(), t.s[0].queries());
        t.m.next_report(Duration::from_millis(100), &|| 0);
    }
    assert_eq!(t.m.counts()[0].timeouts, 0);
    // A stall longer than the timeout: home is stale, black and white report on.
    t.s[0].set_answer(Answer::After(Duration::from_millis(1500)));
    report_until(&mut t.m, deadline(30), |r| r.is_stale(0));
    let black = t.m.counts()[1].readings;
    t.s[1].set_current(0.45);
    let r = report_until(&mut t.m, deadline(30), |r| r.tile() == Tile::Black);
    assert!(r.is_stale(0) && !r.is_stale(1) && !r.is_stale(2), "{r:?}");
    assert!(t.m.counts()[1].readings > black);
    assert!(t.m.counts()[0].timeouts >= 1);
    // It answers again: stale no more.
    t.s[0].set_answer(Answer::Prompt);
    report_until(&mut t.m, deadline(30), |r| r.stale == 0);
}

#[test]
fn garbage_answers_are_refused_and_counted() {
    let mut t = supplies("tiles-garbage", 1000);
    report_until(&mut t.m, deadline(30), |r| r.stale == 0);
    t.s[2].set_answer(Answer::Garbage("-113,\"Undefined header\"".into()));
    let r = report_until(&mut t.m, deadline(30), |r| r.is_stale(2));
    assert!((r.current_a[2] - 0.05).abs() < 1e-6, "the last good reading stays: {r:?}");
    let by = deadline(30);
    while t.m.counts()[2].rejected < 3 {
        assert!(Instant::now() < by);
        t.m.next_report(Duration::from_millis(100), &|| 0);
    }
    // Three failures in a row: the port was closed and opened again (and the supply named).
    let by = deadline(30);
    while t.m.counts()[2].opens < 2 {
        assert!(Instant::now() < by, "{:?}", t.m.counts());
        t.m.next_report(Duration::from_millis(100), &|| 0);
    }
    t.s[2].set_answer(Answer::Prompt);
    report_until(&mut t.m, deadline(30), |r| r.stale == 0);
    assert_eq!(t.m.counts()[0].rejected + t.m.counts()[1].rejected, 0);
}

#[test]
fn a_vanished_supply_port_is_reported_and_reopened_without_stopping_the_others() {
    let mut t = supplies("tiles-unplug", 1000);
    report_until(&mut t.m, deadline(30), |r| r.stale == 0);
    t.s[2].unplug();
    report_until(&mut t.m, deadline(30), |r| r.is_stale(2));
    t.s[0].set_current(0.4);
    let r = report_until(&mut t.m, deadline(30), |r| r.tile() == Tile::Home);
    assert!(r.is_stale(2) && !r.is_stale(0), "{r:?}");
    let asked = t.s[2].queries();
    t.s[2].plug().unwrap();
    report_until(&mut t.m, deadline(30), |r| r.stale == 0);
    // Reopened, named again (*IDN?) and measured.
    assert!(t.s[2].queries() >= asked + 2);
    let c = t.m.counts()[2];
    assert!(c.opens >= 2 && c.losses >= 1, "{c:?}");
}
