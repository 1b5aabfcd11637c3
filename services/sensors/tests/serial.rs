//! The `serial` back-end is selected by the graph and publishes the board's good frames on
//! the in-process bus, dropping garbage.
use hw::pty::{FakeDevice, TempDir};
use hw::sensors::{encode, SensorFrame};
use msgs::topics;
use service::{Context, Shutdown};
use std::time::{Duration, Instant};

#[test]
fn the_serial_back_end_publishes_good_frames_only() {
    let dir = TempDir::new("svc-sensors").unwrap();
    let mut board = FakeDevice::new(dir.path(), "sensors").unwrap();
    let text = format!(
        "[graph]\nname = \"hw\"\nclock = \"monotonic\"\n\n[[process]]\nname = \"sensors\"\nkind = \"sensors\"\nbackend = \"serial\"\nserial = {{ port = \"{}\", reopen_ms = 20, reopen_max_ms = 200 }}\n",
        board.path_str()
    );
    let graph = graph::Graph::parse(&text, "hw.toml").unwrap();
    let bus = bus::Bus::in_process();
    let mut rx = bus.subscriber(topics::SENSORS).unwrap();
    let ctx = Context::with_bus(graph, "sensors", dir.path().join("hw.toml"), dir.path().into(), bus.clone()).unwrap();
    let stop = Shutdown::never();
    let svc = {
        let stop = stop.clone();
        std::thread::spawn(move || svc_sensors::run(&ctx, &stop))
    };
    let f = |seq: u16| SensorFrame { seq, ldr_ohm: [1000 + u32::from(seq), 2000, 3000], ir: [1, 0, 0], bumper: [0, 1] };
    // A pty keeps what the board writes until the service opens its end.
    board.write(encode(&f(1)).as_bytes()).unwrap();
    board.write(b"$S,2,1,1,1,0,0,0,0,0*00\n$S,3,1000\n").unwrap();
    board.write(encode(&f(4)).as_bytes()).unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut got = Vec::new();
    while got.len() < 2 && Instant::now() < deadline {
        if let Some(s) = rx.recv_timeout(Duration::from_millis(200)).unwrap() {
            got.push(s);
        }
    }
    stop.request();
    svc.join().unwrap().unwrap();
    assert_eq!(got.len(), 2, "{got:?}");
    assert_eq!(got.iter().map(|s| s.ldr_ohm[0]).collect::<Vec<_>>(), [1001.0, 1004.0]);
    assert_eq!((got[1].ir, got[1].bumper), ([1, 0, 0], [0, 1]));
    assert!(got[0].header.stamp_ns > 0 && got[1].header.stamp_ns >= got[0].header.stamp_ns);
    assert!(rx.try_recv().unwrap().is_none(), "garbage was published");
}
